// The shared ray traversal (was render/_traverse.py and render/_skip.py): rays, clipping,
// sample positions, trilinear weights, brick addressing and empty-space skipping.
//
// Every formula is written in the order the numba kernels evaluated it, with no FMA
// contraction (-ffp-contract=off), so the sample positions, weights D_v and opacities A_s
// are bit-identical to theirs and to every other renderer's (DESIGN §1).
#pragma once
#include <cmath>
#include <cstdint>

#include "engine.hpp"
#include "isa.hpp"

SC_ISA_BEGIN

//: numba's int(x) of a float64 (LLVM fptosi as x86 executes it): out of range or NaN gives
//: INT64_MIN, so the C++ result is the numba kernels' result in every case, never UB.
inline int64_t f2i(double v) {
  if (!(v >= -9223372036854775808.0 && v < 9223372036854775808.0))
    return std::numeric_limits<int64_t>::min();
  return static_cast<int64_t>(v);
}


constexpr double INF = std::numeric_limits<double>::infinity();

struct Ray {
  double ox, oy, oz, dx, dy, dz, ix, iy, iz;
};

inline double inverse(double d) { return d != 0.0 ? 1.0 / d : 0.0; }

//: Ray r (pixel row r / W, column r % W) in voxel-index space (rays.generate_rays).
inline Ray ray_at(const Cam& c, int64_t r) {
  const int64_t row = r / c.width;
  const int64_t col = r - row * c.width;
  const double u = ((2.0 * (static_cast<double>(col) + 0.5) / static_cast<double>(c.width)) - 1.0) *
                   c.aspect;
  const double v = 1.0 - 2.0 * (static_cast<double>(row) + 0.5) / static_cast<double>(c.height);
  const double *e = c.eye, *f = c.fwd, *rt = c.right, *up = c.up;
  double ox, oy, oz, dx, dy, dz;
  if (c.parallel) {
    const double s = c.parallel_scale;
    ox = e[0] + s * (u * rt[0] + v * up[0]);
    oy = e[1] + s * (u * rt[1] + v * up[1]);
    oz = e[2] + s * (u * rt[2] + v * up[2]);
    dx = f[0];
    dy = f[1];
    dz = f[2];
  } else {
    const double th = c.tan_half_fov;
    ox = e[0];
    oy = e[1];
    oz = e[2];
    dx = f[0] + th * (u * rt[0] + v * up[0]);
    dy = f[1] + th * (u * rt[1] + v * up[1]);
    dz = f[2] + th * (u * rt[2] + v * up[2]);
    const double nrm = std::sqrt(dx * dx + dy * dy + dz * dz);
    dx = dx / nrm;
    dy = dy / nrm;
    dz = dz / nrm;
  }
  const double *org = c.origin, *sp = c.spacing;
  dx = dx / sp[0];
  dy = dy / sp[1];
  dz = dz / sp[2];
  return Ray{(ox - org[0]) / sp[0], (oy - org[1]) / sp[1], (oz - org[2]) / sp[2],
             dx, dy, dz, inverse(dx), inverse(dy), inverse(dz)};
}

//: [tn, tf] ∩ {0 <= o + t·d <= hi}
inline void slab(double o, double d, double hi, double& tn, double& tf) {
  if (d == 0.0) {
    if (o < 0.0 || o > hi) {
      tn = 1.0;
      tf = 0.0;
    }
    return;
  }
  double t1 = (0.0 - o) / d;
  double t2 = (hi - o) / d;
  if (t1 > t2) {
    const double t = t1;
    t1 = t2;
    t2 = t;
  }
  if (t1 > tn) tn = t1;
  if (t2 < tf) tf = t2;
}

inline void slab_range(double o, double d, double lo, double hi, double& tn, double& tf) {
  slab(o - lo, d, hi - lo, tn, tf);
}

//: [tn, tf] ∩ {a·p(t) + b >= 0} for plane row k of (m, 4)
inline void half_space(const Ray& ray, const double* pl, double& tn, double& tf) {
  const double g0 = pl[0] * ray.ox + pl[1] * ray.oy + pl[2] * ray.oz + pl[3];
  const double g1 = pl[0] * ray.dx + pl[1] * ray.dy + pl[2] * ray.dz;
  if (g1 == 0.0) {
    if (g0 < 0.0) {
      tn = 1.0;
      tf = 0.0;
    }
    return;
  }
  const double t = -g0 / g1;
  if (g1 > 0.0) {
    if (t > tn) tn = t;
  } else if (t < tf) {
    tf = t;
  }
}

//: The pixel's ray-start offset j in [0, 1): MurmurHash3's 32-bit finaliser of
//: (c·0x9E3779B1 + r·0x85EBCA77) mod 2^32, divided by 2^32 (public: pixel index only).
inline double jitter_offset(int64_t col, int64_t row) {
  const uint64_t m = 0xFFFFFFFFull;
  uint64_t h = (static_cast<uint64_t>(col) * 0x9E3779B1ull + static_cast<uint64_t>(row) * 0x85EBCA77ull) & m;
  h = h ^ (h >> 16);
  h = (h * 0x85EBCA6Bull) & m;
  h = h ^ (h >> 13);
  h = (h * 0xC2B2AE35ull) & m;
  h = h ^ (h >> 16);
  return static_cast<double>(h) * (1.0 / 4294967296.0);
}

inline double ray_jitter(const Cam& c, const March& m, int64_t r) {
  if (!m.jitter) return 0.0;
  const int64_t row = r / c.width;
  return jitter_offset(r - row * c.width, row);
}

//: First and last sample index (i1 < i0: the ray misses): i0 = ceil(tn/step − j),
//: i1 = floor(tf/step − j) over the (cropped) box and the clip half-spaces.
inline void sample_range(const Ray& ray, const March& m, double jit, int64_t& i0, int64_t& i1) {
  const auto& bx = m.box;
  if (bx[0][0] > bx[1][0] || bx[0][1] > bx[1][1] || bx[0][2] > bx[1][2]) {
    i0 = 1;
    i1 = 0;
    return;
  }
  double tn = 0.0, tf = INF;
  slab_range(ray.ox, ray.dx, bx[0][0], bx[1][0], tn, tf);
  slab_range(ray.oy, ray.dy, bx[0][1], bx[1][1], tn, tf);
  slab_range(ray.oz, ray.dz, bx[0][2], bx[1][2], tn, tf);
  for (int64_t k = 0; k < m.nplanes; ++k) half_space(ray, m.planes + 4 * k, tn, tf);
  if (!(tf >= tn)) {
    i0 = 1;
    i1 = 0;
    return;
  }
  i0 = f2i(std::ceil(tn / m.step - jit));
  i1 = f2i(std::floor(tf / m.step - jit));
}

//: A' = min(1, s·g(A)), g piecewise linear through (curve_a, curve_g).
inline double adjust_opacity(const March& m, double a) {
  const int64_t n = m.ncurve;
  if (n > 0) {
    int64_t k = 0;
    while (k < n - 2 && a > m.curve_a[k + 1]) ++k;
    a = m.curve_g[k] + (a - m.curve_a[k]) * m.curve_slope[k];
    if (a < 0.0) a = 0.0;
  }
  a = a * m.opacity_scale;
  return a > 1.0 ? 1.0 : a;
}

inline bool adjusts(const March& m) { return m.opacity_scale != 1.0 || m.ncurve > 0; }

//: cell index x0 and fraction of o + t·d clamped to [0, n−1]
inline uint64_t cell(double o, double d, double t, int64_t n, double& f) {
  double p = o + t * d;
  if (p < 0.0)
    p = 0.0;
  else if (p > static_cast<double>(n) - 1.0)
    p = static_cast<double>(n) - 1.0;
  uint64_t i0 = static_cast<uint64_t>(p);
  if (i0 > static_cast<uint64_t>(n - 2)) i0 = static_cast<uint64_t>(n - 2);
  f = p - static_cast<double>(i0);
  return i0;
}

struct Loc {
  uint64_t x0, y0, z0;
  double fx, fy, fz;
};

inline Loc locate(const Ray& ray, double t, int64_t nx, int64_t ny, int64_t nz) {
  Loc l;
  l.x0 = cell(ray.ox, ray.dx, t, nx, l.fx);
  l.y0 = cell(ray.oy, ray.dy, t, ny, l.fy);
  l.z0 = cell(ray.oz, ray.dz, t, nz, l.fz);
  return l;
}

//: trilinear weights D_v (paper eq. 1), corner c = 4·dz + 2·dy + dx
inline void weights(double fx, double fy, double fz, double w[8]) {
  const double gx = 1.0 - fx, gy = 1.0 - fy, gz = 1.0 - fz;
  w[0] = gx * gy * gz;
  w[1] = fx * gy * gz;
  w[2] = gx * fy * gz;
  w[3] = fx * fy * gz;
  w[4] = gx * gy * fz;
  w[5] = fx * gy * fz;
  w[6] = gx * fy * fz;
  w[7] = fx * fy * fz;
}

//: A cell's voxels: values (rows, C) and opacity (rows,) with the y and z strides of the
//: block they lie in (the pool, a brick's box, or an 8-voxel scratch cell: 2 and 4).
template <class V, class AL>
struct Vox {
  const V* v;
  const AL* a;
  uint64_t sy, sz;
  int64_t C;
  const float* lut;
};

template <class AL>
inline double alpha_value(const AL* a, const float* lut, uint64_t k) {
  if constexpr (std::is_same_v<AL, uint8_t>)
    return static_cast<double>(lut[a[k]]);
  else
    return static_cast<double>(a[k]);
}

//: A_s = min(Σ_v D_v A_v, 1) (paper eq. 2), corners in order 0..7
template <class V, class AL>
inline double opacity_at(const Vox<V, AL>& x, uint64_t b, const double w[8]) {
  const AL* a = x.a;
  const float* lut = x.lut;
  const uint64_t sy = x.sy, sz = x.sz;
  const double s = w[0] * alpha_value(a, lut, b) + w[1] * alpha_value(a, lut, b + 1) +
                   w[2] * alpha_value(a, lut, b + sy) + w[3] * alpha_value(a, lut, b + sy + 1) +
                   w[4] * alpha_value(a, lut, b + sz) + w[5] * alpha_value(a, lut, b + sz + 1) +
                   w[6] * alpha_value(a, lut, b + sz + sy) +
                   w[7] * alpha_value(a, lut, b + sz + sy + 1);
  return s > 1.0 ? 1.0 : s;
}

//: row of corner c of the cell whose corner 0 is row b
template <class V, class AL>
inline uint64_t corner_row(const Vox<V, AL>& x, uint64_t b, int c) {
  uint64_t k = b;
  if (c & 1) k += 1;
  if (c & 2) k += x.sy;
  if (c & 4) k += x.sz;
  return k;
}

//: C_s = Σ_v D_v C_v for one channel with float weights (float64, corners in order)
template <class V, class AL>
inline double channel_at(const Vox<V, AL>& x, int ch, uint64_t b, const double w[8]) {
  const V* v = x.v;
  const int64_t C = x.C;
  const uint64_t sy = x.sy, sz = x.sz;
  auto at = [&](uint64_t k) { return static_cast<double>(v[k * C + ch]); };
  return w[0] * at(b) + w[1] * at(b + 1) + w[2] * at(b + sy) + w[3] * at(b + sy + 1) +
         w[4] * at(b + sz) + w[5] * at(b + sz + 1) + w[6] * at(b + sz + sy) +
         w[7] * at(b + sz + sy + 1);
}

//: Σ_v D_v^(d) C_v for integer weights and values, in wrapping 64-bit arithmetic (exact
//: while the sum fits int64, which the fixed-point fast paths prove before they run)
template <class V, class AL>
inline int64_t channel_at_int(const Vox<V, AL>& x, int ch, uint64_t b, const int64_t dv[8]) {
  const V* v = x.v;
  const int64_t C = x.C;
  uint64_t s = 0;
  for (int c = 0; c < 8; ++c)
    s += static_cast<uint64_t>(dv[c]) * static_cast<uint64_t>(static_cast<int64_t>(v[corner_row(x, b, c) * C + ch]));
  return static_cast<int64_t>(s);
}

//: D_v^(d) = floor(D_v·scale + 1/2) as the truncation int(D_v·scale + 1/2) (D_v >= 0)
inline void fixed_weights(const double w[8], double scale, int64_t dv[8]) {
  for (int c = 0; c < 8; ++c) dv[c] = static_cast<int64_t>(w[c] * scale + 0.5);
}

// -- brick addressing ---------------------------------------------------------------------

constexpr int64_t ABSENT = -1;
constexpr int64_t GATHERED = -2;

//: Where the cell at (x0, y0, z0) is read: its corner-0 row b >= 0 in the pool (all 8
//: corners in one brick), GATHERED (corners copied into the scratch cell, strides 2 and 4,
//: absent corners read as 0) or ABSENT (corner 0's brick is absent: A_s = 0).
template <class V, class AL>
inline int64_t cell_index(const Grids& g, const Vox<V, AL>& pool, V* cv, AL* ca, uint64_t x0,
                          uint64_t y0, uint64_t z0) {
  const uint64_t s = g.shift, m = (uint64_t(1) << s) - 1;
  const int64_t slot = g.table[(z0 >> s) * g.tbz + (y0 >> s) * g.tby + (x0 >> s)];
  if (slot < 0) return ABSENT;
  const uint64_t lx = x0 & m, ly = y0 & m, lz = z0 & m;
  if (((lx + 1) | (ly + 1) | (lz + 1)) >> s) {
    const int64_t C = pool.C;
    for (int c = 0; c < 8; ++c) {
      const uint64_t x = (c & 1) ? x0 + 1 : x0;
      const uint64_t y = (c & 2) ? y0 + 1 : y0;
      const uint64_t z = (c & 4) ? z0 + 1 : z0;
      const int64_t sl = g.table[(z >> s) * g.tbz + (y >> s) * g.tby + (x >> s)];
      if (sl < 0) {
        ca[c] = 0;
        for (int64_t ch = 0; ch < C; ++ch) cv[c * C + ch] = 0;
      } else {
        const uint64_t k = static_cast<uint64_t>(sl) * g.bvol + (z & m) * g.sz + (y & m) * g.sy + (x & m);
        ca[c] = pool.a[k];
        for (int64_t ch = 0; ch < C; ++ch) cv[c * C + ch] = pool.v[k * C + ch];
      }
    }
    return GATHERED;
  }
  return static_cast<int64_t>(static_cast<uint64_t>(slot) * g.bvol + lz * g.sz + ly * g.sy + lx);
}

// -- empty-space skipping (render/_skip.py) --------------------------------------------------

//: ray parameter where it leaves the slab of blocks b − r + 1 … b + r − 1 along one axis
inline double cube_exit(double o, double inv, int64_t b, int64_t r, int64_t bsize) {
  if (inv > 0.0) return (static_cast<double>((b + r) * bsize) - o) * inv;
  if (inv < 0.0) return (static_cast<double>((b - r + 1) * bsize) - o) * inv;
  return INF;
}

//: first sample that may lie outside the empty cube of blocks within chessboard distance
//: r − 1 of block (bx, by, bz); at least i + 1
inline int64_t skip_cube(const Ray& ray, uint64_t bx, uint64_t by, uint64_t bz, int64_t r,
                         int64_t bsize, int64_t i, double inv_step, double jit) {
  double te = cube_exit(ray.ox, ray.ix, static_cast<int64_t>(bx), r, bsize);
  const double ty = cube_exit(ray.oy, ray.iy, static_cast<int64_t>(by), r, bsize);
  const double tz = cube_exit(ray.oz, ray.iz, static_cast<int64_t>(bz), r, bsize);
  if (ty < te) te = ty;
  if (tz < te) te = tz;
  int64_t nxt = f2i(std::floor(te * inv_step - jit));
  if (nxt <= i) nxt = i + 1;
  return nxt;
}

//: −1 if the sample's blocks may hold opacity, else the next sample index to visit
inline int64_t empty_skip(const Grids& g, const Ray& ray, const Loc& l, int64_t i,
                          double inv_step, double jit) {
  if (g.dist_shift < 63) {
    const uint64_t ud = static_cast<uint64_t>(g.dist_shift);
    const uint64_t bx = l.x0 >> ud, by = l.y0 >> ud, bz = l.z0 >> ud;
    const int64_t r = g.dist[(bz * g.ddim[1] + by) * g.ddim[2] + bx];
    if (r > 0) return skip_cube(ray, bx, by, bz, r, int64_t(1) << g.dist_shift, i, inv_step, jit);
    return -1;
  }
  const uint64_t uc = static_cast<uint64_t>(g.coarse_shift);
  uint64_t bx = l.x0 >> uc, by = l.y0 >> uc, bz = l.z0 >> uc;
  if (g.coarse[(bz * g.cdim[1] + by) * g.cdim[2] + bx] <= 0.0f)
    return skip_cube(ray, bx, by, bz, 1, int64_t(1) << g.coarse_shift, i, inv_step, jit);
  const uint64_t uf = static_cast<uint64_t>(g.fine_shift);
  bx = l.x0 >> uf;
  by = l.y0 >> uf;
  bz = l.z0 >> uf;
  if (g.fine[(bz * g.fdim[1] + by) * g.fdim[2] + bx] <= 0.0f)
    return skip_cube(ray, bx, by, bz, 1, int64_t(1) << g.fine_shift, i, inv_step, jit);
  return -1;
}

SC_ISA_END
