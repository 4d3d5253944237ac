// `deeptam run --camera SPEC`: makes a FrameSource from a camera spec.
//   v4l2:/dev/videoN       a V4L2 capture node (ports/capture/v4l2)
//   libcamera[:ID]         a libcamera camera, the first one without ID (ports/capture/libcamera)
// The calibration file (`--intrinsics`, `fx fy cx cy width height [k1 k2 p1 p2 k3]`) gives the
// capture size as well: the camera is asked for width x height and must deliver exactly that.
#ifndef DEEPTAM_CLI_CAMERA_SOURCE_H_
#define DEEPTAM_CLI_CAMERA_SOURCE_H_

#include <cstdint>
#include <memory>
#include <string>

#include "deeptam/status.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace cli {

struct CameraSpec {
  enum class Kind { kV4l2, kLibcamera } kind = Kind::kV4l2;
  std::string device;  ///< V4L2 node, or libcamera id ("" = first camera)
};

/// Parses "v4l2:/dev/video0", "libcamera" or "libcamera:ID". False with *error otherwise.
bool parse_camera_spec(const std::string& text, CameraSpec* out, std::string* error);

/// Opens the camera of `spec` with the calibration in `intrinsics_file` (required), streaming.
/// `first`/`last` (a --frames A:B range, last -1 = unbounded) skip the first frames and end the
/// stream after frame `last`. kUnsupported when this build lacks the backend; otherwise the
/// source's own status with its message in *error.
Status open_camera_source(const std::string& spec, const std::string& intrinsics_file,
                          int64_t first, int64_t last, std::unique_ptr<capture::FrameSource>* out,
                          std::string* error);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_CAMERA_SOURCE_H_
