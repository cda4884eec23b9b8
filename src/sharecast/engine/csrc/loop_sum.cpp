// Ray sums without opacity: the plain float line integral and the secret-shared X-ray sum.
// They read every sample of the ray's interval (no opacity, no skipping, no termination),
// on the dense layout only (checked by the caller), so the opacity type never matters.
#include <stdexcept>

#include "dispatch.hpp"
#include "kernels.hpp"
#include "loop.hpp"

SC_ISA_BEGIN

void cast_raysum(const Values& v, const Grids& g, const Cam& c, const March& m, const Params& p,
                 int nch, double* out_c, double* out_a) {
  with_value_type(v.t, [&](auto vt) {
    using V = decltype(vt);
    cast_loop<RaySumArith, V, uint8_t>(v, g, c, m, p, 0, nch, out_c, out_a);
  });
}

void cast_xray(const Values& v, const Grids& g, const Cam& c, const March& m, const Params& p,
               int nch, int64_t* out_c, double* out_a) {
  if (v.t != DType::i64) throw std::invalid_argument("X-ray shares must be int64");
  cast_loop<XRayArith, int64_t, uint8_t>(v, g, c, m, p, 0, nch, out_c, out_a);
}

SC_ISA_END
