// The instruction set a kernel translation unit is compiled for (runtime dispatch).
//
// loop_float.cpp, loop_fixed.cpp, loop_sum.cpp and bricked.cpp are compiled once per
// instruction set (CMakeLists.txt: the portable baseline, and on x86-64 also with AVX2 and
// with AVX-512), each time with -DSC_ISA=<name>. Everything they define or inline lives in
// the namespace sc::<name>, so no function compiled for one instruction set can stand in
// for another's at link time (inline functions are merged by name); module.cpp picks one
// set at import from what the CPU supports (__builtin_cpu_supports). Never -march=native.
#pragma once

#ifndef SC_ISA
#define SC_ISA base
#endif

#define SC_ISA_BEGIN \
  namespace sc {     \
  inline namespace SC_ISA {
#define SC_ISA_END \
  }                \
  }
