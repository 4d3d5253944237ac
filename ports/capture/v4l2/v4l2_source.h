// V4l2Source: a FrameSource over a Video4Linux2 capture device (webcams through uvcvideo, CSI
// bridges with a single-planar capture node, vivid). Opening does the whole setup once:
// VIDIOC_QUERYCAP, format negotiation (ENUM_FMT, S_FMT, G_FMT), REQBUFS with a fixed buffer
// count, QUERYBUF + mmap of each buffer, QBUF of all, STREAMON. next() polls, dequeues one
// buffer, converts it into the caller's RGB frame (ports/capture/v4l2/pixel_convert.h) and
// queues it again: no allocation per frame (MJPEG: libjpeg's own per-image pools).
//
// Frames are delivered at the negotiated size with the caller's calibration; the pipeline maps
// them to the canonical 320x240 with lib/include/deeptam/geometry/resample.h like every source.
// Every system call goes through a Syscalls table (v4l2_syscalls.h), so tests run the whole
// source against the simulated driver of sim_driver.h.
#ifndef DEEPTAM_PORTS_CAPTURE_V4L2_V4L2_SOURCE_H_
#define DEEPTAM_PORTS_CAPTURE_V4L2_V4L2_SOURCE_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/status.h"
#include "ports/capture/frame_source.h"
#include "ports/capture/v4l2/pixel_convert.h"
#include "ports/capture/v4l2/v4l2_syscalls.h"

namespace deeptam {
namespace capture {
namespace v4l2 {

/// Buffers of the mmap ring (REQBUFS may grant fewer or more; more are capped here).
constexpr int kMaxBuffers = 16;
/// Pixel formats ENUM_FMT may list that are remembered (for messages and the choice).
constexpr int kMaxFormats = 32;

struct V4l2Options {
  /// Device node, e.g. "/dev/video0". Copied at open().
  const char* device = "/dev/video0";
  /// Requested size; 0 x 0: the calibration's size. S_FMT may adjust it: the source then fails
  /// unless the calibration is absent (width/height 0 and invalid), see `calibration`.
  int32_t width = 0, height = 0;
  /// Force one format; unset (`any_format` true): the first of YUYV, UYVY, NV12, RGB24, BGR24,
  /// GREY, MJPEG that the device lists (raw formats first: no decoding cost, no allocation).
  bool any_format = true;
  PixelFormat format = PixelFormat::kYuyv;
  /// mmap buffers to request (2..kMaxBuffers).
  int buffers = 4;
  /// poll() deadline per frame, milliseconds.
  int timeout_ms = 2000;
  /// Frames in a row that may be dropped (V4L2_BUF_FLAG_ERROR, short or corrupt) before next()
  /// fails with kDeviceError.
  int max_consecutive_drops = 30;
  /// The calibration of the camera at the negotiated size (`--intrinsics`). It must match the
  /// negotiated size. An invalid calibration (all 0) is accepted and delivered as-is (a
  /// capture-only use; the tracker needs intrinsics).
  Calibration calibration;
};

class V4l2Source final : public FrameSource {
 public:
  /// `sys` must outlive the source; the default is the real system calls.
  explicit V4l2Source(const Syscalls& sys = system_syscalls()) : sys_(sys) {}
  ~V4l2Source() override;
  V4l2Source(const V4l2Source&) = delete;
  V4l2Source& operator=(const V4l2Source&) = delete;

  /// Opens the device and starts streaming. Returns kOk, or (with last_error() saying why,
  /// "v4l2: DEVICE: ..."):
  ///   kDeviceError  "no such device" (ENOENT/ENXIO/ENODEV), "permission denied", "device busy"
  ///                 (EBUSY on open, S_FMT or REQBUFS: another program streams), "not a V4L2
  ///                 device" (QUERYCAP fails), mmap or STREAMON failures
  ///   kUnsupported  "not a video capture device", "no streaming I/O", "no supported pixel
  ///                 format", "pixel format X not offered", "driver replaced X by Y", mmap
  ///                 streaming not supported
  ///   kInvalidArgument  options out of range, or the negotiated size differs from the
  ///                 calibration's
  /// Allocates nothing (the ring is the driver's memory, the bookkeeping fixed arrays).
  Status open(const V4l2Options& options);
  /// Stops streaming, unmaps, frees the driver's buffers and closes the device. Idempotent.
  void close();

  const SourceInfo& info() const override { return info_; }
  /// Waits (poll) for the next frame, converts it into frame->rgb, timestamps it with the
  /// kernel's buffer timestamp (seconds; CLOCK_MONOTONIC for monotonic drivers) and requeues
  /// the buffer. No depth, no pose. kTimeout: no frame within timeout_ms ("no frame within N
  /// ms"); kDeviceError: "device disconnected" (ENODEV: unplugged mid-stream; later calls fail
  /// the same way), too many dropped frames, other ioctl failures. Allocates nothing for raw
  /// formats.
  Status next(Frame* frame) override;
  /// kUnsupported: a live camera cannot rewind.
  Status rewind() override;
  const char* last_error() const override { return error_; }

  /// Negotiated layout (format, size, stride, YUV matrix). Valid after open().
  const PixelLayout& layout() const { return layout_; }
  /// Buffers granted by REQBUFS (after the kMaxBuffers cap).
  int buffer_count() const { return num_buffers_; }
  /// Frames lost: gaps in the driver's sequence numbers plus buffers dropped here.
  int64_t dropped_frames() const { return dropped_; }
  /// The driver name and card of QUERYCAP ("uvcvideo", "HD Webcam C920").
  const char* driver() const { return driver_; }
  const char* card() const { return card_; }
  /// Formats ENUM_FMT listed, as V4L2 fourccs.
  int num_device_formats() const { return num_formats_; }
  uint32_t device_format(int i) const { return formats_[i]; }

 private:
  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };
  int xioctl(unsigned long request, void* arg);
  Status fail(Status s, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  Status fail_errno(Status s, const char* what, int err);
  Status negotiate(const V4l2Options& o);
  Status start_streaming(const V4l2Options& o);
  Status disconnected();

  const Syscalls& sys_;
  int fd_ = -1;
  char device_[128] = {0};
  char driver_[32] = {0};
  char card_[64] = {0};
  char error_[256] = {0};
  uint32_t formats_[kMaxFormats] = {0};
  int num_formats_ = 0;
  uint32_t fourcc_ = 0;
  PixelLayout layout_;
  SourceInfo info_;
  Buffer buffers_[kMaxBuffers];
  int num_buffers_ = 0;
  bool streaming_ = false;
  bool unplugged_ = false;
  int timeout_ms_ = 2000;
  int max_drops_ = 30;
  int64_t delivered_ = 0;
  int64_t dropped_ = 0;
  int64_t last_sequence_ = -1;
};

/// "YUYV" for 0x56595559 (the fourcc's four characters; non-printable ones as '?').
void fourcc_string(uint32_t fourcc, char out[5]);
/// The V4L2 fourcc of a format (MJPEG: V4L2_PIX_FMT_MJPEG).
uint32_t v4l2_fourcc_of(PixelFormat f);
/// The format of a V4L2 fourcc; false when the sources do not convert it.
bool pixel_format_of_fourcc(uint32_t fourcc, PixelFormat* out);

}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_V4L2_V4L2_SOURCE_H_
