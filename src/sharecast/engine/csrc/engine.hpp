// sharecast render engine: the data every kernel reads, as plain C++ views.
//
// The Python side (sharecast.engine) validates shapes, dtypes and strides and fills these
// structs from the NamedTuples of sharecast.render (OpacityGrids, March, RayCamera); the
// kernels never see a Python object. Every index a kernel forms is bounded by the checks
// of check_grids() (module.cpp) and the clamping of cell(): nothing reads outside an array.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace sc {

enum class DType : int { u8 = 0, u16, i16, i32, i64, f32, f64 };

//: the bounded thread count of a render (module.cpp: --threads, SHARECAST_THREADS)
int engine_threads();

//: most accumulator channels a kernel handles (RGB shares: 3, packed: 3, ramp: 1)
constexpr int MAX_CH = 8;

struct Grids {
  const void* alpha = nullptr;  // (rows,) float32, or uint8 read through lut
  bool alpha_u8 = false;
  int64_t rows = 0;
  const float* lut = nullptr;  // (256,) float32(u)/255
  const int64_t* table = nullptr;
  int64_t ntable = 0;
  uint64_t shift = 62, tby = 1, tbz = 1, sy = 0, sz = 0, bvol = 0;
  int64_t nz = 0, ny = 0, nx = 0;
  const float* coarse = nullptr;
  int64_t cdim[3] = {0, 0, 0};
  int64_t coarse_shift = 5;
  const float* fine = nullptr;
  int64_t fdim[3] = {0, 0, 0};
  int64_t fine_shift = 3;
  const uint8_t* dist = nullptr;
  int64_t ddim[3] = {0, 0, 0};
  int64_t dist_shift = 63;  // 63: no distance grid
};

struct Cam {
  double eye[3], fwd[3], right[3], up[3], origin[3], spacing[3];
  double tan_half_fov = 0, aspect = 1, parallel_scale = 1;
  bool parallel = false;
  int64_t width = 0, height = 0;
};

struct March {
  double step = 1, tau = 0;
  bool skip = true, jitter = false;
  double box[2][3];
  const double* planes = nullptr;  // (nplanes, 4)
  int64_t nplanes = 0;
  double opacity_scale = 1;
  const double* curve_a = nullptr;
  const double* curve_g = nullptr;
  const double* curve_slope = nullptr;
  int64_t ncurve = 0;
};

//: the constants of every sample arithmetic (each reads its own)
struct Params {
  int64_t q = 0;
  double qinv = 0, scale_d = 0, scale_f = 0, scale = 0, step = 0;
  bool wide = false;
};

struct Values {
  const void* data = nullptr;  // (rows, cols) C order
  DType t = DType::f64;
  int64_t rows = 0, cols = 0;
};


}  // namespace sc
