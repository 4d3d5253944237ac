// A simulated V4L2 capture driver behind the Syscalls table, for tests and fuzzers of the V4L2
// source (no camera exists on the build machines). It models, ioctl by ioctl, what the V4L2
// specification documents and what the vivid driver and videobuf2 do (the behaviour
// v4l2-compliance checks):
//   open        ENOENT for an unknown node (and after unplug); EBUSY when configured exclusive
//   QUERYCAP    capabilities | V4L2_CAP_DEVICE_CAPS, device_caps; ENOTTY when "not V4L2"
//   ENUM_FMT    index 0..n-1, EINVAL past the end or for another buffer type
//   G_FMT       the current format; S_FMT / TRY_FMT adjust: unknown pixel format -> the first
//               one (vivid; `legacy_einval` makes S_FMT fail with EINVAL as old drivers did),
//               nearest listed size, field NONE, bytesperline/sizeimage computed (rounded to
//               `stride_align`); EBUSY while buffers are allocated or another fd owns the queue
//   REQBUFS     MMAP only (EINVAL otherwise); count clamped to [min_buffers, max_buffers]; the
//               first fd allocating becomes the queue owner, others get EBUSY; count 0 frees,
//               EBUSY while a buffer is still mapped; EBUSY while streaming
//   QUERYBUF    length, m.offset cookie, flags (MAPPED, QUEUED, DONE); EINVAL for a bad index
//   mmap        by offset cookie, MAP_SHARED only; EINVAL for an unknown cookie or length
//   QBUF        EINVAL for a bad index or a buffer already queued
//   STREAMON    EINVAL without buffers; STREAMOFF returns every buffer to the application
//   DQBUF       EINVAL when not streaming; EAGAIN (O_NONBLOCK) with no finished buffer
//   poll        POLLIN when a buffer is done; a frame is "captured" into the oldest queued
//               buffer when the application polls (virtual 30 Hz clock, monotonic timestamps,
//               sequence numbers); times out (returns 0, no real wait) when stalled or when the
//               application holds every buffer; POLLERR|POLLHUP|POLLPRI after unplug
//   unplug      after `unplug_after` dequeued frames: every ioctl and mmap fails with ENODEV,
//               munmap and close still succeed (the kernel keeps the mapping alive)
// Nothing is allocated after REQBUFS. Not thread-safe.
#ifndef DEEPTAM_HOST_V4L2_SIM_SIM_DRIVER_H_
#define DEEPTAM_HOST_V4L2_SIM_SIM_DRIVER_H_

#include <cstddef>
#include <cstdint>

#include "host/synthetic/heap_array.h"
#include "ports/capture/v4l2/v4l2_syscalls.h"

namespace deeptam {
namespace capture {
namespace v4l2 {

constexpr int kSimMaxFormats = 8;
constexpr int kSimMaxSizes = 8;
constexpr int kSimMaxBuffers = 32;
constexpr int kSimMaxFds = 8;

struct SimFormat {
  uint32_t fourcc = 0;
  int32_t sizes[kSimMaxSizes][2] = {};  ///< discrete frame sizes (width, height)
  int num_sizes = 0;
};

struct SimConfig {
  const char* path = "/dev/video0";
  const char* driver = "vivid";
  const char* card = "Simulated camera";
  uint32_t device_caps = 0;  ///< 0: V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING
  SimFormat formats[kSimMaxFormats];
  int num_formats = 0;
  /// A fourcc ENUM_FMT lists after `formats` that S_FMT does not know (a driver bug, or a
  /// format the node only lists): S_FMT replaces it, or fails with EINVAL when legacy_einval.
  uint32_t enum_extra = 0;
  bool legacy_einval = false;   ///< S_FMT with an unlisted pixel format fails with EINVAL
  bool exclusive_open = false;  ///< open() fails with EBUSY (held by another process)
  bool not_v4l2 = false;        ///< every ioctl fails with ENOTTY (not a V4L2 node)
  bool reject_mmap_io = false;  ///< REQBUFS(MMAP) fails with EINVAL (read() I/O only)
  uint32_t min_buffers = 2, max_buffers = 8;
  uint32_t stride_align = 1;                 ///< bytesperline rounded up to a multiple of this
  uint32_t colorspace = 0;                   ///< 0: V4L2_COLORSPACE_SRGB
  uint32_t ycbcr_enc = 0, quantization = 0;  ///< 0: DEFAULT
  int64_t unplug_after = -1;      ///< frames dequeued before the device disappears; -1 never
  bool stalled = false;           ///< no frame is ever captured (poll times out)
  int spurious_every = 0;         ///< every Nth poll wakes up with no finished buffer
  int error_every = 0;            ///< every Nth captured frame has V4L2_BUF_FLAG_ERROR
  int skip_every = 0;             ///< every Nth capture skips a sequence number (a lost frame)
  uint32_t short_every = 0;       ///< every Nth frame has bytesused = sizeimage / 2
  const uint8_t* jpeg = nullptr;  ///< MJPEG payload of every frame
  size_t jpeg_bytes = 0;
};

struct SimStats {
  int64_t opens = 0, closes = 0, ioctls = 0, polls = 0, mmaps = 0, munmaps = 0;
  int64_t reqbufs = 0, querybufs = 0, qbufs = 0, dqbufs = 0, eagain = 0;
  int64_t frames_captured = 0;
  int open_fds = 0;   ///< currently open
  int mapped = 0;     ///< currently mapped buffers
  int allocated = 0;  ///< driver buffers currently allocated
};

class SimDriver {
 public:
  /// Copies the configuration. The node exists until unplug().
  explicit SimDriver(const SimConfig& config);
  SimDriver(const SimDriver&) = delete;
  SimDriver& operator=(const SimDriver&) = delete;

  /// The table that routes every call to this driver (ctx = this).
  const Syscalls& syscalls() const { return table_; }
  const SimStats& stats() const { return stats_; }
  SimConfig& config() { return config_; }
  /// Pulls the plug now.
  void unplug() { unplugged_ = true; }
  bool streaming() const { return streaming_; }
  /// Current format as G_FMT reports it.
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  uint32_t bytesperline() const { return bpl_; }
  uint32_t sizeimage() const { return sizeimage_; }

  /// The deterministic test pattern of frame `sequence` in `fourcc` (every byte value occurs);
  /// what the driver writes into a buffer. `dst` holds sizeimage bytes.
  static void fill_pattern(uint32_t fourcc, uint32_t width, uint32_t height, uint32_t stride,
                           uint32_t sequence, uint8_t* dst);

  // Syscall entry points (public for the trampolines).
  int do_open(const char* path, int flags);
  int do_close(int fd);
  int do_ioctl(int fd, unsigned long request, void* arg);
  void* do_mmap(size_t length, int prot, int flags, int fd, long long offset);
  int do_munmap(void* addr, size_t length);
  int do_poll(struct pollfd* fds, nfds_t nfds, int timeout_ms);

 private:
  struct Buf {
    synthetic::HeapArray<uint8_t> mem;
    bool queued = false, done = false;
    int mapped = 0;
    uint32_t bytesused = 0, sequence = 0, flags = 0;
    int64_t timestamp_us = 0;
  };
  struct Fd {
    bool open = false;
    bool nonblock = false;
  };
  int fail(int err);
  bool valid_fd(int fd) const;
  const SimFormat* find_format(uint32_t fourcc) const;
  void apply_format(void* v4l2_format, bool set);
  void capture_one();

  SimConfig config_;
  Syscalls table_;
  SimStats stats_;
  Fd fds_[kSimMaxFds];
  Buf bufs_[kSimMaxBuffers];
  uint32_t num_bufs_ = 0;
  uint32_t queue_[kSimMaxBuffers] = {};  ///< FIFO of queued buffer indices
  uint32_t qhead_ = 0, qlen_ = 0;
  uint32_t done_[kSimMaxBuffers] = {};  ///< FIFO of finished buffer indices
  uint32_t dhead_ = 0, dlen_ = 0;
  int owner_ = -1;
  bool streaming_ = false, unplugged_ = false;
  uint32_t fourcc_ = 0, width_ = 0, height_ = 0, bpl_ = 0, sizeimage_ = 0;
  uint32_t sequence_ = 0;
  int64_t dequeued_ = 0, polls_ = 0;
};

}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_HOST_V4L2_SIM_SIM_DRIVER_H_
