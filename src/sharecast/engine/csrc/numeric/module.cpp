// sharecast.engine._numeric: the numeric kernels outside the renderer (formerly numba):
// GF(q) arrays and rejection sampling (field), Shamir sharing and robust decoding (sharing),
// the client's fast recovery (schemes), wire bit packing (wire), and the evaluation's
// shuffle and attack kernels (eval). Every entry point checks dtypes, C-contiguity and
// sizes of what it indexes before it releases the GIL and runs; the Python wrappers check
// the same first and keep the callers' signatures.
#include "common.hpp"

NB_MODULE(_numeric, m) {
  m.doc() = "sharecast's numeric kernels outside the renderer (C++17)";
  scn::register_field(m);
  scn::register_shamir(m);
  scn::register_bits(m);
  scn::register_recover(m);
  scn::register_eval(m);
}
