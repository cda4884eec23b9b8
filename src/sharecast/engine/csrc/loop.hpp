// The one traversal, templated on the sample arithmetic A, the value type V and the opacity
// type AL (was render/_loop.py, and the opacity pass and brick pass of render/bricked.py).
//
// Per ray, front to back over the samples t_i = (i + j)·step of its clipped interval:
//   O_i = A_{s_i}·T_i,  T_{i+1} = T_i·(1 − A_{s_i}),  T_1 = 1,  A = 1 − T  (paper eq. 5)
// skipping empty blocks (A_s = 0 there: exact) and stopping once T < τ; a compositing
// arithmetic accumulates per brick segment (edge 2^seg_shift) and merges the segments front
// to back, so a sort-last bricked render (plan → brick pass → composite) gives the same bits.
#pragma once
#include <omp.h>

#include <algorithm>
#include <cstdint>

#include "arith.hpp"

#include "isa.hpp"

SC_ISA_BEGIN

//: rays per work item of the parallel loop, and work items per scheduling chunk
constexpr int64_t RAYS_PER_ITEM = 64;
constexpr int ITEM_CHUNK = 4;


template <class A, class V, class AL>
void cast_loop(const Values& vals, const Grids& g, const Cam& cam, const March& m,
               const Params& p, int64_t seg_shift, int nch, typename A::Acc* out_c,
               double* out_a) {
  using Acc = typename A::Acc;
  const Vox<V, AL> pool{static_cast<const V*>(vals.data), static_cast<const AL*>(g.alpha), g.sy,
                        g.sz, vals.cols, g.lut};
  const int64_t nrays = cam.width * cam.height;
  const bool adjust = adjusts(m);
  const double step = m.step, inv_step = 1.0 / step;
  const uint64_t us = static_cast<uint64_t>(seg_shift);
  const uint64_t none = ~uint64_t(0);
  const int64_t nitems = (nrays + RAYS_PER_ITEM - 1) / RAYS_PER_ITEM;
  const int64_t C = vals.cols;
#pragma omp parallel for schedule(dynamic, ITEM_CHUNK) num_threads(engine_threads())
  for (int64_t item = 0; item < nitems; ++item) {
    Acc acc[MAX_CH], tot[MAX_CH];
    V cv[8 * MAX_CH];
    AL ca[8];
    const Vox<V, AL> cell8{cv, ca, 2, 4, C, g.lut};
    const int64_t r_end = std::min(nrays, (item + 1) * RAYS_PER_ITEM);
    for (int64_t r = item * RAYS_PER_ITEM; r < r_end; ++r) {
      for (int ch = 0; ch < nch; ++ch) acc[ch] = 0;
      uint64_t cur = none;
      int64_t closed = 0;
      const Ray ray = ray_at(cam, r);
      const double jit = ray_jitter(cam, m, r);
      int64_t i, i1;
      sample_range(ray, m, jit, i, i1);
      double trans = 1.0;
      while (i <= i1) {
        const Loc l = locate(ray, (static_cast<double>(i) + jit) * step, g.nx, g.ny, g.nz);
        if constexpr (A::COMPOSITES) {
          if (m.skip) {
            const int64_t nxt = empty_skip(g, ray, l, i, inv_step, jit);
            if (nxt >= 0) {
              i = nxt;
              continue;
            }
          }
        }
        const int64_t k = cell_index(g, pool, cv, ca, l.x0, l.y0, l.z0);
        if (k == ABSENT) {
          ++i;
          continue;
        }
        double w[8];
        weights(l.fx, l.fy, l.fz, w);
        const uint64_t b = k >= 0 ? static_cast<uint64_t>(k) : 0;
        const Vox<V, AL>& vx = k >= 0 ? pool : cell8;
        if constexpr (A::COMPOSITES) {
          double a_s = opacity_at(vx, b, w);
          if (adjust && a_s > 0.0) a_s = adjust_opacity(m, a_s);
          if (a_s > 0.0) {
            const uint64_t key = ((l.z0 >> us) << 42) | ((l.y0 >> us) << 21) | (l.x0 >> us);
            if (key != cur) {
              if (cur != none) {
                for (int ch = 0; ch < nch; ++ch) {
                  tot[ch] = closed == 0 ? acc[ch] : A::merge(p, tot[ch], acc[ch]);
                  acc[ch] = 0;
                }
                ++closed;
              }
              cur = key;
            }
            A::add(p, acc, nch, vx, b, w, a_s * trans);
            trans = trans * (1.0 - a_s);
            if (trans < m.tau) break;
          }
        } else {
          A::add(p, acc, nch, vx, b, w, 1.0);
        }
        ++i;
      }
      for (int ch = 0; ch < nch; ++ch)
        out_c[r * nch + ch] = closed == 0 ? acc[ch] : A::merge(p, tot[ch], acc[ch]);
      out_a[r] = 1.0 - trans;
    }
  }
}

//: The opacity pass of a sort-last render (bricked.plan_bricks): the traversal without colour,
//: recording each maximal run of contributing samples in one brick as a segment
//: (brick, T_entry, i_first, i_last). Rays ray0 … ray0 + n − 1; cap segments per ray.
//: Returns false when a ray met more than cap bricks (a bug: a monotone path cannot).
template <class AL>
bool plan_loop(const Grids& g, const Cam& cam, const March& m, bool composites, int64_t shift,
               const int64_t counts[3], int64_t ray0, int64_t n, int64_t cap, int64_t* seg_n,
               int64_t* seg_b, double* seg_t, int64_t* seg_i0, int64_t* seg_i1, double* out_a) {
  const Vox<double, AL> vox{nullptr, static_cast<const AL*>(g.alpha), g.sy, g.sz, 1, g.lut};
  const uint64_t us = static_cast<uint64_t>(shift);
  const int64_t nby = counts[1], nbx = counts[2];
  const bool adjust = adjusts(m);
  const double step = m.step, inv_step = 1.0 / step;
  int err = 0;
#pragma omp parallel for schedule(dynamic, 64) num_threads(engine_threads()) reduction(| : err)
  for (int64_t k = 0; k < n; ++k) {
    const int64_t r = ray0 + k;
    const Ray ray = ray_at(cam, r);
    const double jit = ray_jitter(cam, m, r);
    int64_t i, i1;
    sample_range(ray, m, jit, i, i1);
    double trans = 1.0;
    int64_t cur = -1, cnt = 0;
    int64_t* sb = seg_b + k * cap;
    double* st = seg_t + k * cap;
    int64_t* s0 = seg_i0 + k * cap;
    int64_t* s1 = seg_i1 + k * cap;
    while (i <= i1) {
      const Loc l = locate(ray, (static_cast<double>(i) + jit) * step, g.nx, g.ny, g.nz);
      if (composites && m.skip) {
        const int64_t nxt = empty_skip(g, ray, l, i, inv_step, jit);
        if (nxt >= 0) {
          i = nxt;
          continue;
        }
      }
      bool contributes = true;
      double a_s = 0.0;
      if (composites) {
        double w[8];
        weights(l.fx, l.fy, l.fz, w);
        const uint64_t b = l.z0 * vox.sz + l.y0 * vox.sy + l.x0;
        a_s = opacity_at(vox, b, w);
        if (adjust && a_s > 0.0) a_s = adjust_opacity(m, a_s);
        contributes = a_s > 0.0;
      }
      if (contributes) {
        const int64_t key = (static_cast<int64_t>(l.z0 >> us) * nby + static_cast<int64_t>(l.y0 >> us)) * nbx +
                            static_cast<int64_t>(l.x0 >> us);
        if (key != cur) {
          if (cnt == cap) {
            err = 1;
            break;
          }
          sb[cnt] = key;
          st[cnt] = trans;
          s0[cnt] = i;
          ++cnt;
          cur = key;
        }
        s1[cnt - 1] = i;
        if (composites) {
          trans = trans * (1.0 - a_s);
          if (trans < m.tau) break;
        }
      }
      ++i;
    }
    seg_n[k] = cnt;
    out_a[k] = 1.0 - trans;
  }
  return err == 0;
}

//: The brick pass (bricked.render_brick): every segment of one brick restarted at T_entry
//: over the same global samples, its partial accumulated from 0. `vals`/`alpha` hold the
//: brick's box (lz, ly, lx) starting at voxel origin (z, y, x). Returns false when a sample
//: leaves the brick (a plan of another grid: refused, never rendered).
template <class A, class V>
bool brick_loop(const Values& vals, const float* alpha, const int64_t box[3],
                const int64_t origin[3], const int64_t shape[3], const int64_t brick[3],
                int64_t shift, const Cam& cam, const March& m, const Params& p,
                const int64_t* pix, const double* t_entry, const int64_t* i0, const int64_t* i1,
                int64_t nseg, int nch, typename A::Acc* out) {
  using Acc = typename A::Acc;
  const int64_t lx = box[2], ly = box[1];
  const Vox<V, float> vox{static_cast<const V*>(vals.data), alpha, static_cast<uint64_t>(lx),
                          static_cast<uint64_t>(lx * ly), vals.cols, nullptr};
  const uint64_t oz = origin[0], oy = origin[1], ox = origin[2];
  const uint64_t bz = brick[0], by = brick[1], bx = brick[2];
  const uint64_t us = static_cast<uint64_t>(shift);
  const bool adjust = adjusts(m);
  const double step = m.step;
  int err = 0;
#pragma omp parallel for schedule(dynamic, 16) num_threads(engine_threads()) reduction(| : err)
  for (int64_t s = 0; s < nseg; ++s) {
    Acc acc[MAX_CH];
    for (int ch = 0; ch < nch; ++ch) acc[ch] = 0;
    const int64_t r = pix[s];
    const Ray ray = ray_at(cam, r);
    const double jit = ray_jitter(cam, m, r);
    double trans = t_entry[s];
    for (int64_t i = i0[s]; i <= i1[s]; ++i) {
      const Loc l = locate(ray, (static_cast<double>(i) + jit) * step, shape[2], shape[1], shape[0]);
      if ((l.x0 >> us) != bx || (l.y0 >> us) != by || (l.z0 >> us) != bz) {
        err = 1;
        break;
      }
      double w[8];
      weights(l.fx, l.fy, l.fz, w);
      const uint64_t b = (l.z0 - oz) * vox.sz + (l.y0 - oy) * vox.sy + (l.x0 - ox);
      if constexpr (A::COMPOSITES) {
        double a_s = opacity_at(vox, b, w);
        if (adjust && a_s > 0.0) a_s = adjust_opacity(m, a_s);
        if (a_s > 0.0) {
          A::add(p, acc, nch, vox, b, w, a_s * trans);
          trans = trans * (1.0 - a_s);
        }
      } else {
        A::add(p, acc, nch, vox, b, w, 1.0);
      }
    }
    for (int ch = 0; ch < nch; ++ch) out[s * nch + ch] = acc[ch];
  }
  return err == 0;
}

//: Per pixel, the segments' partials merged front to back (bricked.composite_partials).
template <class A>
void composite_loop(const Params& p, const int64_t* ptr, int64_t npix, const typename A::Acc* parts,
                    int nch, typename A::Acc* out) {
#pragma omp parallel for schedule(static) num_threads(engine_threads())
  for (int64_t r = 0; r < npix; ++r) {
    const int64_t s0 = ptr[r], s1 = ptr[r + 1];
    for (int ch = 0; ch < nch; ++ch) {
      if (s1 == s0) {
        out[r * nch + ch] = 0;
        continue;
      }
      typename A::Acc t = parts[s0 * nch + ch];
      for (int64_t s = s0 + 1; s < s1; ++s) t = A::merge(p, t, parts[s * nch + ch]);
      out[r * nch + ch] = t;
    }
  }
}

SC_ISA_END
