// The geometric custom ops of the tracker (docs/design.md §4.1-§4.3), float32, single image.
// Layouts are the reference ops': image C×H×W planar, depth 1×H×W, flow 2×H×W (x then y).
// Depth is inverse depth (m⁻¹) when `inverse_depth` (the tracker's setting), else metric z.
// (R, t) maps source (keyframe) camera coordinates to target coordinates: X_t = R·X_s + t.
// Evaluation order follows shared/deeptam/fixtures/README.md: built with -ffp-contract=off,
// outputs equal the reference CPU kernels bit for bit. No allocation; thread safe for disjoint
// outputs and scratch.
#ifndef DEEPTAM_GEOMETRY_RENDER_H_
#define DEEPTAM_GEOMETRY_RENDER_H_

#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "deeptam/geometry/camera.h"
#include "deeptam/status.h"

namespace deeptam {
namespace geometry {

/// Attributes of TransferKeyFrame2.
struct TransferOptions {
  bool pass_near = true;                 ///< true: nearest-surface z-buffer; false: farthest
  bool inverse_depth = true;             ///< depth in/out is inverse depth (else metric z)
  float depth_visible_threshold = 0.9f;  ///< τ of the soft visibility test
};

/// Scratch bytes transfer_keyframe() needs for a W×H image of `channels` channels: the
/// projections, then the splat sums; 0 for an empty size or no channel.
size_t transfer_keyframe_scratch_bytes(int32_t width, int32_t height, int32_t channels);
size_t transfer_keyframe_projection_bytes(int32_t width, int32_t height);
size_t transfer_keyframe_sums_bytes(int32_t width, int32_t height, int32_t channels);

/// §4.1 TransferKeyFrame2: forward-warps (renders) `image` with `depth` into the target view.
/// Outputs: image2 (channels×H×W; holes NaN in all channels) and depth2 (1×H×W: the raw
/// z-buffer; holes 0 (near) / +inf (far) in inverse depth, +inf (near) / 0 (far) in metric
/// depth, whose z-buffer keeps Zc with the comparisons flipped; points behind the target camera
/// can leave negative values in the far pass). `scratch` must hold
/// transfer_keyframe_scratch_bytes(width, height, channels) bytes, 4-byte aligned. Outputs must not
/// alias inputs. kInvalidArgument: null pointer, channels < 1, size < 1, scratch too small or
/// misaligned.
Status transfer_keyframe(const float* image, int32_t channels, const float* depth, int32_t width,
                         int32_t height, const NormalizedIntrinsics& k, const Eigen::Matrix3f& R,
                         const Eigen::Vector3f& t, const TransferOptions& options, float* image2,
                         float* depth2, void* scratch, size_t scratch_bytes);

/// The arguments of transfer_keyframe, for its two phases below.
struct TransferArgs {
  const float* image = nullptr;
  int32_t channels = 0;
  const float* depth = nullptr;
  int32_t width = 0, height = 0;
  NormalizedIntrinsics k;
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t = Eigen::Vector3f::Zero();
  TransferOptions options;
  float* image2 = nullptr;
  float* depth2 = nullptr;
  void* scratch = nullptr;
  size_t scratch_bytes = 0;
  /// Optional: the scratch of another rendering whose phase 1 ran on the same image size,
  /// depth, intrinsics, pose and depth representation (pass_near and the threshold may
  /// differ: the projections do not depend on them). Phase 2 reads its projections instead of
  /// this scratch's, so this rendering needs no phase 1.
  const void* projections = nullptr;
  /// Optional: phase 2's splat sums (transfer_keyframe_sums_bytes, 4-byte aligned) outside the
  /// scratch. They live only during one phase-2 call, so renderings whose phase 2 runs one after
  /// the other on the same rows may share them. The scratch then needs only the projections
  /// (transfer_keyframe_projection_bytes; none at all with `projections`: scratch may be null).
  float* sums = nullptr;
};

/// transfer_keyframe in two phases that a thread pool can split by rows, the same bytes for
/// any split. Phase 1 projects the source rows [row_begin, row_end) into the scratch; once
/// every source row is projected (a barrier), phase 2 renders the target rows [row_begin,
/// row_end) from all projections (its own, or TransferArgs::projections): z-buffer,
/// visibility-tested splatting (each target pixel
/// adds its sources in source raster order, as the whole call does) and normalisation. The
/// ranges of each phase must partition [0, H); phase 2 writes only its rows of image2 and
/// depth2 and reads no other target rows. kInvalidArgument as transfer_keyframe, or for a row
/// range outside [0, H]; phase 1 of a rendering that reads another's projections is one too.
Status transfer_keyframe_project(const TransferArgs& a, int32_t row_begin, int32_t row_end);
Status transfer_keyframe_render(const TransferArgs& a, int32_t row_begin, int32_t row_end);

/// §4.2 DepthToFlow: flow[0/1, y, x] = (u − (x+0.5), v − (y+0.5)) of the projection of pixel
/// (x, y) at its depth; NaN where the depth is invalid; no test on the projected z (±inf where
/// it is 0, mirrored where negative). normalize_flow multiplies by float(1/W), float(1/H).
/// kInvalidArgument for null pointers or an empty size.
Status depth_to_flow(const float* depth, int32_t width, int32_t height,
                     const NormalizedIntrinsics& k, const Eigen::Matrix3f& R,
                     const Eigen::Vector3f& t, bool inverse_depth, bool normalize_flow,
                     float* flow);

/// §4.3 bilinear backward warp (warp2d_tf → tf.contrib.resampler, border_mode='value'):
/// out[c, y, x] samples `in` (channels×in_h×in_w) at integer-centred (x + flow[0,y,x],
/// y + flow[1,y,x]); taps outside the input read 0; positions outside (−1, W)×(−1, H) or NaN
/// give 0. `flow` and `out` are out_w×out_h. kInvalidArgument for null pointers / empty sizes.
Status warp_bilinear(const float* in, int32_t channels, int32_t in_w, int32_t in_h,
                     const float* flow, int32_t out_w, int32_t out_h, float* out);

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_RENDER_H_
