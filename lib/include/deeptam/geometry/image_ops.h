// Element-wise and pyramid helpers of the tracking pipeline. Images are planar float32
// (C×H×W, the reference ops' layout) unless stated; u8 RGB is interleaved H×W×3.
#ifndef DEEPTAM_GEOMETRY_IMAGE_OPS_H_
#define DEEPTAM_GEOMETRY_IMAGE_OPS_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/status.h"

namespace deeptam {
namespace geometry {

/// §4.4 ReplaceNonfinite: y = x if finite else `value` (−0.0 passes through). In place allowed
/// (x == y). Thread safe for disjoint buffers.
void replace_nonfinite(const float* x, size_t n, float value, float* y);

/// u8 → float as the reference loader: v = float(u8)/255 − 0.5 (float32 ops).
inline float u8_to_unit(uint8_t v) { return static_cast<float>(v) / 255.0f - 0.5f; }

/// Output size of one decimation step (TF resize_nearest_neighbor to exactly half size).
inline int32_t decimated_size(int32_t n) { return n / 2; }

/// §2.5 one decimation step of `channels` planes W×H → (W/2)×(H/2):
/// out[c, y, x] = in[c, min(floor(y·H/(H/2)), H−1), ...] (= in[c, 2y, 2x] for even sizes; TF 1.4
/// resize_nearest_neighbor, align_corners=false, no half-pixel centres; NaNs propagate).
/// kInvalidArgument for null pointers or a size below 2.
Status decimate2(const float* in, int32_t channels, int32_t width, int32_t height, float* out);
/// Decimation by 2^steps (steps >= 0; 0 copies): the composition of `steps` decimate2 calls,
/// computed directly (no intermediate buffer).
Status decimate(const float* in, int32_t channels, int32_t width, int32_t height, int32_t steps,
                float* out);
/// As decimate() on interleaved u8 RGB (H×W×3) producing planar float C×H×W in [−0.5, 0.5].
Status decimate_rgb_u8(const uint8_t* rgb, int32_t width, int32_t height, int32_t steps,
                       float* out_chw);

/// The source row/column that decimated index `i` reads after `steps` halvings of size `n`.
int32_t decimation_source_index(int32_t i, int32_t n, int32_t steps);

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_IMAGE_OPS_H_
