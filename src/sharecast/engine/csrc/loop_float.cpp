// Float compositing instances: plain renders (uint8 RGB) and SR-MSSS / SR-RSS share renders.
#include "dispatch.hpp"
#include "kernels.hpp"
#include "loop.hpp"

SC_ISA_BEGIN

void cast_float(const Values& v, const Grids& g, const Cam& c, const March& m, const Params& p,
                int64_t seg_shift, int nch, double* out_c, double* out_a) {
  with_value_type(v.t, [&](auto vt) {
    using V = decltype(vt);
    with_alpha_type(g.alpha_u8, [&](auto at) {
      using AL = decltype(at);
      cast_loop<FloatArith, V, AL>(v, g, c, m, p, seg_shift, nch, out_c, out_a);
    });
  });
}

SC_ISA_END
