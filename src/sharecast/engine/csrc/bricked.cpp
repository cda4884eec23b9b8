// Sort-last bricks: the opacity pass, the brick pass of every arithmetic and the compositor
// (instances of the one traversal's templates in loop.hpp).
#include <stdexcept>

#include "dispatch.hpp"
#include "kernels.hpp"
#include "loop.hpp"

SC_ISA_BEGIN

bool plan_pass(const Grids& g, const Cam& c, const March& m, bool composites, int64_t shift,
               const int64_t counts[3], int64_t ray0, int64_t n, int64_t cap, int64_t* seg_n,
               int64_t* seg_b, double* seg_t, int64_t* seg_i0, int64_t* seg_i1, double* out_a) {
  return with_alpha_type(g.alpha_u8, [&](auto at) {
    using AL = decltype(at);
    return plan_loop<AL>(g, c, m, composites, shift, counts, ray0, n, cap, seg_n, seg_b, seg_t,
                         seg_i0, seg_i1, out_a);
  });
}

template <class A, class V>
static bool brick_of(const BrickArgs& b, const Cam& c, const March& m, const Params& p, void* out) {
  return brick_loop<A, V>(b.vals, b.alpha, b.box, b.origin, b.shape, b.brick, b.shift, c, m, p, b.pix,
                          b.t_entry, b.i0, b.i1, b.nseg, b.nch, static_cast<typename A::Acc*>(out));
}

bool brick_pass(Arith a, const BrickArgs& b, const Cam& c, const March& m, const Params& p,
                void* out) {
  switch (a) {
    case Arith::floating:
      return with_value_type(b.vals.t, [&](auto vt) { return brick_of<FloatArith, decltype(vt)>(b, c, m, p, out); });
    case Arith::raysum:
      return with_value_type(b.vals.t, [&](auto vt) { return brick_of<RaySumArith, decltype(vt)>(b, c, m, p, out); });
    case Arith::fixed:
      if (b.vals.t != DType::i64) throw std::invalid_argument("fixed-point shares must be int64");
      return brick_of<FixedArith, int64_t>(b, c, m, p, out);
    case Arith::xray:
      if (b.vals.t != DType::i64) throw std::invalid_argument("X-ray shares must be int64");
      return brick_of<XRayArith, int64_t>(b, c, m, p, out);
    case Arith::packed:
      break;
  }
  throw std::invalid_argument("a brick pass reads unpacked values");
}

void composite_partials(Arith a, const Params& p, const int64_t* ptr, int64_t npix, const void* parts,
                        int nch, void* out) {
  switch (a) {
    case Arith::floating:
    case Arith::raysum:
      composite_loop<FloatArith>(p, ptr, npix, static_cast<const double*>(parts), nch, static_cast<double*>(out));
      return;
    case Arith::fixed:
    case Arith::packed:
      composite_loop<FixedArith>(p, ptr, npix, static_cast<const int64_t*>(parts), nch, static_cast<int64_t*>(out));
      return;
    case Arith::xray:
      composite_loop<XRayArith>(p, ptr, npix, static_cast<const int64_t*>(parts), nch, static_cast<int64_t*>(out));
      return;
  }
}

SC_ISA_END
