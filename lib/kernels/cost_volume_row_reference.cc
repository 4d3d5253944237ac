// cost_volume_row_reference: the mapper's cost-volume sampling row
// (lib/kernels/params/cost_volume_row.h), scalar, one pixel at a time, the oracle of the port
// rows (ports/x86/cost_volume_row_<isa>.cc, ports/arm/cost_volume_row_neon.cc). supports(): every
// row (KernelCall::args set). Workspace: none.
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "lib/kernels/params/cost_volume_row.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace {

constexpr int32_t kOne = 1 << 15;  // Q15: sample positions and bilinear weights

// M0 of §7.1: interior at border radius 2.
inline bool interior(int32_t x, int32_t y, int32_t w, int32_t h) {
  return x >= 2 && x <= w - 3 && y >= 2 && y <= h - 3;
}

// Q10 of one channel of the bilinear sample: horizontal passes rounded to Q7, vertical to Q10.
inline int32_t lerp_q10(int32_t wx, int32_t wy, int32_t ff, int32_t cf, int32_t fc, int32_t cc) {
  const int32_t top = wx * ff + (kOne - wx) * cf, bot = wx * fc + (kOne - wx) * cc;
  const int32_t top7 = (top + 128) >> 8, bot7 = (bot + 128) >> 8;  // Q7
  return (wy * top7 + (kOne - wy) * bot7 + 2048) >> 12;            // Q22 < 2^30 → Q10
}

// One label-pixel: the Q10 warped values into i10, and whether it is valid.
bool sample(const CostVolumeRowArgs& g, float cu, float cv, float cd, float fx0, int32_t i10[3]) {
  const int32_t w = g.width, h = g.height;
  const float r = 1.0f / (cd + fx0 * g.ed[1]);
  const float sx = (cu + fx0 * g.eu[1]) * r, sy = (cv + fx0 * g.ev[1]) * r;
  if (!(sx > -1.0f && sy > -1.0f && sx < static_cast<float>(w) && sy < static_cast<float>(h))) {
    return false;
  }
  const auto px = static_cast<int32_t>(std::floor(sx * 32768.0f + 0.5f));
  const auto py = static_cast<int32_t>(std::floor(sy * 32768.0f + 0.5f));
  const int32_t ix = px >> 15, iy = py >> 15;
  const int32_t wx = kOne - (px & (kOne - 1)), wy = kOne - (py & (kOne - 1));
  // A position within 2^-16 px below w (or h) rounds to p = w·2^15: a tap index may then be w or
  // w + 1 (h or h + 1), outside the image on the far side as well.
  const bool fx_in = ix >= 0 && ix <= w - 1, fy_in = iy >= 0 && iy <= h - 1;
  const bool cx_in = ix + 1 >= 0 && ix + 1 <= w - 1, cy_in = iy + 1 >= 0 && iy + 1 <= h - 1;
  const auto at = [&](bool in, int32_t xx, int32_t yy, int c) {
    return in ? 2 * int32_t{g.frame[3 * (static_cast<size_t>(yy) * static_cast<size_t>(w) +
                                         static_cast<size_t>(xx)) +
                                    static_cast<size_t>(c)]} -
                    255
              : 0;
  };
  for (int c = 0; c < 3; ++c) {
    i10[c] = lerp_q10(wx, wy, at(fx_in && fy_in, ix, iy, c), at(cx_in && fy_in, ix + 1, iy, c),
                      at(fx_in && cy_in, ix, iy + 1, c), at(cx_in && cy_in, ix + 1, iy + 1, c));
  }
  return px > kOne && px < (w - 2) * kOne && py > kOne && py < (h - 2) * kOne;
}

void sample_row(const CostVolumeRowArgs& g) {
  const int32_t w = g.width, h = g.height, n = g.labels, y = g.y;
  const auto fy0 = static_cast<float>(y);
  const float ru = g.eu[0] + fy0 * g.eu[2], rv = g.ev[0] + fy0 * g.ev[2],
              rd = g.ed[0] + fy0 * g.ed[2];
  for (int32_t x = 0; x < w; ++x) {
    const uint8_t* kp = g.key_row + 3 * static_cast<size_t>(x);
    const int32_t k10[3] = {(2 * int32_t{kp[0]} - 255) * 1024, (2 * int32_t{kp[1]} - 255) * 1024,
                            (2 * int32_t{kp[2]} - 255) * 1024};
    const auto fx0 = static_cast<float>(x);
    bool all_valid = interior(x, y, w, h);
    for (int32_t l = 0; l < n; ++l) {
      const float q = g.base_row != nullptr ? g.base_row[x] * g.lambda[l] : g.lambda[l];
      int32_t i10[3] = {0, 0, 0};
      bool valid = false;
      if (q > 0.0f && q <= FLT_MAX) {
        valid = sample(g, ru + q * g.eu[3], rv + q * g.ev[3], rd + q * g.ed[3], fx0, i10);
      }
      all_valid = all_valid && valid;
      const auto ad = [](int32_t u) { return static_cast<uint32_t>(u < 0 ? -u : u); };
      g.a[static_cast<size_t>(l) * static_cast<size_t>(w) + static_cast<size_t>(x)] =
          5u * ad(k10[0] - i10[0]) + 16u * ad(k10[1] - i10[1]) + 11u * ad(k10[2] - i10[2]);
    }
    g.mask[x] = all_valid ? 1 : 0;
  }
}

}  // namespace

bool cost_volume_row_reference_supports(const KernelCall& call) {
  return cost_volume_row_supports(call);
}
size_t cost_volume_row_reference_workspace(const KernelCall& call) {
  return cost_volume_row_workspace(call);
}

// The normative form of lib/kernels/params/cost_volume_row.h: every port kernel matches it.
Status cost_volume_row_reference(const KernelCall& call) {
  if (!cost_volume_row_supports(call)) return Status::kInvalidArgument;
  const CostVolumeRowArgs& g = cost_volume_row_args(call);
  if (g.a != nullptr) sample_row(g);
  if (g.num != nullptr) cost_volume_accumulate_row(g);
  return Status::kOk;
}

}  // namespace deeptam
