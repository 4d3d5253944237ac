// FrameSource: the one interface every frame producer implements (docs/architecture.md):
// recorded sequences (host/dataset), the synthetic renderer
// (host/synthetic/synthetic_frame_source.h), and the V4L2 and libcamera cameras (ports/capture).
//
// A source writes each frame into buffers the caller owns (64-byte aligned, sized from info()).
// Poses are converted at this edge into the pipeline's convention (docs/design.md 2.4:
// world-to-camera); depth stays in the file's units (u16 with a depth factor) or is converted to
// metres, whichever buffer the caller supplies.
#ifndef DEEPTAM_PORTS_CAPTURE_FRAME_SOURCE_H_
#define DEEPTAM_PORTS_CAPTURE_FRAME_SOURCE_H_

#include <cstddef>
#include <cstdint>

#include <Eigen/Geometry>

#include "deeptam/status.h"

namespace deeptam {
namespace capture {

/// Required alignment of every caller buffer handed to FrameSource::next().
constexpr size_t kFrameAlignment = 64;

/// Pinhole calibration of the colour image, in pixels of the image as delivered.
/// The values are passed on verbatim from the source's calibration file (no half-pixel shift is
/// applied; see docs/datasets.md for each layout's convention).
struct Calibration {
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< pixels
  int width = 0, height = 0;              ///< pixels
  /// OpenCV-order distortion k1 k2 p1 p2 k3; num_distortion = 0 means an undistorted pinhole.
  double distortion[5] = {0, 0, 0, 0, 0};
  int num_distortion = 0;
  /// Raw u16 depth / depth_factor = metres (TUM 5000, 7-Scenes and SUN3D 1000). 0 when the
  /// source has no u16 depth.
  double depth_factor = 0;

  /// True when fx, fy > 0 and the size is positive.
  bool valid() const { return fx > 0 && fy > 0 && width > 0 && height > 0; }
};

/// What a source delivers; fixed once the source is open.
struct SourceInfo {
  Calibration calibration;
  bool has_depth = false;         ///< some frames carry depth
  bool has_ground_truth = false;  ///< some frames carry a ground-truth pose
  int64_t frame_count = -1;       ///< frames next() will deliver in total; -1 = unbounded (camera)
  int64_t first_index = 0;        ///< Frame::index of the first frame (the start of a range A:B)

  /// Bytes of the rgb buffer (H*W*3), elements of either depth buffer (H*W).
  size_t rgb_bytes() const {
    return static_cast<size_t>(calibration.width) * static_cast<size_t>(calibration.height) * 3;
  }
  size_t depth_elements() const {
    return static_cast<size_t>(calibration.width) * static_cast<size_t>(calibration.height);
  }
};

/// One frame. The caller sets the buffer pointers (and capacities) once; next() fills the rest.
struct Frame {
  // ---- caller-owned buffers (inputs to next()) ----
  uint8_t* rgb = nullptr;         ///< required: H*W*3 bytes, R,G,B interleaved, row-major
  size_t rgb_capacity = 0;        ///< bytes available at rgb
  uint16_t* depth_u16 = nullptr;  ///< optional: H*W raw depth (metres = value / depth_factor)
  float* depth_m = nullptr;       ///< optional: H*W depth in metres
  size_t depth_capacity = 0;      ///< elements available at depth_u16 and at depth_m

  // ---- outputs of next() ----
  bool end_of_stream = false;  ///< true: no frame was written, the source is exhausted
  int64_t index = 0;           ///< 0-based position in the source's order (rgb.txt order)
  double timestamp = 0;        ///< seconds (the source's clock: recorded, or synthetic index/fps)
  int width = 0, height = 0;
  /// Depth was written into the supplied depth buffers. Invalid pixels are 0 in both buffers
  /// (the 7-Scenes marker 65535 is mapped to 0 as well).
  bool has_depth = false;
  bool has_pose = false;  ///< T_w2c holds the ground-truth pose
  /// Ground truth, world-to-camera (X_cam = R X_world + t, docs/design.md 2.4). Datasets store
  /// camera-to-world; the source inverts it here, and nowhere else.
  Eigen::Isometry3d T_w2c = Eigen::Isometry3d::Identity();
  Calibration calibration;  ///< the calibration of this frame (the same for a whole sequence)

  /// Camera-to-world (the TUM file convention).
  Eigen::Isometry3d T_c2w() const { return T_w2c.inverse(); }
};

/// A stream of frames. Not thread-safe: one caller thread per source.
class FrameSource {
 public:
  virtual ~FrameSource() = default;

  /// Size, calibration and contents of the stream. Valid after a successful open of the
  /// implementation.
  virtual const SourceInfo& info() const = 0;

  /// Writes the next frame into the caller's buffers in *frame. Returns kOk with
  /// frame->end_of_stream = true after the last frame. kInvalidArgument when rgb is null or a
  /// buffer is smaller than info() requires, kMisaligned when a buffer is not 64-byte aligned,
  /// kInvalidArgument / kDeviceError when a file is unreadable or malformed; last_error() then
  /// says which ("path:line: what"). Recorded sources allocate nothing per frame after the first.
  virtual Status next(Frame* frame) = 0;

  /// Starts again at the first frame (kUnsupported for live cameras).
  virtual Status rewind() = 0;

  /// Human-readable description of the last error; "" when none. Valid until the next call.
  virtual const char* last_error() const = 0;
};

/// Checks the caller buffers of *frame against `info` (null rgb, capacities, alignment).
/// Returns kOk, kInvalidArgument or kMisaligned.
inline Status check_frame_buffers(const SourceInfo& info, const Frame& frame) {
  auto aligned = [](const void* p) {
    return reinterpret_cast<uintptr_t>(p) % kFrameAlignment == 0;
  };
  if (frame.rgb == nullptr || frame.rgb_capacity < info.rgb_bytes())
    return Status::kInvalidArgument;
  if ((frame.depth_u16 != nullptr || frame.depth_m != nullptr) &&
      frame.depth_capacity < info.depth_elements()) {
    return Status::kInvalidArgument;
  }
  if (!aligned(frame.rgb) || !aligned(frame.depth_u16) || !aligned(frame.depth_m)) {
    return Status::kMisaligned;
  }
  return Status::kOk;
}

}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_FRAME_SOURCE_H_
