// sharecast.sharing's kernels (formerly numba): Shamir's Horner evaluation and Lagrange
// linear combination (_shamir.py), and the subset-voting Reed–Solomon decoder (_robust.py).
// Every product is Shoup's a·c mod q with a fixed constant c (common.hpp).
#include <algorithm>
#include <vector>

#include "common.hpp"

namespace scn {
namespace {

constexpr int64_t kDecodeBlock = 2048;  // values per block (sharing._robust._BLOCK)

//: The subset-voting decoder, line for line as sharing/_robust.py documents it.
SCN_MULTIVERSION
int64_t decode(const i64* ys, int64_t m, int64_t n, const i64* subsets, int64_t ns, int64_t k,
               const i64* others, int64_t no, const i64* pc, const u64* pp, const i64* zc,
               const u64* zp, i64 e, i64 q, i64* values, uint8_t* wrong, uint8_t* uncorr) {
  int64_t bad = 0;
  int64_t last = 0;
  std::vector<i64> blk(static_cast<size_t>(m * kDecodeBlock));
  std::vector<i64> idx(kDecodeBlock), acc(kDecodeBlock), dis(kDecodeBlock);
  std::vector<uint8_t> flags(static_cast<size_t>(std::max<int64_t>(no, 1) * kDecodeBlock));
  for (int64_t b0 = 0; b0 < n; b0 += kDecodeBlock) {
    int64_t npend = std::min(kDecodeBlock, n - b0);
    for (int64_t i = 0; i < m; ++i)
      for (int64_t p = 0; p < npend; ++p) {
        i64 v = ys[i * n + b0 + p];
        if (v < 0 || v >= q) {
          ++bad;  // the caller raises: results for such values are meaningless
          v = 0;
        }
        blk[i * kDecodeBlock + p] = v;
      }
    for (int64_t p = 0; p < npend; ++p) idx[p] = b0 + p;
    int64_t best_s = last, best_n = -1;
    for (int64_t tt = 0; tt < ns; ++tt) {
      if (npend == 0) break;
      int64_t s;
      if (tt == 0)
        s = last;
      else if (tt - 1 < last)
        s = tt - 1;
      else
        s = tt;
      for (int64_t p = 0; p < npend; ++p) dis[p] = 0;
      for (int64_t o = 0; o < no; ++o) {
        for (int64_t p = 0; p < npend; ++p) acc[p] = 0;
        for (int64_t t = 0; t < k; ++t) {
          const i64 row = subsets[s * k + t];
          const i64 c = pc[(s * no + o) * k + t];
          const u64 cp = pp[(s * no + o) * k + t];
          const i64* br = &blk[row * kDecodeBlock];
          for (int64_t p = 0; p < npend; ++p) {
            acc[p] = csub(acc[p] + mulmod_shoup(br[p], c, cp, q), q);
          }
        }
        const i64 tgt = others[s * no + o];
        const i64* bt = &blk[tgt * kDecodeBlock];
        uint8_t* fo = &flags[o * kDecodeBlock];
        for (int64_t p = 0; p < npend; ++p) {
          const bool f = acc[p] != bt[p];
          fo[p] = f;
          dis[p] += f;
        }
      }
      int64_t w = 0;
      for (int64_t p = 0; p < npend; ++p) {
        const i64 j = idx[p];
        if (dis[p] <= e) {
          i64 val = 0;
          for (int64_t t = 0; t < k; ++t) {
            val += mulmod_shoup(blk[subsets[s * k + t] * kDecodeBlock + p], zc[s * k + t],
                                zp[s * k + t], q);
            val = csub(val, q);
          }
          values[j] = val;
          for (int64_t o = 0; o < no; ++o)
            if (flags[o * kDecodeBlock + p]) wrong[others[s * no + o] * n + j] = 1;
        } else {
          if (w != p) {
            for (int64_t i = 0; i < m; ++i) blk[i * kDecodeBlock + w] = blk[i * kDecodeBlock + p];
            idx[w] = j;
          }
          ++w;
        }
      }
      if (npend - w > best_n) {
        best_n = npend - w;
        best_s = s;
      }
      npend = w;
    }
    last = best_s;
    for (int64_t p = 0; p < npend; ++p) {  // no subset explains these: more than e wrong shares
      const i64 j = idx[p];
      uncorr[j] = 1;
      i64 val = 0;
      for (int64_t t = 0; t < k; ++t) {
        val += mulmod_shoup(blk[subsets[t] * kDecodeBlock + p], zc[t], zp[t], q);
        val = csub(val, q);
      }
      values[j] = val;
    }
  }
  return bad;
}

SCN_MULTIVERSION
void horner_fold(i64* pa, int64_t rs, int64_t n, int64_t mm, const i64* px, const u64* pp,
                 const i64* pd, i64 q) {
  for (int64_t p = 0; p < n; ++p) {
    const i64 x = px[p];
    const u64 xq = pp[p];
    i64* row = pa + p * rs;
    for (int64_t j = 0; j < mm; ++j) row[j] = csub(wadd(mulmod_shoup(row[j], x, xq, q), pd[j]), q);
  }
}

//: One share row of the Lagrange combination: out[j] += c·y[j] mod q for y in [0, q); returns
//: the number of y outside [0, q) (those are left to the caller's second pass).
SCN_MULTIVERSION
int64_t lincomb_row(const i64* row, i64 c, u64 cp, i64 q, i64* po, int64_t n) {
  int64_t bad = 0;
  for (int64_t j = 0; j < n; ++j) {
    const i64 y = row[j];
    const bool out = (y < 0) | (y >= q);
    bad += out;
    po[j] = csub(wadd(po[j], mulmod_shoup(out ? 0 : y, c, cp, q)), q);
  }
  return bad;
}

SCN_MULTIVERSION
void shamir_eval(const i64* ps, const i64* pc, int64_t km1, int64_t mm, const i64* px,
                 const u64* pp, int64_t n, i64 q, i64* po) {
  if (km1 == 0) {
    for (int64_t p = 0; p < n; ++p)
      for (int64_t j = 0; j < mm; ++j) po[p * mm + j] = ps[j];
    return;
  }
  // each output element is its own Horner chain, so the order of the loops does not change
  // a result: blocks of secrets (in cache) share by share, the secrets in SIMD lanes
  constexpr int64_t kB = 512;
  i64 v[kB];
  for (int64_t j0 = 0; j0 < mm; j0 += kB) {
    const int64_t nb_ = std::min(kB, mm - j0);
    for (int64_t p = 0; p < n; ++p) {
      const i64 x = px[p];
      const u64 xq = pp[p];
      const i64* top = pc + (km1 - 1) * mm + j0;
      for (int64_t j = 0; j < nb_; ++j) v[j] = top[j];
      for (int64_t i = km1 - 2; i >= 0; --i) {
        const i64* ci = pc + i * mm + j0;
        for (int64_t j = 0; j < nb_; ++j) v[j] = csub(wadd(mulmod_shoup(v[j], x, xq, q), ci[j]), q);
      }
      i64* out = po + p * mm + j0;
      const i64* sj = ps + j0;
      for (int64_t j = 0; j < nb_; ++j) out[j] = csub(wadd(mulmod_shoup(v[j], x, xq, q), sj[j]), q);
    }
  }
}

}  // namespace

void register_shamir(nb::module_& m) {
  // acc[p, j] <- (acc[p, j]·xs[p] + add[j]) mod q; acc (n, m) with contiguous rows (any row
  // stride), xs/xs_pre (n,), add (m,)
  m.def("horner_fold", [](nb::handle acc_, nb::handle xs_, nb::handle xp_, nb::handle add_,
                          i64 q) {
    Out acc;
    if (!nb::try_cast(acc_, acc, false) || dtype_of(acc.dtype()) != DT::i64 || acc.ndim() != 2)
      fail("acc must be a writeable 2-D int64 array");
    const int64_t n = static_cast<int64_t>(acc.shape(0)), mm = static_cast<int64_t>(acc.shape(1));
    if (mm > 1 && acc.stride(1) != 1) fail("acc rows must be contiguous");
    const int64_t rs = acc.stride(0);
    if (n > 1 && mm > 0 && rs < mm) fail("acc rows overlap");
    In xs = in_array(xs_, DT::i64, 1, "xs"), xp = in_array(xp_, DT::u64, 1, "xs_pre");
    In add = in_array(add_, DT::i64, 1, "add");
    need_size(count_of(xs), n, "xs");
    need_size(count_of(xp), n, "xs_pre");
    need_size(count_of(add), mm, "add");
    i64* pa = wdata<i64>(acc);
    const i64* px = cdata<i64>(xs);
    const u64* pp = cdata<u64>(xp);
    const i64* pd = cdata<i64>(add);
    nb::gil_scoped_release rel;
    horner_fold(pa, rs, n, mm, px, pp, pd, q);
  });

  // out[j] = Σ_i coeffs[i]·ys[i, j] mod q; returns the number of ys outside [0, q) (those
  // are reduced first)
  m.def("lincomb", [](nb::handle ys_, nb::handle c_, nb::handle pre_, i64 q,
                      nb::handle out_) -> int64_t {
    if (q < 1) fail("q must be positive");
    In ys = in_array(ys_, DT::i64, 2, "ys");
    In c = in_array(c_, DT::i64, 1, "coeffs"), pre = in_array(pre_, DT::u64, 1, "pre");
    Out out = out_array(out_, DT::i64, 1, "out");
    const int64_t mm = static_cast<int64_t>(ys.shape(0)), n = static_cast<int64_t>(ys.shape(1));
    need_size(count_of(c), mm, "coeffs");
    need_size(count_of(pre), mm, "pre");
    need_size(count_of(out), n, "out");
    const i64* py = cdata<i64>(ys);
    const i64* pc = cdata<i64>(c);
    const u64* pp = cdata<u64>(pre);
    i64* po = wdata<i64>(out);
    nb::gil_scoped_release rel;
    int64_t bad = 0;
    for (int64_t j = 0; j < n; ++j) po[j] = 0;
    for (int64_t i = 0; i < mm; ++i) {
      const i64* row = py + i * n;
      const int64_t b = lincomb_row(row, pc[i], pp[i], q, po, n);
      if (b) {  // rare (the caller raises): add the reduced values the fast pass left out
        bad += b;
        for (int64_t j = 0; j < n; ++j)
          if (row[j] < 0 || row[j] >= q)
            po[j] = csub(wadd(po[j], mulmod_shoup(pymod(row[j], q), pc[i], pp[i], q)), q);
      }
    }
    return bad;
  });

  // out[p, j] = (S_j + Σ_i coeffs[i-1, j]·x_p^i) mod q by Horner; secret (m,), coeffs
  // (k-1, m), xs/xs_pre (n,), out (n, m)
  m.def("shamir_eval", [](nb::handle s_, nb::handle c_, nb::handle xs_, nb::handle xp_, i64 q,
                          nb::handle out_) {
    In s = in_array(s_, DT::i64, 1, "secret"), c = in_array(c_, DT::i64, 2, "coeffs");
    In xs = in_array(xs_, DT::i64, 1, "xs"), xp = in_array(xp_, DT::u64, 1, "xs_pre");
    Out out = out_array(out_, DT::i64, 2, "out");
    const int64_t km1 = static_cast<int64_t>(c.shape(0)), mm = count_of(s);
    const int64_t n = count_of(xs);
    need_size(static_cast<int64_t>(c.shape(1)), mm, "coeffs");
    need_size(count_of(xp), n, "xs_pre");
    need_size(static_cast<int64_t>(out.shape(0)), n, "out");
    need_size(static_cast<int64_t>(out.shape(1)), mm, "out");
    const i64* ps = cdata<i64>(s);
    const i64* pc = cdata<i64>(c);
    const i64* px = cdata<i64>(xs);
    const u64* pp = cdata<u64>(xp);
    i64* po = wdata<i64>(out);
    nb::gil_scoped_release rel;
    shamir_eval(ps, pc, km1, mm, px, pp, n, q, po);
  });

  // The robust decoder (sharing._robust._decode_kernel): ys (m, N); subsets (S, k); others
  // (S, m-k); pc/pp (S, m-k, k); zc/zp (S, k); values (N,); wrong (m, N) bool; uncorr (N,)
  // bool. Returns the number of share values outside [0, q).
  m.def("robust_decode", [](nb::handle ys_, nb::handle sub_, nb::handle oth_, nb::handle pc_,
                            nb::handle pp_, nb::handle zc_, nb::handle zp_, i64 e, i64 q,
                            nb::handle val_, nb::handle wr_, nb::handle un_) -> int64_t {
    In ys = in_array(ys_, DT::i64, 2, "ys");
    In sub = in_array(sub_, DT::i64, 2, "subsets"), oth = in_array(oth_, DT::i64, 2, "others");
    In pc = in_array(pc_, DT::i64, 3, "pc"), pp = in_array(pp_, DT::u64, 3, "pp");
    In zc = in_array(zc_, DT::i64, 2, "zc"), zp = in_array(zp_, DT::u64, 2, "zp");
    Out val = out_array(val_, DT::i64, 1, "values");
    Out wr = out_array(wr_, DT::b1, 2, "wrong"), un = out_array(un_, DT::b1, 1, "uncorrectable");
    const int64_t m = static_cast<int64_t>(ys.shape(0)), n = static_cast<int64_t>(ys.shape(1));
    const int64_t ns = static_cast<int64_t>(sub.shape(0)), k = static_cast<int64_t>(sub.shape(1));
    const int64_t no = static_cast<int64_t>(oth.shape(1));
    if (ns < 1 || k < 1 || k > m || no != m - k) fail("subset tables do not fit the shares");
    need_size(static_cast<int64_t>(oth.shape(0)), ns, "others");
    for (const In* t : {&pc, &pp}) {
      need_size(static_cast<int64_t>(t->shape(0)), ns, "pc/pp");
      need_size(static_cast<int64_t>(t->shape(1)), no, "pc/pp");
      need_size(static_cast<int64_t>(t->shape(2)), k, "pc/pp");
    }
    for (const In* t : {&zc, &zp}) {
      need_size(static_cast<int64_t>(t->shape(0)), ns, "zc/zp");
      need_size(static_cast<int64_t>(t->shape(1)), k, "zc/zp");
    }
    need_size(count_of(val), n, "values");
    need_size(count_of(un), n, "uncorrectable");
    need_size(static_cast<int64_t>(wr.shape(0)), m, "wrong");
    need_size(static_cast<int64_t>(wr.shape(1)), n, "wrong");
    const i64* ps = cdata<i64>(sub);
    const i64* po = cdata<i64>(oth);
    for (int64_t i = 0; i < ns * k; ++i)
      if (ps[i] < 0 || ps[i] >= m) fail("subsets index outside the shares");
    for (int64_t i = 0; i < ns * no; ++i)
      if (po[i] < 0 || po[i] >= m) fail("others index outside the shares");
    nb::gil_scoped_release rel;
    return decode(cdata<i64>(ys), m, n, ps, ns, k, po, no, cdata<i64>(pc), cdata<u64>(pp),
                  cdata<i64>(zc), cdata<u64>(zp), e, q, wdata<i64>(val), wdata<uint8_t>(wr),
                  wdata<uint8_t>(un));
  });
}

}  // namespace scn
