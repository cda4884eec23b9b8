// The public-opacity grids of empty-space skipping (was render/_skip.py's numba kernels):
// block maxima over cells, and the chessboard distance to the nearest occupied block.
#include <algorithm>
#include <vector>

#include "kernels.hpp"

namespace sc {

void block_max(float* out, const int64_t od[3], const void* alpha, bool u8, const int64_t ad[3],
               const float* lut, int64_t oz, int64_t oy, int64_t ox, int64_t nz, int64_t ny,
               int64_t nx, int64_t bsize) {
  const int64_t bz = od[0], by = od[1], bx = od[2];
  const int64_t ez = std::min(ad[0], nz - oz), ey = std::min(ad[1], ny - oy),
                ex = std::min(ad[2], nx - ox);
  const uint8_t* a8 = static_cast<const uint8_t*>(alpha);
  const float* af = static_cast<const float*>(alpha);
  // floor division as Python's // (z − 1 may be −1 only when z = 0, which is guarded)
  for (int64_t lz = 0; lz < ez; ++lz) {
    const int64_t z = oz + lz;
    const int64_t zl = std::min(z / bsize, bz - 1), zh = z > 0 ? (z - 1) / bsize : 0;
    for (int64_t ly = 0; ly < ey; ++ly) {
      const int64_t y = oy + ly;
      const int64_t yl = std::min(y / bsize, by - 1), yh = y > 0 ? (y - 1) / bsize : 0;
      for (int64_t lx = 0; lx < ex; ++lx) {
        const int64_t idx = (lz * ad[1] + ly) * ad[2] + lx;
        const float a = u8 ? lut[a8[idx]] : af[idx];
        if (!(a > 0.0f)) continue;
        const int64_t x = ox + lx;
        const int64_t xl = std::min(x / bsize, bx - 1), xh = x > 0 ? (x - 1) / bsize : 0;
        const int64_t kz[2] = {zl, std::min(zh, bz - 1)}, ky[2] = {yl, std::min(yh, by - 1)},
                      kx[2] = {xl, std::min(xh, bx - 1)};
        for (int iz = 0; iz < 2; ++iz)
          for (int iy = 0; iy < 2; ++iy)
            for (int ix = 0; ix < 2; ++ix) {
              float& o = out[(kz[iz] * by + ky[iy]) * bx + kx[ix]];
              if (a > o) o = a;
            }
      }
    }
  }
}

void chessboard(const float* occ, const int64_t dim[3], int64_t cap, uint8_t* out) {
  const int64_t nz = dim[0], ny = dim[1], nx = dim[2];
  std::vector<int32_t> d(static_cast<size_t>(nz * ny * nx));
  for (int64_t i = 0; i < nz * ny * nx; ++i) d[i] = occ[i] > 0.0f ? 0 : static_cast<int32_t>(cap);
  for (int sweep = 0; sweep < 2; ++sweep) {
    const int64_t sign = sweep == 0 ? 1 : -1;
    for (int64_t zi = 0; zi < nz; ++zi) {
      const int64_t z = sweep == 0 ? zi : nz - 1 - zi;
      for (int64_t yi = 0; yi < ny; ++yi) {
        const int64_t y = sweep == 0 ? yi : ny - 1 - yi;
        for (int64_t xi = 0; xi < nx; ++xi) {
          const int64_t x = sweep == 0 ? xi : nx - 1 - xi;
          int32_t v = d[(z * ny + y) * nx + x];
          if (v == 0) continue;
          // the 13 neighbours that precede (z, y, x) in this sweep's order
          for (int k = 0; k < 13; ++k) {
            const int64_t dz = k / 9 - 1, dy = (k / 3) % 3 - 1, dx = k % 3 - 1;
            const int64_t zz = z + sign * dz, yy = y + sign * dy, xx = x + sign * dx;
            if (0 <= zz && zz < nz && 0 <= yy && yy < ny && 0 <= xx && xx < nx) {
              const int32_t w = d[(zz * ny + yy) * nx + xx] + 1;
              if (w < v) v = w;
            }
          }
          d[(z * ny + y) * nx + x] = v;
        }
      }
    }
  }
  for (int64_t i = 0; i < nz * ny * nx; ++i) out[i] = static_cast<uint8_t>(d[i]);
}

}  // namespace sc
