// cost_volume_row_reference: the mapper's cost-volume sampling row
// (lib/kernels/params/cost_volume_row.h), scalar, one pixel at a time, the oracle of the port
// rows (ports/x86/cost_volume_row_<isa>.cc, ports/arm/cost_volume_row_neon.cc). supports(): every
// row (KernelCall::args set). Workspace: none. Its float32 steps are lib/geometry's own inline
// projection (lib/geometry/projection.h), so its mask decisions equal the float cost volume's.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "deeptam/geometry/camera.h"
#include "lib/geometry/projection.h"
#include "lib/kernels/params/cost_volume_row.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace {

constexpr int32_t kWeightOne = 1 << 15;  // bilinear weights are Q15 per axis

// M0 of §7.1: interior at border radius 2.
inline bool interior(int32_t x, int32_t y, int32_t w, int32_t h) {
  return x >= 2 && x <= w - 3 && y >= 2 && y <= h - 3;
}

}  // namespace

bool cost_volume_row_reference_supports(const KernelCall& call) {
  return cost_volume_row_supports(call);
}
size_t cost_volume_row_reference_workspace(const KernelCall& call) {
  return cost_volume_row_workspace(call);
}

// One row `y` of the per-pixel weighted differences A (in units of Q10·v, v = 2·u8 − 255) for
// all labels, label-major into `a` (N × w), and the all-labels validity M into `mask` (w).
// The sample position is computed with the same float operations as geometry::depth_to_flow
// followed by geometry::warp_bilinear, so the mask decisions equal the float reference's.
// The normative form of lib/kernels/params/cost_volume_row.h: every port kernel matches it.
Status cost_volume_row_reference(const KernelCall& call) {
  if (!cost_volume_row_supports(call)) return Status::kInvalidArgument;
  const CostVolumeRowArgs& g = cost_volume_row_args(call);
  const int32_t w = g.width, h = g.height, n = g.labels, y = g.y;
  const bool narrow = g.base_row != nullptr;
  geometry::PinholeCamera cam;
  cam.fx = g.fx;
  cam.fy = g.fy;
  cam.cx = g.cx;
  cam.cy = g.cy;
  cam.inv_fx = g.inv_fx;
  cam.inv_fy = g.inv_fy;
  cam.width = w;
  cam.height = h;
  Eigen::Matrix3f R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = g.r[3 * i + j];
  }
  const Eigen::Vector3f t(g.t[0], g.t[1], g.t[2]);
  const auto W = static_cast<float>(w), H = static_cast<float>(h);
  const auto fy0 = static_cast<float>(y);
  for (int32_t x = 0; x < w; ++x) {
    const uint8_t* kp = g.key_row + 3 * static_cast<size_t>(x);
    const int32_t k10[3] = {(2 * int32_t{kp[0]} - 255) * 1024, (2 * int32_t{kp[1]} - 255) * 1024,
                            (2 * int32_t{kp[2]} - 255) * 1024};
    const float b = narrow ? g.base_row[x] : 1.0f;
    const auto fx0 = static_cast<float>(x);
    bool all_valid = interior(x, y, w, h);
    for (int32_t l = 0; l < n; ++l) {
      int32_t i10[3] = {0, 0, 0};
      bool valid = false;
      float d = 0.0f;
      bool d_ok;
      if (narrow) {
        d_ok = geometry::detail::metric_depth(b * g.lambda[l], true, &d);
      } else {
        d = g.depth[l];
        d_ok = g.depth_ok[l] != 0;
      }
      if (d_ok) {
        const geometry::detail::Projected pr = geometry::detail::project_pixel(cam, x, y, d, R, t);
        const float flx = pr.u - (fx0 + 0.5f), fly = pr.v - (fy0 + 0.5f);
        const float sx = fx0 + flx, sy = fy0 + fly;
        if (sx > -1.0f && sy > -1.0f && sx < W && sy < H) {
          const auto ix = static_cast<int32_t>(std::floor(sx)),
                     iy = static_cast<int32_t>(std::floor(sy));
          const int32_t cx = ix + 1, cy = iy + 1;
          const float dx = static_cast<float>(cx) - sx, dy = static_cast<float>(cy) - sy;
          const bool fx_in = ix >= 0, fy_in = iy >= 0, cx_in = cx <= w - 1, cy_in = cy <= h - 1;
          // warp(M0) != 0, as the reference's sampler sums it.
          const float m_ff = fx_in && fy_in && interior(ix, iy, w, h) ? 1.0f : 0.0f;
          const float m_cc = cx_in && cy_in && interior(cx, cy, w, h) ? 1.0f : 0.0f;
          const float m_fc = fx_in && cy_in && interior(ix, cy, w, h) ? 1.0f : 0.0f;
          const float m_cf = cx_in && fy_in && interior(cx, iy, w, h) ? 1.0f : 0.0f;
          const float m = dx * dy * m_ff + (1.0f - dx) * (1.0f - dy) * m_cc +
                          dx * (1.0f - dy) * m_fc + (1.0f - dx) * dy * m_cf;
          valid = m != 0.0f;
          // Q15 weights of the floor taps; dx, dy in (0, 1].
          const auto wx = static_cast<int32_t>(dx * 32768.0f + 0.5f);
          const auto wy = static_cast<int32_t>(dy * 32768.0f + 0.5f);
          const uint8_t* row_f =
              g.frame + (fy_in ? 3 * static_cast<size_t>(iy) * static_cast<size_t>(w) : 0);
          const uint8_t* row_c =
              g.frame + (cy_in ? 3 * static_cast<size_t>(cy) * static_cast<size_t>(w) : 0);
          for (int c = 0; c < 3; ++c) {
            const auto tap = [&](bool in, const uint8_t* row, int32_t i) {
              return in ? 2 * int32_t{row[3 * static_cast<size_t>(i) + static_cast<size_t>(c)]} -
                              255
                        : 0;
            };
            const int32_t top = wx * tap(fx_in && fy_in, row_f, ix) +
                                (kWeightOne - wx) * tap(cx_in && fy_in, row_f, cx);
            const int32_t bot = wx * tap(fx_in && cy_in, row_c, ix) +
                                (kWeightOne - wx) * tap(cx_in && cy_in, row_c, cx);
            const int32_t top7 = (top + 128) >> 8, bot7 = (bot + 128) >> 8;  // Q7
            const int32_t v = wy * top7 + (kWeightOne - wy) * bot7;          // Q22, < 2^30
            i10[c] = (v + 2048) >> 12;                                       // Q10
          }
        }
      }
      all_valid = all_valid && valid;
      const auto ad = [](int32_t u) { return static_cast<uint32_t>(u < 0 ? -u : u); };
      g.a[static_cast<size_t>(l) * static_cast<size_t>(w) + static_cast<size_t>(x)] =
          5u * ad(k10[0] - i10[0]) + 16u * ad(k10[1] - i10[1]) + 11u * ad(k10[2] - i10[2]);
    }
    g.mask[x] = all_valid ? 1 : 0;
  }
  return Status::kOk;
}

}  // namespace deeptam
