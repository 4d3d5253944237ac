// LibcameraSource: a FrameSource over libcamera (Debian libcamera-dev): camera manager, one
// video stream, a fixed set of requests recycled in a loop, conversion of each completed buffer
// into the caller's RGB frame (ports/capture/v4l2/pixel_convert.h).
//
// libcamera completes requests on its own thread; the adapter hands them to next() through a
// fixed ring under a mutex. The ring, requests and buffer mappings are set up once in open();
// the adapter allocates nothing per frame (libcamera's request bookkeeping is its own).
// Only one CameraManager may exist per process (a libcamera rule): one open source at a time.
// This header does not include libcamera (pimpl), so tools compile without its headers.
#ifndef DEEPTAM_PORTS_CAPTURE_LIBCAMERA_LIBCAMERA_SOURCE_H_
#define DEEPTAM_PORTS_CAPTURE_LIBCAMERA_LIBCAMERA_SOURCE_H_

#include <cstdint>
#include <memory>

#include "deeptam/status.h"
#include "ports/capture/frame_source.h"
#include "ports/capture/v4l2/pixel_convert.h"

namespace deeptam {
namespace capture {
namespace libcam {

/// Requests in flight (libcamera may ask for more through bufferCount; they are capped here).
constexpr int kMaxRequests = 8;

struct LibcameraOptions {
  /// Camera id as libcamera lists it (`cam --list`), or null / "" for the first camera.
  /// Copied at open().
  const char* camera_id = nullptr;
  /// Requested size; 0 x 0: the calibration's size, else the camera's default for the role.
  int32_t width = 0, height = 0;
  int buffers = 4;        ///< requests / buffers (2..kMaxRequests)
  int timeout_ms = 2000;  ///< wait for one completed request
  /// Calibration at the configured size; all 0 accepted (capture only), as for V4L2.
  Calibration calibration;
  /// Lower libcamera's log level to errors (it logs INFO lines to stderr by default).
  bool quiet = true;
};

class LibcameraSource final : public FrameSource {
 public:
  LibcameraSource();
  ~LibcameraSource() override;
  LibcameraSource(const LibcameraSource&) = delete;
  LibcameraSource& operator=(const LibcameraSource&) = delete;

  /// Starts a camera manager, acquires the camera, configures one VideoRecording stream in the
  /// first convertible format (BGR888 = R,G,B bytes; RGB888; YUYV; NV12; UYVY; R8; MJPEG),
  /// allocates and maps the buffers, queues every request and starts the camera. Errors
  /// (last_error(), "libcamera: ..."): kDeviceError "no cameras found", "camera ID not found
  /// (available: ...)", "camera manager failed to start", acquire (busy) / configure / start
  /// failures; kUnsupported "no convertible pixel format"; kInvalidArgument for options out of
  /// range, an invalid configuration, or a size that differs from the calibration.
  Status open(const LibcameraOptions& options);
  /// Stops the camera and releases everything. Idempotent.
  void close();

  const SourceInfo& info() const override { return info_; }
  /// Waits for the next completed request, converts its buffer, requeues it. Timestamps are the
  /// sensor timestamps (FrameMetadata::timestamp, CLOCK_BOOTTIME-based ns) in seconds.
  /// kTimeout "no frame within N ms"; kDeviceError "camera disconnected".
  Status next(Frame* frame) override;
  Status rewind() override;
  const char* last_error() const override { return error_; }

  const PixelLayout& layout() const { return layout_; }
  int64_t dropped_frames() const { return dropped_; }

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  SourceInfo info_;
  PixelLayout layout_;
  char error_[256] = {0};
  int64_t delivered_ = 0, dropped_ = 0;
};

/// Number of cameras libcamera sees (starts and stops a camera manager); -1 if it fails to
/// start. For `deeptam run --camera libcamera` diagnostics.
int count_cameras();

}  // namespace libcam
}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_LIBCAMERA_LIBCAMERA_SOURCE_H_
