#include "ports/capture/v4l2/v4l2_source.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace deeptam {
namespace capture {
namespace v4l2 {
namespace {

// Auto choice, best first: raw formats need no decoder and allocate nothing.
constexpr PixelFormat kPreference[] = {PixelFormat::kYuyv,  PixelFormat::kUyvy,  PixelFormat::kNv12,
                                       PixelFormat::kRgb24, PixelFormat::kBgr24, PixelFormat::kGrey,
                                       PixelFormat::kMjpeg};

void copy_str(char* dst, size_t cap, const void* src, size_t src_cap) {
  size_t n = 0;
  const char* s = static_cast<const char*>(src);
  while (n + 1 < cap && n < src_cap && s[n] != '\0') {
    dst[n] = s[n];
    ++n;
  }
  dst[n] = '\0';
}

YuvMatrix matrix_of(const v4l2_pix_format& p) {
  uint32_t enc = V4L2_YCBCR_ENC_DEFAULT, quant = V4L2_QUANTIZATION_DEFAULT;
  if (p.priv == V4L2_PIX_FMT_PRIV_MAGIC) {  // the extended fields are valid
    enc = p.ycbcr_enc;
    quant = p.quantization;
  }
  if (enc == V4L2_YCBCR_ENC_DEFAULT) {  // V4L2_MAP_YCBCR_ENC_DEFAULT
    enc = (p.colorspace == V4L2_COLORSPACE_REC709 || p.colorspace == V4L2_COLORSPACE_DCI_P3)
              ? V4L2_YCBCR_ENC_709
              : V4L2_YCBCR_ENC_601;
  }
  if (quant == V4L2_QUANTIZATION_DEFAULT) {  // V4L2_MAP_QUANTIZATION_DEFAULT for Y'CbCr
    quant = p.colorspace == V4L2_COLORSPACE_JPEG ? V4L2_QUANTIZATION_FULL_RANGE
                                                 : V4L2_QUANTIZATION_LIM_RANGE;
  }
  const bool full = quant == V4L2_QUANTIZATION_FULL_RANGE;
  if (enc == V4L2_YCBCR_ENC_709 || enc == V4L2_YCBCR_ENC_XV709) {
    return full ? YuvMatrix::kBt709Full : YuvMatrix::kBt709Limited;
  }
  return full ? YuvMatrix::kBt601Full : YuvMatrix::kBt601Limited;
}

}  // namespace

void fourcc_string(uint32_t fourcc, char out[5]) {
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    out[i] = (c >= 32 && c < 127) ? c : '?';
  }
  out[4] = '\0';
}

uint32_t v4l2_fourcc_of(PixelFormat f) {
  switch (f) {
    case PixelFormat::kYuyv:
      return V4L2_PIX_FMT_YUYV;
    case PixelFormat::kUyvy:
      return V4L2_PIX_FMT_UYVY;
    case PixelFormat::kNv12:
      return V4L2_PIX_FMT_NV12;
    case PixelFormat::kRgb24:
      return V4L2_PIX_FMT_RGB24;
    case PixelFormat::kBgr24:
      return V4L2_PIX_FMT_BGR24;
    case PixelFormat::kGrey:
      return V4L2_PIX_FMT_GREY;
    case PixelFormat::kMjpeg:
      return V4L2_PIX_FMT_MJPEG;
  }
  return 0;
}

bool pixel_format_of_fourcc(uint32_t fourcc, PixelFormat* out) {
  for (PixelFormat f : kPreference) {
    if (v4l2_fourcc_of(f) == fourcc) {
      *out = f;
      return true;
    }
  }
  if (fourcc == V4L2_PIX_FMT_JPEG) {  // JFIF frames: decoded like MJPEG
    *out = PixelFormat::kMjpeg;
    return true;
  }
  return false;
}

V4l2Source::~V4l2Source() { close(); }

int V4l2Source::xioctl(unsigned long request, void* arg) {
  int r;
  do {
    r = sys_.ioctl(sys_.ctx, fd_, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

Status V4l2Source::fail(Status s, const char* fmt, ...) {
  int n = std::snprintf(error_, sizeof error_, "v4l2: %s: ", device_);
  if (n < 0) n = 0;
  if (static_cast<size_t>(n) < sizeof error_) {
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(error_ + n, sizeof error_ - static_cast<size_t>(n), fmt, ap);
    va_end(ap);
  }
  return s;
}

Status V4l2Source::fail_errno(Status s, const char* what, int err) {
  return fail(s, "%s failed: %s (errno %d)", what, std::strerror(err), err);
}

Status V4l2Source::disconnected() {
  unplugged_ = true;
  return fail(Status::kDeviceError,
              "device disconnected (ENODEV) while streaming, after %lld frames",
              static_cast<long long>(delivered_));
}

Status V4l2Source::open(const V4l2Options& o) {
  close();
  error_[0] = '\0';
  unplugged_ = false;
  delivered_ = dropped_ = 0;
  last_sequence_ = -1;
  num_formats_ = 0;
  copy_str(device_, sizeof device_, o.device != nullptr ? o.device : "", sizeof device_);
  if (o.device == nullptr || o.device[0] == '\0' || std::strlen(o.device) >= sizeof device_) {
    return fail(Status::kInvalidArgument, "device path missing or longer than %zu bytes",
                sizeof device_ - 1);
  }
  if (o.buffers < 2 || o.buffers > kMaxBuffers || o.timeout_ms <= 0 || o.width < 0 ||
      o.height < 0 || o.max_consecutive_drops < 0) {
    return fail(Status::kInvalidArgument,
                "options out of range (buffers 2..%d, timeout_ms > 0, size >= 0)", kMaxBuffers);
  }
  timeout_ms_ = o.timeout_ms;
  max_drops_ = o.max_consecutive_drops;

  fd_ = sys_.open(sys_.ctx, device_, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int e = errno;
    fd_ = -1;
    if (e == ENOENT || e == ENXIO || e == ENODEV) {
      return fail(Status::kDeviceError, "no such device");
    }
    if (e == EACCES || e == EPERM) {
      return fail(Status::kDeviceError, "permission denied (is the user in the 'video' group?)");
    }
    if (e == EBUSY) {
      return fail(Status::kDeviceError, "device busy (EBUSY on open: another program holds it)");
    }
    return fail_errno(Status::kDeviceError, "open", e);
  }

  v4l2_capability cap;
  std::memset(&cap, 0, sizeof cap);
  if (xioctl(VIDIOC_QUERYCAP, &cap) != 0) {
    const int e = errno;
    close();
    if (e == ENODEV) return fail(Status::kDeviceError, "no such device");
    return fail(Status::kDeviceError, "not a V4L2 device (VIDIOC_QUERYCAP failed: %s)",
                std::strerror(e));
  }
  copy_str(driver_, sizeof driver_, cap.driver, sizeof cap.driver);
  copy_str(card_, sizeof card_, cap.card, sizeof cap.card);
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0) {
    close();
    if ((caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) != 0) {
      return fail(Status::kUnsupported,
                  "multi-planar capture only (V4L2_CAP_VIDEO_CAPTURE_MPLANE); this source "
                  "supports single-planar capture (use libcamera for this camera)");
    }
    return fail(Status::kUnsupported, "not a video capture device (%s, capabilities 0x%08x)",
                driver_, caps);
  }
  if ((caps & V4L2_CAP_STREAMING) == 0) {
    close();
    return fail(Status::kUnsupported, "no streaming I/O (V4L2_CAP_STREAMING missing)");
  }
  Status s = negotiate(o);
  if (s == Status::kOk) s = start_streaming(o);
  if (s != Status::kOk) close();
  return s;
}

Status V4l2Source::negotiate(const V4l2Options& o) {
  char a[5], b[5];
  char offered[kMaxFormats * 5 + 1] = {0};
  for (uint32_t i = 0; i < 256; ++i) {
    v4l2_fmtdesc d;
    std::memset(&d, 0, sizeof d);
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(VIDIOC_ENUM_FMT, &d) != 0) {
      if (errno == EINVAL) break;  // end of the list
      if (errno == ENODEV) return fail(Status::kDeviceError, "no such device");
      return fail_errno(Status::kDeviceError, "VIDIOC_ENUM_FMT", errno);
    }
    if (num_formats_ < kMaxFormats) {
      formats_[num_formats_++] = d.pixelformat;
      fourcc_string(d.pixelformat, a);
      std::strcat(offered, num_formats_ > 1 ? " " : "");
      std::strcat(offered, a);
    }
  }
  auto offers = [this](uint32_t fourcc) {
    for (int i = 0; i < num_formats_; ++i) {
      if (formats_[i] == fourcc) return true;
    }
    return false;
  };
  auto fourcc_for = [&](PixelFormat f) -> uint32_t {
    if (f == PixelFormat::kMjpeg && !offers(V4L2_PIX_FMT_MJPEG) && offers(V4L2_PIX_FMT_JPEG)) {
      return V4L2_PIX_FMT_JPEG;
    }
    return offers(v4l2_fourcc_of(f)) ? v4l2_fourcc_of(f) : 0;
  };
  fourcc_ = 0;
  PixelFormat chosen = o.format;
  if (!o.any_format) {
    if (!pixel_format_supported(o.format)) {
      return fail(Status::kUnsupported, "pixel format %s needs libjpeg, which this build lacks",
                  pixel_format_name(o.format));
    }
    fourcc_ = fourcc_for(o.format);
    if (fourcc_ == 0) {
      return fail(Status::kUnsupported, "pixel format %s not offered (device offers: %s)",
                  pixel_format_name(o.format), num_formats_ ? offered : "nothing");
    }
  } else {
    for (PixelFormat f : kPreference) {
      if (!pixel_format_supported(f)) continue;
      fourcc_ = fourcc_for(f);
      if (fourcc_ != 0) {
        chosen = f;
        break;
      }
    }
    if (fourcc_ == 0) {
      return fail(Status::kUnsupported,
                  "no supported pixel format (device offers: %s; supported: YUYV UYVY NV12 RGB3 "
                  "BGR3 GREY%s)",
                  num_formats_ ? offered : "nothing",
                  pixel_format_supported(PixelFormat::kMjpeg) ? " MJPG JPEG" : "");
    }
  }

  v4l2_format f;
  std::memset(&f, 0, sizeof f);
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  int32_t want_w = o.width, want_h = o.height;
  if (want_w == 0 || want_h == 0) {
    want_w = o.calibration.width;
    want_h = o.calibration.height;
  }
  if (want_w == 0 || want_h == 0) {  // keep the driver's current size
    if (xioctl(VIDIOC_G_FMT, &f) != 0)
      return fail_errno(Status::kDeviceError, "VIDIOC_G_FMT", errno);
    want_w = static_cast<int32_t>(f.fmt.pix.width);
    want_h = static_cast<int32_t>(f.fmt.pix.height);
    std::memset(&f, 0, sizeof f);
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  }
  f.fmt.pix.width = static_cast<uint32_t>(want_w);
  f.fmt.pix.height = static_cast<uint32_t>(want_h);
  f.fmt.pix.pixelformat = fourcc_;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  fourcc_string(fourcc_, a);
  if (xioctl(VIDIOC_S_FMT, &f) != 0) {
    const int e = errno;
    if (e == EBUSY) {
      return fail(Status::kDeviceError,
                  "device busy (VIDIOC_S_FMT: EBUSY; another program is streaming from it)");
    }
    if (e == EINVAL) {
      return fail(Status::kUnsupported, "format %s %dx%d rejected (VIDIOC_S_FMT: EINVAL)", a,
                  want_w, want_h);
    }
    if (e == ENODEV) return fail(Status::kDeviceError, "no such device");
    return fail_errno(Status::kDeviceError, "VIDIOC_S_FMT", e);
  }
  // Read back what the driver keeps (S_FMT already returns it; G_FMT is the authority).
  std::memset(&f, 0, sizeof f);
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_G_FMT, &f) != 0) return fail_errno(Status::kDeviceError, "VIDIOC_G_FMT", errno);
  const v4l2_pix_format& p = f.fmt.pix;
  if (p.pixelformat != fourcc_) {
    fourcc_string(p.pixelformat, b);
    return fail(Status::kUnsupported, "the driver replaced pixel format %s by %s", a, b);
  }
  if (p.field != V4L2_FIELD_NONE) {
    return fail(Status::kUnsupported, "interlaced capture (field %u) is not supported", p.field);
  }
  if (p.width == 0 || p.height == 0 || p.width > 16384 || p.height > 16384) {
    return fail(Status::kDeviceError, "driver reports an invalid size %ux%u", p.width, p.height);
  }
  layout_.format = chosen;
  layout_.width = static_cast<int32_t>(p.width);
  layout_.height = static_cast<int32_t>(p.height);
  layout_.matrix = matrix_of(p);
  const size_t min = min_stride(chosen, layout_.width);
  layout_.stride = chosen == PixelFormat::kMjpeg ? 0 : (p.bytesperline ? p.bytesperline : min);
  if (layout_.stride < min) {
    return fail(Status::kDeviceError, "driver reports bytesperline %u below the minimum %zu",
                p.bytesperline, min);
  }
  if (chosen != PixelFormat::kMjpeg && p.sizeimage != 0 && p.sizeimage < frame_bytes(layout_)) {
    return fail(Status::kDeviceError, "driver reports sizeimage %u below the frame's %zu bytes",
                p.sizeimage, frame_bytes(layout_));
  }
  info_ = SourceInfo();
  info_.frame_count = -1;
  info_.calibration = o.calibration;
  if (o.calibration.valid()) {
    if (o.calibration.width != layout_.width || o.calibration.height != layout_.height) {
      return fail(Status::kInvalidArgument,
                  "the driver negotiated %dx%d but the calibration is for %dx%d (calibrate at "
                  "the negotiated size)",
                  layout_.width, layout_.height, o.calibration.width, o.calibration.height);
    }
  } else {
    info_.calibration.width = layout_.width;
    info_.calibration.height = layout_.height;
  }
  return Status::kOk;
}

Status V4l2Source::start_streaming(const V4l2Options& o) {
  v4l2_requestbuffers req;
  std::memset(&req, 0, sizeof req);
  req.count = static_cast<uint32_t>(o.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(VIDIOC_REQBUFS, &req) != 0) {
    const int e = errno;
    if (e == EBUSY) {
      return fail(Status::kDeviceError,
                  "device busy (VIDIOC_REQBUFS: EBUSY; another program owns the buffers)");
    }
    if (e == EINVAL) {
      return fail(Status::kUnsupported, "mmap streaming not supported (VIDIOC_REQBUFS: EINVAL)");
    }
    return fail_errno(Status::kDeviceError, "VIDIOC_REQBUFS", e);
  }
  if (req.count < 2) {
    // Still owns req.count buffers: close() frees them with REQBUFS(0).
    num_buffers_ = 0;
    return fail(Status::kDeviceError, "insufficient buffer memory (REQBUFS granted %u of %d)",
                req.count, o.buffers);
  }
  const int n =
      req.count > static_cast<uint32_t>(kMaxBuffers) ? kMaxBuffers : static_cast<int>(req.count);
  for (int i = 0; i < n; ++i) {
    v4l2_buffer b;
    std::memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = static_cast<uint32_t>(i);
    if (xioctl(VIDIOC_QUERYBUF, &b) != 0) {
      return fail_errno(Status::kDeviceError, "VIDIOC_QUERYBUF", errno);
    }
    void* p = sys_.mmap(sys_.ctx, nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_,
                        static_cast<off_t>(b.m.offset));
    if (p == MAP_FAILED) {
      return fail(Status::kDeviceError, "mmap of buffer %d (%u bytes) failed: %s", i, b.length,
                  std::strerror(errno));
    }
    buffers_[i].start = p;
    buffers_[i].length = b.length;
    num_buffers_ = i + 1;
  }
  for (int i = 0; i < n; ++i) {
    v4l2_buffer b;
    std::memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = static_cast<uint32_t>(i);
    if (xioctl(VIDIOC_QBUF, &b) != 0) return fail_errno(Status::kDeviceError, "VIDIOC_QBUF", errno);
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(VIDIOC_STREAMON, &type) != 0) {
    return fail_errno(Status::kDeviceError, "VIDIOC_STREAMON", errno);
  }
  streaming_ = true;
  return Status::kOk;
}

void V4l2Source::close() {
  if (fd_ < 0) return;
  const int saved = errno;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    (void)xioctl(VIDIOC_STREAMOFF, &type);
  }
  for (int i = 0; i < num_buffers_; ++i) {
    if (buffers_[i].start != nullptr)
      (void)sys_.munmap(sys_.ctx, buffers_[i].start, buffers_[i].length);
    buffers_[i] = Buffer();
  }
  if (!unplugged_) {
    // Frees the driver's buffers now (vb2 refuses with EBUSY while any is still mapped).
    v4l2_requestbuffers req;
    std::memset(&req, 0, sizeof req);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    (void)xioctl(VIDIOC_REQBUFS, &req);
  }
  (void)sys_.close(sys_.ctx, fd_);
  fd_ = -1;
  num_buffers_ = 0;
  streaming_ = false;
  errno = saved;
}

Status V4l2Source::rewind() { return fail(Status::kUnsupported, "a live camera cannot rewind"); }

Status V4l2Source::next(Frame* frame) {
  if (frame == nullptr) return fail(Status::kInvalidArgument, "null frame");
  if (unplugged_) return disconnected();
  if (fd_ < 0 || !streaming_) return fail(Status::kInvalidArgument, "not open");
  const Status bs = check_frame_buffers(info_, *frame);
  if (bs != Status::kOk) {
    return fail(bs, "frame buffers: rgb needs %zu bytes, 64-byte aligned", info_.rgb_bytes());
  }
  frame->end_of_stream = false;
  int drops = 0;
  for (;;) {
    pollfd p;
    p.fd = fd_;
    p.events = POLLIN;
    p.revents = 0;
    const int r = sys_.poll(sys_.ctx, &p, 1, timeout_ms_);
    if (r < 0) {
      if (errno == EINTR) continue;
      return fail_errno(Status::kDeviceError, "poll", errno);
    }
    if (r == 0) return fail(Status::kTimeout, "no frame within %d ms", timeout_ms_);
    v4l2_buffer b;
    std::memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    // After POLLERR/POLLHUP DQBUF still tells why (ENODEV: unregistered, i.e. unplugged).
    if (xioctl(VIDIOC_DQBUF, &b) != 0) {
      const int e = errno;
      if (e == ENODEV) return disconnected();
      if (e == EAGAIN) {
        if ((p.revents & POLLIN) == 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
          return fail(Status::kDeviceError, "poll reported an error (revents 0x%x) and no frame",
                      static_cast<unsigned>(p.revents));
        }
        continue;  // spurious wake-up
      }
      if (e == EIO) {  // signal loss or a transient driver error: a lost frame
        ++dropped_;
        if (++drops > max_drops_) {
          return fail(Status::kDeviceError, "%d frames in a row lost (VIDIOC_DQBUF: EIO)", drops);
        }
        continue;
      }
      return fail_errno(Status::kDeviceError, "VIDIOC_DQBUF", e);
    }
    if (b.index >= static_cast<uint32_t>(num_buffers_)) {
      return fail(Status::kDeviceError, "VIDIOC_DQBUF returned buffer %u of %d", b.index,
                  num_buffers_);
    }
    if (last_sequence_ >= 0 && static_cast<int64_t>(b.sequence) > last_sequence_ + 1) {
      dropped_ += static_cast<int64_t>(b.sequence) - last_sequence_ - 1;
    }
    last_sequence_ = b.sequence;
    const Buffer& buf = buffers_[b.index];
    size_t used = b.bytesused;
    if (used > buf.length) used = buf.length;
    Status cs = Status::kInvalidArgument;
    if ((b.flags & V4L2_BUF_FLAG_ERROR) == 0 && used > 0) {
      cs = convert_to_rgb(layout_, static_cast<const uint8_t*>(buf.start), used, frame->rgb,
                          static_cast<size_t>(layout_.width) * 3);
    }
    if (xioctl(VIDIOC_QBUF, &b) != 0) {
      if (errno == ENODEV) return disconnected();
      return fail_errno(Status::kDeviceError, "VIDIOC_QBUF", errno);
    }
    if (cs != Status::kOk) {  // flagged, short or corrupt: drop it and wait for the next
      ++dropped_;
      if (++drops > max_drops_) {
        return fail(Status::kDeviceError, "%d frames in a row dropped (corrupt or incomplete)",
                    drops);
      }
      continue;
    }
    frame->index = delivered_++;
    frame->timestamp =
        static_cast<double>(b.timestamp.tv_sec) + static_cast<double>(b.timestamp.tv_usec) * 1e-6;
    frame->width = layout_.width;
    frame->height = layout_.height;
    frame->has_depth = false;
    frame->has_pose = false;
    frame->calibration = info_.calibration;
    return Status::kOk;
  }
}

}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam
