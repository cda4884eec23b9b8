// Entry points of the kernel translation units (one per arithmetic family, so an edit of one
// arithmetic rebuilds one file), called by the bindings in module.cpp through the table of
// the instruction set chosen at import (isa.hpp, table.cpp).
#pragma once
#include <cstdint>

#include "engine.hpp"
#include "isa.hpp"

namespace sc {

enum class Arith : int { floating = 0, fixed, packed, raysum, xray };

struct BrickArgs {
  Values vals;
  const float* alpha;
  int64_t box[3], origin[3], shape[3], brick[3];
  int64_t shift;
  const int64_t *pix, *i0, *i1;
  const double* t_entry;
  int64_t nseg;
  int nch;
};

//: The kernels of one instruction set (table.cpp builds one per set).
struct KernelTable {
  const char* isa;
  //: the one loop: out_c (rays, nch) of the arithmetic's accumulator type, out_a (rays,)
  void (*cast_float)(const Values&, const Grids&, const Cam&, const March&, const Params&, int64_t,
                     int, double*, double*);
  void (*cast_fixed)(bool packed, const Values&, const Grids&, const Cam&, const March&,
                     const Params&, int64_t, int, int64_t*, double*);
  void (*cast_raysum)(const Values&, const Grids&, const Cam&, const March&, const Params&, int,
                      double*, double*);
  void (*cast_xray)(const Values&, const Grids&, const Cam&, const March&, const Params&, int,
                    int64_t*, double*);
  bool (*brick_pass)(Arith, const BrickArgs&, const Cam&, const March&, const Params&, void* out);
  void (*composite_partials)(Arith, const Params&, const int64_t* ptr, int64_t npix,
                             const void* parts, int nch, void* out);
  bool (*plan_pass)(const Grids&, const Cam&, const March&, bool composites, int64_t shift,
                    const int64_t counts[3], int64_t ray0, int64_t n, int64_t cap, int64_t* seg_n,
                    int64_t* seg_b, double* seg_t, int64_t* seg_i0, int64_t* seg_i1, double* out_a);
};

// -- public-opacity grids (grids.cpp; baseline only: not where the time goes) ------------
void block_max(float* out, const int64_t odim[3], const void* alpha, bool alpha_u8,
               const int64_t adim[3], const float* lut, int64_t oz, int64_t oy, int64_t ox,
               int64_t nz, int64_t ny, int64_t nx, int64_t bsize);
void chessboard(const float* occ, const int64_t dim[3], int64_t cap, uint8_t* out);

}  // namespace sc

// the entries of this translation unit's instruction set
SC_ISA_BEGIN
void cast_float(const Values&, const Grids&, const Cam&, const March&, const Params&, int64_t, int,
                double*, double*);
void cast_fixed(bool packed, const Values&, const Grids&, const Cam&, const March&, const Params&,
                int64_t, int, int64_t*, double*);
void cast_raysum(const Values&, const Grids&, const Cam&, const March&, const Params&, int, double*,
                 double*);
void cast_xray(const Values&, const Grids&, const Cam&, const March&, const Params&, int, int64_t*,
               double*);
bool brick_pass(Arith, const BrickArgs&, const Cam&, const March&, const Params&, void* out);
void composite_partials(Arith, const Params&, const int64_t* ptr, int64_t npix, const void* parts,
                        int nch, void* out);
bool plan_pass(const Grids&, const Cam&, const March&, bool composites, int64_t shift,
               const int64_t counts[3], int64_t ray0, int64_t n, int64_t cap, int64_t* seg_n,
               int64_t* seg_b, double* seg_t, int64_t* seg_i0, int64_t* seg_i1, double* out_a);
SC_ISA_END

#define SC_CAT2(a, b) a##b
#define SC_CAT(a, b) SC_CAT2(a, b)
//: the table of instruction set X: extern "C" sc_kernels_X (table.cpp)
#define SC_TABLE_FN(isa) SC_CAT(sc_kernels_, isa)
extern "C" const sc::KernelTable* SC_TABLE_FN(SC_ISA)();
