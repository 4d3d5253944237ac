// The network inputs of one tracking level (docs/design.md §5.1 steps A/B, §5.5): decimate the
// 320x240 keyframe image, keyframe inverse depth and current image to the level (§2.5), render
// near / far / near2 (inverse depth ×1.2) virtual keyframes at the pose guess (§4.1), and pack
//   flow_input  [1, H, W, 14] = img_near(3) img_far(3) img_near2(3) dep_near dep_far I_C(3)
//   depth_input [1, H, W, 2]  = dep_near dep_far
// NHWC float32 with every non-finite value replaced by 0 (§4.4). These are the graph inputs
// `flow_input` and `depth_input` of the tracking networks (quant/deeptam_graphs.h).
#ifndef DEEPTAM_GEOMETRY_TRACKING_INPUT_H_
#define DEEPTAM_GEOMETRY_TRACKING_INPUT_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/status.h"
#include "deeptam/thread_pool.h"

namespace deeptam {
namespace geometry {

/// Pixel layout of an RGB image handed to the tracking-input builder.
enum class ImageFormat : uint8_t {
  kRgbU8Hwc,   ///< interleaved u8 R,G,B (camera / canonical resampler output); v = u8/255 − 0.5
  kRgbF32Chw,  ///< planar float32 3×H×W, already in [−0.5, 0.5] (the reference's layout)
};

/// A non-owning RGB image.
struct ImageRef {
  const void* data = nullptr;
  ImageFormat format = ImageFormat::kRgbU8Hwc;
  int32_t width = 0, height = 0;
};

/// Output size of tracking level `level` (1: 80×60, 2: 160×120, 3: 320×240 for 320×240 input):
/// `steps` = 3 − level decimations.
int32_t tracking_level_steps(int32_t level);

/// Scratch bytes of build_tracking_input() for full-resolution width × height at `level`.
/// 0 for an invalid level or size.
size_t tracking_input_scratch_bytes(int32_t width, int32_t height, int32_t level);

/// Builds the level's flow_input (W_l·H_l·14 floats) and depth_input (W_l·H_l·2 floats) from the
/// full-resolution keyframe image, keyframe inverse depth (1×H×W, m⁻¹, invalid = non-finite or
/// <= 0), current image and the relative pose guess keyframe → current (`guess`, angle-axis +
/// translation; rendered as (Rot(r), t)). `k` is the normalized intrinsics of all levels.
/// depth_input may be nullptr. scratch: tracking_input_scratch_bytes() bytes, 4-byte aligned.
/// kInvalidArgument: null pointers, sizes that differ or are not divisible by 2^steps, a level
/// outside 1..3, scratch too small or misaligned. No allocation; thread safe for disjoint buffers.
/// With a pool of more than one thread the three renderings and the current image's decimation
/// run as four tasks over its workers (not reentrant: the pool must not be running); the outputs
/// are the same bytes for any thread count.
Status build_tracking_input(const ImageRef& key_image, const float* key_inverse_depth,
                            const ImageRef& current_image, const NormalizedIntrinsics& k,
                            const RelativePose& guess, int32_t level, float* flow_input,
                            float* depth_input, void* scratch, size_t scratch_bytes,
                            ThreadPool* pool = nullptr);

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_TRACKING_INPUT_H_
