// Fixed-point mod q instances (SR-MPVR): int64 share values, plain or packed pool.
#include <stdexcept>

#include "dispatch.hpp"
#include "kernels.hpp"
#include "loop.hpp"

SC_ISA_BEGIN

void cast_fixed(bool packed, const Values& v, const Grids& g, const Cam& c, const March& m,
                const Params& p, int64_t seg_shift, int nch, int64_t* out_c, double* out_a) {
  if (v.t != DType::i64) throw std::invalid_argument("fixed-point shares must be int64");
  with_alpha_type(g.alpha_u8, [&](auto at) {
    using AL = decltype(at);
    if (packed)
      cast_loop<PackedArith, int64_t, AL>(v, g, c, m, p, seg_shift, nch, out_c, out_a);
    else
      cast_loop<FixedArith, int64_t, AL>(v, g, c, m, p, seg_shift, nch, out_c, out_a);
  });
}

SC_ISA_END
