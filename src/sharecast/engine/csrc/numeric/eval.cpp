// sharecast.eval's kernels (formerly numba): the Fisher–Yates shuffle of leakage.py and the
// SR-RSS two-share attack's candidate count and equal-value components of attacks.py.
#include <algorithm>

#include "common.hpp"

namespace scn {
namespace {

//: Python's −((−a) // b): the ceiling of a / b (attacks._cdiv).
inline i64 cdiv(i64 a, i64 b) { return -pyfloordiv(-a, b); }

inline int64_t find(i64* parent, int64_t i) {
  int64_t root = i;
  while (parent[root] != root) root = parent[root];
  while (parent[i] != root) {
    const int64_t nxt = parent[i];
    parent[i] = root;
    i = nxt;
  }
  return root;
}

template <class T>
void components(const T* vals, int64_t nz, int64_t ny, int64_t nx, i64* parent) {
  for (int64_t z = 0; z < nz; ++z)
    for (int64_t y = 0; y < ny; ++y)
      for (int64_t x = 0; x < nx; ++x) {
        const int64_t i = (z * ny + y) * nx + x;
        for (int64_t dz = 0; dz < 2; ++dz)
          for (int64_t dy = -1; dy < 2; ++dy)
            for (int64_t dx = -1; dx < 2; ++dx) {
              if (dz == 0 && (dy < 0 || (dy == 0 && dx <= 0))) continue;  // 13 forward of 26
              const int64_t zz = z + dz, yy = y + dy, xx = x + dx;
              if (yy < 0 || yy >= ny || xx < 0 || xx >= nx || zz >= nz) continue;
              const int64_t j = (zz * ny + yy) * nx + xx;
              if (vals[j] != vals[i]) continue;
              const int64_t a = find(parent, i), b = find(parent, j);
              if (a != b) parent[std::max(a, b)] = std::min(a, b);
            }
      }
  const int64_t n = nz * ny * nx;
  for (int64_t i = 0; i < n; ++i) parent[i] = find(parent, i);
}

}  // namespace

void register_eval(nb::module_& m) {
  // Shuffle out in place; j uniform on [0, i] by Lemire's multiply-and-reject on 32-bit
  // words. Returns False if the words ran out (the caller redraws).
  m.def("fisher_yates", [](nb::handle out_, nb::handle words_) -> bool {
    Out out = out_array(out_, DT::i64, 1, "out");
    In words = in_array(words_, DT::u32, 1, "words");
    const int64_t n = count_of(out), nw = count_of(words);
    i64* po = wdata<i64>(out);
    const uint32_t* pw = cdata<uint32_t>(words);
    nb::gil_scoped_release rel;
    const u64 mask = 0xFFFFFFFFu;
    int64_t pos = 0;
    for (int64_t i = n - 1; i > 0; --i) {
      const u64 bound = static_cast<u64>(i + 1);
      if (pos >= nw) return false;
      u64 mm = static_cast<u64>(pw[pos++]) * bound;
      u64 low = mm & mask;
      if (low < bound) {
        const u64 thresh = ((u64(1) << 32) - bound) % bound;
        while (low < thresh) {
          if (pos >= nw) return false;
          mm = static_cast<u64>(pw[pos++]) * bound;
          low = mm & mask;
        }
      }
      const int64_t j = static_cast<int64_t>(mm >> 32);  // <= i
      std::swap(po[i], po[j]);
    }
    return true;
  });

  // Per voxel: the number of (R, G, B) in [0,255]^3 with R + sG + tB = E and
  // ulo <= G + sB <= uhi, the candidate nearest the centroid, each channel's min and max
  m.def("rss_candidates", [](nb::handle e_, nb::handle lo_, nb::handle hi_, i64 s, i64 t,
                             nb::handle count_, nb::handle guess_, nb::handle cmin_,
                             nb::handle cmax_) {
    In ea = in_array(e_, DT::i64, 1, "e"), la = in_array(lo_, DT::i64, 1, "u_lo");
    In ha = in_array(hi_, DT::i64, 1, "u_hi");
    Out cnt = out_array(count_, DT::i64, 1, "count"), gs = out_array(guess_, DT::i64, 2, "guess");
    Out mn = out_array(cmin_, DT::i64, 2, "cmin"), mx = out_array(cmax_, DT::i64, 2, "cmax");
    const int64_t n = count_of(ea);
    need_size(count_of(la), n, "u_lo");
    need_size(count_of(ha), n, "u_hi");
    need_size(count_of(cnt), n, "count");
    for (const Out* a : {&gs, &mn, &mx}) {
      need_size(static_cast<int64_t>(a->shape(0)), n, "guess/cmin/cmax");
      need_size(static_cast<int64_t>(a->shape(1)), 3, "guess/cmin/cmax");
    }
    if (s < 1 || t < 1) fail("s and t must be positive");
    const i64 *pe = cdata<i64>(ea), *pl = cdata<i64>(la), *ph = cdata<i64>(ha);
    i64 *pc = wdata<i64>(cnt), *pg = wdata<i64>(gs), *pmn = wdata<i64>(mn), *pmx = wdata<i64>(mx);
    nb::gil_scoped_release rel;
    for (int64_t v = 0; v < n; ++v) {
      const i64 e = pe[v], ulo = pl[v], uhi = ph[v];
      i64 cnum = 0;
      double sr = 0.0, sg = 0.0, sb = 0.0;
      i64 rmin = 256, gmin = 256, bmin = 256, rmax = -1, gmax = -1, bmax = -1;
      for (i64 b = 0; b < 256; ++b) {
        const i64 rest = wsub(e, wmul(t, b));
        if (rest < 0) break;
        const i64 glo = std::max({i64(0), cdiv(rest - 255, s), wsub(ulo, wmul(s, b))});
        const i64 ghi = std::min({i64(255), pyfloordiv(rest, s), wsub(uhi, wmul(s, b))});
        if (ghi < glo) continue;
        const i64 mcount = ghi - glo + 1;
        cnum += mcount;
        sg += 0.5 * static_cast<double>(glo + ghi) * static_cast<double>(mcount);
        sr += (static_cast<double>(rest) -
               static_cast<double>(s) * 0.5 * static_cast<double>(glo + ghi)) *
              static_cast<double>(mcount);
        sb += static_cast<double>(b * mcount);
        rmin = std::min(rmin, rest - s * ghi);
        rmax = std::max(rmax, rest - s * glo);
        gmin = std::min(gmin, glo);
        gmax = std::max(gmax, ghi);
        bmin = std::min(bmin, b);
        bmax = std::max(bmax, b);
      }
      pc[v] = cnum;
      i64* g3 = pg + 3 * v;
      if (cnum == 0) {
        g3[0] = g3[1] = g3[2] = 0;
        continue;
      }
      pmn[3 * v] = rmin, pmn[3 * v + 1] = gmin, pmn[3 * v + 2] = bmin;
      pmx[3 * v] = rmax, pmx[3 * v + 1] = gmax, pmx[3 * v + 2] = bmax;
      const double dn = static_cast<double>(cnum);
      const double rc = sr / dn, gc = sg / dn, bc = sb / dn;
      double best = 1e300;
      for (i64 b = bmin; b <= bmax; ++b) {
        const i64 rest = wsub(e, wmul(t, b));
        const i64 glo = std::max({i64(0), cdiv(rest - 255, s), wsub(ulo, wmul(s, b))});
        const i64 ghi = std::min({i64(255), pyfloordiv(rest, s), wsub(uhi, wmul(s, b))});
        if (ghi < glo) continue;
        // (rest − sG − rc)² + (G − gc)² is a convex parabola in G: round its vertex
        i64 g = f2i(std::floor((gc + static_cast<double>(s) * (static_cast<double>(rest) - rc)) /
                                   (1.0 + static_cast<double>(s * s)) +
                               0.5));
        g = std::min(std::max(g, glo), ghi);
        const i64 r = rest - s * g;
        const double dr = static_cast<double>(r) - rc, dg = static_cast<double>(g) - gc,
                     db = static_cast<double>(b) - bc;
        const double d = (dr * dr + dg * dg) + db * db;
        if (d < best) {
          best = d;
          g3[0] = r, g3[1] = g, g3[2] = b;
        }
      }
    }
  });

  // Labels of the 26-connected components of equal value of a 3-D array (int64 or
  // float64): parent (flat, = arange on entry) <- the smallest flat index of each component
  m.def("components", [](nb::handle vals_, nb::handle parent_) {
    In v;
    if (!nb::try_cast(vals_, v, false) || v.ndim() != 3) fail("values must be a 3-D array");
    need_contig(v, "values");
    const DT dt = dtype_of(v.dtype());
    if (dt != DT::i64 && dt != DT::f64) fail("values must be int64 or float64");
    Out par = out_array(parent_, DT::i64, 1, "parent");
    const int64_t nz = static_cast<int64_t>(v.shape(0)), ny = static_cast<int64_t>(v.shape(1)),
                  nx = static_cast<int64_t>(v.shape(2));
    const int64_t n = nz * ny * nx;
    need_size(count_of(par), n, "parent");
    i64* pp = wdata<i64>(par);
    for (int64_t i = 0; i < n; ++i)
      if (pp[i] < 0 || pp[i] >= n) fail("parent must hold indices of the array");
    nb::gil_scoped_release rel;
    if (dt == DT::i64)
      components(cdata<i64>(v), nz, ny, nx, pp);
    else
      components(cdata<double>(v), nz, ny, nx, pp);
  });
}

}  // namespace scn
