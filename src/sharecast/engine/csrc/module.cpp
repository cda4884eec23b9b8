// Python bindings of the render engine (nanobind). Every entry point checks what it reads
// (dtypes, C-contiguity, shapes, the brick table against the pool) before it releases the GIL
// and runs, so the kernels' indices stay inside their arrays whatever Python passes.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <vector>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kernels.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace sc {

static std::atomic<int> g_threads{0};

int engine_threads() {
  const int t = g_threads.load(std::memory_order_relaxed);
  return t > 0 ? t : omp_get_max_threads();
}

}  // namespace sc

#ifdef SC_HAVE_AVX2
extern "C" const sc::KernelTable* sc_kernels_avx2();
#endif
#ifdef SC_HAVE_AVX512
extern "C" const sc::KernelTable* sc_kernels_avx512();
#endif

namespace {

//: The instruction sets this build holds, best last, and whether this CPU runs each.
struct IsaEntry {
  const char* name;
  const sc::KernelTable* (*table)();
  bool (*supported)();
};

bool always() { return true; }
#if defined(__x86_64__) || defined(_M_X64)
bool cpu_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi2");
}
bool cpu_avx512() {
  __builtin_cpu_init();
  return cpu_avx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
}
#endif

const IsaEntry ISAS[] = {
    {"base", &sc_kernels_base, &always},
#ifdef SC_HAVE_AVX2
    {"avx2", &sc_kernels_avx2, &cpu_avx2},
#endif
#ifdef SC_HAVE_AVX512
    {"avx512", &sc_kernels_avx512, &cpu_avx512},
#endif
};

std::atomic<const sc::KernelTable*> g_table{nullptr};

const sc::KernelTable& kt() { return *g_table.load(std::memory_order_acquire); }

//: select the named set (empty: the best this CPU runs); false if unknown or unsupported
bool select_isa(const std::string& name) {
  const sc::KernelTable* pick = nullptr;
  for (const IsaEntry& e : ISAS)
    if (e.supported() && (name.empty() || name == e.name)) pick = e.table();
  if (pick == nullptr) return false;
  g_table.store(pick, std::memory_order_release);
  return true;
}

}  // namespace

namespace {

using sc::DType;
using In = nb::ndarray<nb::ro, nb::device::cpu>;
using Out = nb::ndarray<nb::device::cpu>;

[[noreturn]] void fail(const std::string& what) { throw nb::value_error(what.c_str()); }

DType dtype_of(const nb::dlpack::dtype& d, const char* name) {
  using C = nb::dlpack::dtype_code;
  const auto code = static_cast<C>(d.code);
  if (d.lanes == 1) {
    if (code == C::UInt && d.bits == 8) return DType::u8;
    if (code == C::UInt && d.bits == 16) return DType::u16;
    if (code == C::Int && d.bits == 16) return DType::i16;
    if (code == C::Int && d.bits == 32) return DType::i32;
    if (code == C::Int && d.bits == 64) return DType::i64;
    if (code == C::Float && d.bits == 32) return DType::f32;
    if (code == C::Float && d.bits == 64) return DType::f64;
  }
  fail(std::string(name) + ": unsupported dtype (the engine reads uint8, uint16, int16, int32, "
                           "int64, float32 and float64)");
}

template <class A>
void need_contig(const A& a, const char* name) {
  for (size_t k = 0; k < a.ndim(); ++k)
    if (a.shape(k) == 0) return;  // an empty array has no element to misread (numpy's strides may be 0)
  int64_t expect = 1;
  for (size_t k = a.ndim(); k-- > 0;) {
    if (a.shape(k) != 1 && a.stride(k) != expect) fail(std::string(name) + " must be C-contiguous");
    expect *= static_cast<int64_t>(a.shape(k));
  }
}

template <class A>
int64_t count(const A& a) {
  int64_t n = 1;
  for (size_t k = 0; k < a.ndim(); ++k) n *= static_cast<int64_t>(a.shape(k));
  return n;
}

In array_in(nb::handle h, const char* name) {
  In a;
  if (!nb::try_cast(h, a)) fail(std::string(name) + " must be a numpy array");
  need_contig(a, name);
  return a;
}

template <class T>
const T* typed(const In& a, DType want, const char* name) {
  if (dtype_of(a.dtype(), name) != want) fail(std::string(name) + " has the wrong dtype");
  return static_cast<const T*>(a.data());
}

template <class T>
T* typed_out(const Out& a, DType want, int64_t n, const char* name) {
  need_contig(a, name);
  if (dtype_of(a.dtype(), name) != want) fail(std::string(name) + " has the wrong dtype");
  if (count(a) != n) fail(std::string(name) + " has the wrong size");
  return static_cast<T*>(a.data());
}

int64_t geti(nb::handle o, const char* attr) { return nb::cast<int64_t>(nb::int_(o.attr(attr))); }
double getf(nb::handle o, const char* attr) { return nb::cast<double>(nb::float_(o.attr(attr))); }
bool getb(nb::handle o, const char* attr) { return nb::cast<bool>(nb::bool_(o.attr(attr))); }

void vec3(nb::handle o, const char* attr, double out[3]) {
  In a = array_in(o.attr(attr), attr);
  if (count(a) != 3) fail(std::string("camera ") + attr + " must hold 3 values");
  const double* p = typed<double>(a, DType::f64, attr);
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(p[k])) fail(std::string("camera ") + attr + " must be finite");
    out[k] = p[k];
  }
}

//: kept alive while a kernel runs (the arrays the structs point into)
struct Keep {
  In a[16];
  int n = 0;
  const In& add(In x) { return a[n++] = std::move(x); }
};

sc::Cam camera_of(nb::handle c) {
  sc::Cam k;
  vec3(c, "eye", k.eye);
  vec3(c, "forward", k.fwd);
  vec3(c, "right", k.right);
  vec3(c, "up", k.up);
  vec3(c, "origin", k.origin);
  vec3(c, "spacing", k.spacing);
  k.tan_half_fov = getf(c, "tan_half_fov");
  k.aspect = getf(c, "aspect");
  k.parallel_scale = getf(c, "parallel_scale");
  k.parallel = getb(c, "parallel");
  k.width = geti(c, "width");
  k.height = geti(c, "height");
  if (k.width < 1 || k.height < 1 || k.width > (1 << 16) || k.height > (1 << 16))
    fail("camera width and height must be 1 .. 65536");
  for (double v : {k.tan_half_fov, k.aspect, k.parallel_scale})
    if (!std::isfinite(v)) fail("camera parameters must be finite");
  for (int i = 0; i < 3; ++i)
    if (!(k.spacing[i] > 0.0)) fail("spacing must be positive");
  return k;
}

sc::March march_of(nb::handle m, Keep& keep) {
  sc::March k;
  k.step = getf(m, "step");
  k.tau = getf(m, "tau");
  if (!(std::isfinite(k.step) && k.step > 0.0)) fail("step must be a positive finite number");
  if (!(k.tau >= 0.0 && k.tau < 1.0)) fail("tau must be in [0, 1)");
  k.skip = getb(m, "skip");
  k.jitter = getb(m, "jitter");
  const In& box = keep.add(array_in(m.attr("box"), "march.box"));
  if (count(box) != 6) fail("march.box must be (2, 3)");
  const double* b = typed<double>(box, DType::f64, "march.box");
  for (int i = 0; i < 6; ++i) {
    if (std::isnan(b[i])) fail("march.box must not hold NaN");
    k.box[i / 3][i % 3] = b[i];
  }
  const In& pl = keep.add(array_in(m.attr("planes"), "march.planes"));
  if (count(pl) % 4) fail("march.planes must be (m, 4)");
  k.planes = typed<double>(pl, DType::f64, "march.planes");
  k.nplanes = count(pl) / 4;
  k.opacity_scale = getf(m, "opacity_scale");
  if (!(std::isfinite(k.opacity_scale) && k.opacity_scale >= 0.0)) fail("opacity scale must be finite, >= 0");
  const In& ca = keep.add(array_in(m.attr("curve_a"), "march.curve_a"));
  const In& cg = keep.add(array_in(m.attr("curve_g"), "march.curve_g"));
  const In& cs = keep.add(array_in(m.attr("curve_slope"), "march.curve_slope"));
  k.ncurve = count(ca);
  if (k.ncurve == 1 || count(cg) != k.ncurve || (k.ncurve > 0 && count(cs) != k.ncurve - 1))
    fail("the opacity curve needs >= 2 points and one slope per segment");
  k.curve_a = typed<double>(ca, DType::f64, "march.curve_a");
  k.curve_g = typed<double>(cg, DType::f64, "march.curve_g");
  k.curve_slope = typed<double>(cs, DType::f64, "march.curve_slope");
  return k;
}

void grid3(nb::handle g, const char* attr, Keep& keep, const void*& ptr, int64_t dim[3], DType want) {
  const In& a = keep.add(array_in(g.attr(attr), attr));
  if (a.ndim() != 3) fail(std::string(attr) + " must be 3-D");
  if (dtype_of(a.dtype(), attr) != want) fail(std::string(attr) + " has the wrong dtype");
  for (int k = 0; k < 3; ++k) dim[k] = static_cast<int64_t>(a.shape(k));
  ptr = a.data();
}

//: the expected block-grid shape of 2^shift-cell blocks: floor((n − 2) / B) + 1 per axis
bool block_shape_ok(const int64_t dim[3], int64_t nz, int64_t ny, int64_t nx, int64_t shift) {
  const int64_t b = int64_t(1) << shift;
  return dim[0] == (nz - 2) / b + 1 && dim[1] == (ny - 2) / b + 1 && dim[2] == (nx - 2) / b + 1;
}

sc::Grids grids_of(nb::handle g, Keep& keep) {
  sc::Grids k;
  const In& a = keep.add(array_in(g.attr("alpha"), "grids.alpha"));
  const DType at = dtype_of(a.dtype(), "grids.alpha");
  if (at != DType::u8 && at != DType::f32) fail("opacity must be float32 or uint8");
  k.alpha = a.data();
  k.alpha_u8 = at == DType::u8;
  k.rows = count(a);
  const In& lut = keep.add(array_in(g.attr("lut"), "grids.lut"));
  if (count(lut) != 256) fail("the opacity lut must hold 256 values");
  k.lut = typed<float>(lut, DType::f32, "grids.lut");
  const In& t = keep.add(array_in(g.attr("table"), "grids.table"));
  k.table = typed<int64_t>(t, DType::i64, "grids.table");
  k.ntable = count(t);
  k.shift = static_cast<uint64_t>(geti(g, "shift"));
  k.tby = static_cast<uint64_t>(geti(g, "tby"));
  k.tbz = static_cast<uint64_t>(geti(g, "tbz"));
  k.sy = static_cast<uint64_t>(geti(g, "sy"));
  k.sz = static_cast<uint64_t>(geti(g, "sz"));
  k.bvol = static_cast<uint64_t>(geti(g, "bvol"));
  k.nz = geti(g, "nz");
  k.ny = geti(g, "ny");
  k.nx = geti(g, "nx");
  if (k.nz < 2 || k.ny < 2 || k.nx < 2 || k.nz > (1 << 20) || k.ny > (1 << 20) || k.nx > (1 << 20))
    fail("every grid axis needs 2 .. 2^20 voxels");
  const void* p;
  grid3(g, "coarse", keep, p, k.cdim, DType::f32);
  k.coarse = static_cast<const float*>(p);
  grid3(g, "fine", keep, p, k.fdim, DType::f32);
  k.fine = static_cast<const float*>(p);
  grid3(g, "dist", keep, p, k.ddim, DType::u8);
  k.dist = static_cast<const uint8_t*>(p);
  k.coarse_shift = geti(g, "coarse_shift");
  k.fine_shift = geti(g, "fine_shift");
  k.dist_shift = geti(g, "dist_shift");
  // the layout: a dense volume (one brick, shift 62) or a brick pool behind a table
  if (k.shift == 62) {
    if (k.ntable != 1 || k.table[0] != 0 || k.sy != uint64_t(k.nx) || k.sz != uint64_t(k.nx * k.ny) ||
        k.rows != k.nx * k.ny * k.nz || k.bvol != uint64_t(k.rows))
      fail("the dense layout's strides, table or opacity do not fit the grid");
  } else {
    if (k.shift < 1 || k.shift > 20) fail("brick shift must be 1 .. 20");
    const int64_t b = int64_t(1) << k.shift;
    const int64_t cz = (k.nz + b - 1) / b, cy = (k.ny + b - 1) / b, cx = (k.nx + b - 1) / b;
    if (k.ntable != cx * cy * cz || k.tby != uint64_t(cx) || k.tbz != uint64_t(cx * cy) ||
        k.sy != uint64_t(b) || k.sz != uint64_t(b * b) || k.bvol != uint64_t(b * b * b) ||
        k.rows % (b * b * b))
      fail("the brick table or strides do not fit the grid");
    const int64_t slots = k.rows / (b * b * b);
    for (int64_t i = 0; i < k.ntable; ++i)
      if (k.table[i] < -1 || k.table[i] >= slots) fail("the brick table names a slot beyond the pool");
  }
  if (k.coarse_shift < 0 || k.coarse_shift > 20 || k.fine_shift < 0 || k.fine_shift > 20 ||
      !block_shape_ok(k.cdim, k.nz, k.ny, k.nx, k.coarse_shift) ||
      !block_shape_ok(k.fdim, k.nz, k.ny, k.nx, k.fine_shift))
    fail("the block-maximum grids do not fit the volume");
  if (k.dist_shift < 63 && (k.dist_shift < 0 || !block_shape_ok(k.ddim, k.nz, k.ny, k.nx, k.dist_shift)))
    fail("the distance grid does not fit the volume");
  return k;
}

sc::Params params_of(sc::Arith a, nb::handle p) {
  sc::Params k;
  switch (a) {
    case sc::Arith::floating:
      break;
    case sc::Arith::raysum:
      k.step = getf(p, "step");
      break;
    case sc::Arith::fixed:
    case sc::Arith::packed:
      k.q = geti(p, "q");
      k.qinv = getf(p, "qinv");
      k.scale_d = getf(p, "scale_d");
      k.scale_f = getf(p, "scale_f");
      k.wide = getb(p, "wide");
      if (k.q < 2 || k.q >= (int64_t(1) << 62)) fail("q must be in [2, 2^62)");
      if (!k.wide && !(k.q > 2048 && k.q < (int64_t(1) << 52))) fail("the fast path needs 2^11 < q < 2^52");
      break;
    case sc::Arith::xray:
      k.q = geti(p, "q");
      k.qinv = getf(p, "qinv");
      k.scale = getf(p, "scale");
      if (!(k.q > 2048 && k.q < (int64_t(1) << 52))) fail("the X-ray sum needs 2^11 < q < 2^52");
      break;
  }
  return k;
}

sc::Arith arith_of(const std::string& s) {
  if (s == "float") return sc::Arith::floating;
  if (s == "fixed") return sc::Arith::fixed;
  if (s == "packed") return sc::Arith::packed;
  if (s == "raysum") return sc::Arith::raysum;
  if (s == "xray") return sc::Arith::xray;
  fail("unknown sample arithmetic '" + s + "'");
}

bool int_acc(sc::Arith a) { return a == sc::Arith::fixed || a == sc::Arith::packed || a == sc::Arith::xray; }
bool composites(sc::Arith a) { return a == sc::Arith::floating || a == sc::Arith::fixed || a == sc::Arith::packed; }

void cast(const std::string& arith, nb::handle values, nb::handle grids, nb::handle cam,
          nb::handle march, nb::handle params, int64_t seg_shift, Out out_c, Out out_a) {
  const sc::Arith a = arith_of(arith);
  Keep keep;
  const In& v = keep.add(array_in(values, "values"));
  if (v.ndim() != 2) fail("values must be (rows, C)");
  sc::Values vals{v.data(), dtype_of(v.dtype(), "values"), static_cast<int64_t>(v.shape(0)),
                  static_cast<int64_t>(v.shape(1))};
  const sc::Grids g = grids_of(grids, keep);
  const sc::Cam c = camera_of(cam);
  const sc::March m = march_of(march, keep);
  const sc::Params p = params_of(a, params);
  if (vals.rows != g.rows) fail("values and opacity have different row counts");
  if (vals.cols < 1 || vals.cols > sc::MAX_CH) fail("values need 1 .. 8 channels");
  int nch = static_cast<int>(vals.cols);
  if (a == sc::Arith::packed) {
    if (vals.cols != 2) fail("a packed pool holds 2 words per voxel");
    nch = 3;
  }
  if (!composites(a) && g.shift != 62) fail("a sum without opacity reads every voxel: it needs a dense volume");
  if (seg_shift < 1 || seg_shift > 20) fail("segment shift must be 1 .. 20");
  const int64_t rays = c.width * c.height;
  double* oa = typed_out<double>(out_a, DType::f64, rays, "out_a");
  if (int_acc(a)) {
    int64_t* oc = typed_out<int64_t>(out_c, DType::i64, rays * nch, "out_c");
    nb::gil_scoped_release nogil;
    if (a == sc::Arith::xray)
      kt().cast_xray(vals, g, c, m, p, nch, oc, oa);
    else
      kt().cast_fixed(a == sc::Arith::packed, vals, g, c, m, p, seg_shift, nch, oc, oa);
  } else {
    double* oc = typed_out<double>(out_c, DType::f64, rays * nch, "out_c");
    nb::gil_scoped_release nogil;
    if (a == sc::Arith::raysum)
      kt().cast_raysum(vals, g, c, m, p, nch, oc, oa);
    else
      kt().cast_float(vals, g, c, m, p, seg_shift, nch, oc, oa);
  }
}

bool plan(nb::handle grids, nb::handle cam, nb::handle march, bool comp, int64_t shift, In counts,
          int64_t ray0, Out seg_n, Out seg_b, Out seg_t, Out seg_i0, Out seg_i1, Out out_a) {
  Keep keep;
  const sc::Grids g = grids_of(grids, keep);
  const sc::Cam c = camera_of(cam);
  const sc::March m = march_of(march, keep);
  if (g.shift != 62) fail("the opacity pass reads the dense opacity layout");
  need_contig(counts, "counts");
  if (count(counts) != 3) fail("counts must hold 3 values");
  const int64_t* cn = typed<int64_t>(counts, DType::i64, "counts");
  if (shift < 1 || shift > 20) fail("brick shift must be 1 .. 20");
  const int64_t b = int64_t(1) << shift;
  if (cn[0] != (g.nz + b - 1) / b || cn[1] != (g.ny + b - 1) / b || cn[2] != (g.nx + b - 1) / b)
    fail("brick counts do not fit the grid");
  const int64_t n = count(seg_n);
  if (seg_b.ndim() != 2 || static_cast<int64_t>(seg_b.shape(0)) != n) fail("segment scratch must be (n, cap)");
  const int64_t cap = static_cast<int64_t>(seg_b.shape(1));
  if (ray0 < 0 || ray0 + n > c.width * c.height) fail("rays beyond the image");
  int64_t* sn = typed_out<int64_t>(seg_n, DType::i64, n, "seg_n");
  int64_t* sb = typed_out<int64_t>(seg_b, DType::i64, n * cap, "seg_b");
  double* st = typed_out<double>(seg_t, DType::f64, n * cap, "seg_t");
  int64_t* s0 = typed_out<int64_t>(seg_i0, DType::i64, n * cap, "seg_i0");
  int64_t* s1 = typed_out<int64_t>(seg_i1, DType::i64, n * cap, "seg_i1");
  double* oa = typed_out<double>(out_a, DType::f64, n, "out_a");
  nb::gil_scoped_release nogil;
  return kt().plan_pass(g, c, m, comp, shift, cn, ray0, n, cap, sn, sb, st, s0, s1, oa);
}

bool brick(const std::string& arith, In values, In alpha, In origin, In shape, In brk, int64_t shift,
           nb::handle cam, nb::handle march, nb::handle params, In pix, In t_entry, In i0, In i1,
           Out out) {
  const sc::Arith a = arith_of(arith);
  Keep keep;
  sc::BrickArgs b;
  need_contig(values, "values");
  if (values.ndim() != 4) fail("brick values must be (lz, ly, lx, C)");
  for (int k = 0; k < 3; ++k) b.box[k] = static_cast<int64_t>(values.shape(k));
  b.vals = sc::Values{values.data(), dtype_of(values.dtype(), "values"),
                      b.box[0] * b.box[1] * b.box[2], static_cast<int64_t>(values.shape(3))};
  if (b.vals.cols < 1 || b.vals.cols > sc::MAX_CH) fail("values need 1 .. 8 channels");
  if (b.box[0] < 2 || b.box[1] < 2 || b.box[2] < 2) fail("a brick's box needs 2 voxels per axis");
  need_contig(alpha, "alpha");
  if (composites(a)) {
    if (alpha.ndim() != 3 || count(alpha) != b.vals.rows) fail("brick opacity must match its values");
    b.alpha = typed<float>(alpha, DType::f32, "alpha");
  } else {
    b.alpha = nullptr;
  }
  for (auto* t : {&origin, &shape, &brk}) {
    need_contig(*t, "brick index");
    if (count(*t) != 3) fail("origin, shape and brick hold 3 values");
  }
  const int64_t* o = typed<int64_t>(origin, DType::i64, "origin");
  const int64_t* s = typed<int64_t>(shape, DType::i64, "shape");
  const int64_t* bi = typed<int64_t>(brk, DType::i64, "brick");
  if (shift < 1 || shift > 20) fail("brick shift must be 1 .. 20");
  for (int k = 0; k < 3; ++k) {
    b.origin[k] = o[k];
    b.shape[k] = s[k];
    b.brick[k] = bi[k];
    // the brick's cells (origin .. origin + B − 1, clamped) and their far corners lie in the box
    const int64_t lo = bi[k] << shift;
    const int64_t hi_cell = std::min(lo + (int64_t(1) << shift) - 1, s[k] - 2);
    if (!(s[k] >= 2 && o[k] == lo && hi_cell + 1 - o[k] < b.box[k] && o[k] + b.box[k] <= s[k]))
      fail("the brick's box does not hold its cells");
  }
  b.shift = shift;
  const int64_t n = count(pix);
  for (auto* t : {&pix, &t_entry, &i0, &i1}) {
    need_contig(*t, "segments");
    if (count(*t) != n) fail("segment arrays differ in length");
  }
  b.pix = typed<int64_t>(pix, DType::i64, "pix");
  b.t_entry = typed<double>(t_entry, DType::f64, "t_entry");
  b.i0 = typed<int64_t>(i0, DType::i64, "i0");
  b.i1 = typed<int64_t>(i1, DType::i64, "i1");
  b.nseg = n;
  b.nch = static_cast<int>(b.vals.cols);
  const sc::Cam c = camera_of(cam);
  const sc::March m = march_of(march, keep);
  const sc::Params p = params_of(a, params);
  for (int64_t k = 0; k < n; ++k)
    if (b.pix[k] < 0 || b.pix[k] >= c.width * c.height) fail("a segment names a pixel beyond the image");
  void* op = int_acc(a) ? static_cast<void*>(typed_out<int64_t>(out, DType::i64, n * b.nch, "out"))
                        : static_cast<void*>(typed_out<double>(out, DType::f64, n * b.nch, "out"));
  nb::gil_scoped_release nogil;
  return kt().brick_pass(a, b, c, m, p, op);
}

void composite(const std::string& arith, nb::handle params, In ptr, In parts, Out out) {
  const sc::Arith a = arith_of(arith);
  const sc::Params p = params_of(a, params);
  need_contig(ptr, "ptr");
  need_contig(parts, "parts");
  const int64_t npix = count(ptr) - 1;
  if (npix < 0 || parts.ndim() != 2) fail("ptr must be (pixels + 1,), parts (segments, C)");
  const int64_t nseg = static_cast<int64_t>(parts.shape(0));
  const int nch = static_cast<int>(parts.shape(1));
  if (nch < 1 || nch > sc::MAX_CH) fail("partials need 1 .. 8 channels");
  const int64_t* pt = typed<int64_t>(ptr, DType::i64, "ptr");
  if (pt[0] != 0 || pt[npix] != nseg) fail("ptr must run from 0 to the segment count");
  for (int64_t r = 0; r < npix; ++r)
    if (pt[r + 1] < pt[r]) fail("ptr must not decrease");
  const DType want = int_acc(a) ? DType::i64 : DType::f64;
  const void* src = int_acc(a) ? static_cast<const void*>(typed<int64_t>(parts, want, "parts"))
                               : static_cast<const void*>(typed<double>(parts, want, "parts"));
  void* dst = int_acc(a) ? static_cast<void*>(typed_out<int64_t>(out, want, npix * nch, "out"))
                         : static_cast<void*>(typed_out<double>(out, want, npix * nch, "out"));
  nb::gil_scoped_release nogil;
  kt().composite_partials(a, p, pt, npix, src, nch, dst);
}

void block_max(Out out, In alpha, In lut, int64_t oz, int64_t oy, int64_t ox, int64_t nz, int64_t ny,
               int64_t nx, int64_t shift) {
  need_contig(alpha, "alpha");
  if (out.ndim() != 3 || alpha.ndim() != 3) fail("block_max reads and writes 3-D arrays");
  const DType at = dtype_of(alpha.dtype(), "alpha");
  if (at != DType::u8 && at != DType::f32) fail("opacity must be float32 or uint8");
  if (count(lut) != 256) fail("the lut must hold 256 values");
  need_contig(lut, "lut");
  const int64_t od[3] = {static_cast<int64_t>(out.shape(0)), static_cast<int64_t>(out.shape(1)),
                         static_cast<int64_t>(out.shape(2))};
  const int64_t ad[3] = {static_cast<int64_t>(alpha.shape(0)), static_cast<int64_t>(alpha.shape(1)),
                         static_cast<int64_t>(alpha.shape(2))};
  if (shift < 0 || shift > 20) fail("block shift must be 0 .. 20");
  if (oz < 0 || oy < 0 || ox < 0 || nz < 2 || ny < 2 || nx < 2) fail("bad brick origin or volume shape");
  const int64_t dims[3] = {od[0], od[1], od[2]};
  if (!block_shape_ok(dims, nz, ny, nx, shift)) fail("the block grid does not fit the volume");
  float* o = typed_out<float>(out, DType::f32, od[0] * od[1] * od[2], "out");
  const float* l = typed<float>(lut, DType::f32, "lut");
  nb::gil_scoped_release nogil;
  sc::block_max(o, od, alpha.data(), at == DType::u8, ad, l, oz, oy, ox, nz, ny, nx, int64_t(1) << shift);
}

void chessboard(In occ, int64_t cap, Out out) {
  need_contig(occ, "occ");
  if (occ.ndim() != 3) fail("the block grid must be 3-D");
  if (cap < 1 || cap > 255) fail("cap must be 1 .. 255");
  const int64_t d[3] = {static_cast<int64_t>(occ.shape(0)), static_cast<int64_t>(occ.shape(1)),
                        static_cast<int64_t>(occ.shape(2))};
  const float* o = typed<float>(occ, DType::f32, "occ");
  uint8_t* dst = typed_out<uint8_t>(out, DType::u8, d[0] * d[1] * d[2], "out");
  nb::gil_scoped_release nogil;
  sc::chessboard(o, d, cap, dst);
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "sharecast's render engine: the one ray traversal, compiled ahead of time";
  m.def("cast", &cast, "arith"_a, "values"_a, "grids"_a, "cam"_a, "march"_a, "params"_a,
        "seg_shift"_a, "out_c"_a, "out_a"_a);
  m.def("plan", &plan);
  m.def("brick", &brick);
  m.def("composite", &composite);
  m.def("block_max", &block_max);
  m.def("chessboard", &chessboard);
  m.def("set_threads", [](int n) {
    if (n < 0 || n > 4096) throw nb::value_error("threads must be 0 (all) .. 4096");
    sc::g_threads.store(n);
  });
  m.def("threads", []() { return sc::engine_threads(); });
#if defined(__clang__)
  m.attr("compiler") = "clang " __clang_version__;
#elif defined(__GNUC__)
  m.attr("compiler") = "g++ " __VERSION__;
#else
  m.attr("compiler") = "unknown";
#endif
  m.attr("openmp") = _OPENMP;
  // the instruction set: SHARECAST_ISA names one (base, avx2, avx512), else the best the CPU runs
  {
    const char* env = std::getenv("SHARECAST_ISA");
    const std::string want = env ? env : "";
    if (!select_isa(want))
      throw std::runtime_error("SHARECAST_ISA=" + want +
                               ": not an instruction set this build holds and this CPU runs "
                               "(see sharecast.engine.isas())");
  }
  m.def("isa", []() { return std::string(kt().isa); });
  m.def("isas", []() {
    std::vector<std::string> out;
    for (const IsaEntry& e : ISAS)
      if (e.supported()) out.emplace_back(e.name);
    return out;
  });
  m.def("set_isa", [](const std::string& name) {
    if (name.empty() || !select_isa(name))
      throw nb::value_error(("no instruction set '" + name + "' on this build and CPU").c_str());
  });
}
