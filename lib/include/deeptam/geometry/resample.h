// Canonical resampling (docs/design.md §2.6): maps any pinhole camera's u8 RGB and depth to the
// networks' normalized intrinsics at 320x240 (or any target). One implementation for dataset
// readers, cameras and the renderer.
//   1. f' = k·(W, H); s = f'/f (float64); resized size (trunc(w·sx), trunc(h·sy)).
//   2. RGB: PIL Image.resize to the resized size, BILINEAR if sx > 1 else LANCZOS, in PIL's
//      8-bit fixed-point arithmetic (22 fractional bits, horizontal pass then vertical).
//   3. Depth: nearest neighbour (scikit-image resize order=0: source = (i+0.5)·n/m − 0.5 rounded
//      half away from zero), values unchanged.
//   4. Crop origin x0 = round(cx·sx − cx'), y0 = round(cy·sy − cy') (half to even, Python 3);
//      outside the resized image: RGB grey 127, depth 0 — the correct crop+pad for both (the
//      reference's image border path pastes the uncropped image: bug not reproduced, §2.6).
//   5. Depth <= 0 (and non-finite) → NaN in the output (metres); see depth_to_inverse().
// Optional radial-tangential undistortion (k1 k2 p1 p2 k3, OpenCV model, integer-centred source
// pixels as calibrations use) runs first at the source resolution: RGB bilinear, depth nearest.
// The dataset intrinsics (fx, fy, cx, cy) are used in formula 4 exactly as the reference does.
// kCanonicalIntrinsics is evaluated with the reference's float64 constants (0.89115971, ...),
// other targets with their float values widened to double.
#ifndef DEEPTAM_GEOMETRY_RESAMPLE_H_
#define DEEPTAM_GEOMETRY_RESAMPLE_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/geometry/camera.h"
#include "deeptam/status.h"

namespace deeptam {
namespace geometry {

/// A source camera in pixel units of its own width × height image.
struct CameraCalibration {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int32_t width = 0, height = 0;
  bool has_distortion = false;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
};

/// The resampling parameters of one source camera (pure function of the calibration).
struct ResamplePlan {
  CameraCalibration source;
  int32_t out_width = 0, out_height = 0;
  double sx = 0, sy = 0;  ///< target focal / source focal
  int32_t resized_width = 0, resized_height = 0;
  int32_t x0 = 0, y0 = 0;      ///< crop origin in the resized image (may be < 0)
  bool bilinear = false;       ///< true: PIL BILINEAR (sx > 1), else LANCZOS
  bool needs_padding = false;  ///< the crop leaves the resized image (border fill)
};

/// Computes the plan. kInvalidArgument: non-positive focal lengths or sizes, or a resized size
/// of zero or above 16384.
Status plan_canonical_resample(const CameraCalibration& source, const NormalizedIntrinsics& k,
                               int32_t out_width, int32_t out_height, ResamplePlan* plan);

/// Scratch bytes of resample_rgb_u8() / resample_depth() for a plan (0 for an invalid plan).
size_t resample_rgb_scratch_bytes(const ResamplePlan& plan);
size_t resample_depth_scratch_bytes(const ResamplePlan& plan);

/// Resamples interleaved u8 RGB (source.width × source.height × 3, row stride `stride` bytes)
/// into out (out_width × out_height × 3). scratch: resample_rgb_scratch_bytes(plan) bytes,
/// 8-byte aligned. kInvalidArgument: null pointers, stride too small, scratch too small.
Status resample_rgb_u8(const ResamplePlan& plan, const uint8_t* rgb, size_t stride, uint8_t* out,
                       void* scratch, size_t scratch_bytes);

/// Resamples metric depth (metres, source.width × source.height; invalid <= 0 or non-finite)
/// into out_depth (out_width × out_height metres, invalid = NaN). scratch as above.
Status resample_depth(const ResamplePlan& plan, const float* depth_m, float* out_depth,
                      void* scratch, size_t scratch_bytes);
/// As resample_depth() from a u16 depth map with depth_m = value / depth_factor (0 invalid).
Status resample_depth_u16(const ResamplePlan& plan, const uint16_t* depth, float depth_factor,
                          float* out_depth, void* scratch, size_t scratch_bytes);

/// Metric depth (NaN invalid) → inverse depth 1/z (NaN stays NaN), the keyframe input format.
void depth_to_inverse(const float* depth_m, size_t n, float* inverse_depth);

}  // namespace geometry
}  // namespace deeptam

#endif  // DEEPTAM_GEOMETRY_RESAMPLE_H_
