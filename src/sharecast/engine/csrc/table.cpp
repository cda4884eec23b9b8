// The kernel table of the instruction set this translation unit is compiled for (isa.hpp).
#include "kernels.hpp"

#define SC_STR2(x) #x
#define SC_STR(x) SC_STR2(x)

extern "C" const sc::KernelTable* SC_TABLE_FN(SC_ISA)() {
  static const sc::KernelTable t{SC_STR(SC_ISA),       sc::cast_float, sc::cast_fixed,
                                 sc::cast_raysum,       sc::cast_xray,  sc::brick_pass,
                                 sc::composite_partials, sc::plan_pass};
  return &t;
}
