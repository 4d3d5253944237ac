#include "host/v4l2_sim/sim_driver.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace deeptam {
namespace capture {
namespace v4l2 {
namespace {

constexpr int kFdBase = 100;
constexpr uint32_t kCookieShift = 20;  // m.offset = index << 20 (page aligned, like vb2)
constexpr int64_t kFramePeriodUs = 33333;
constexpr int64_t kClockStartUs = 1000LL * 1000000LL;

SimDriver* self(void* ctx) { return static_cast<SimDriver*>(ctx); }
int t_open(void* c, const char* p, int f) { return self(c)->do_open(p, f); }
int t_close(void* c, int fd) { return self(c)->do_close(fd); }
int t_ioctl(void* c, int fd, unsigned long r, void* a) { return self(c)->do_ioctl(fd, r, a); }
void* t_mmap(void* c, void*, size_t len, int prot, int flags, int fd, off_t off) {
  return self(c)->do_mmap(len, prot, flags, fd, static_cast<long long>(off));
}
int t_munmap(void* c, void* a, size_t len) { return self(c)->do_munmap(a, len); }
int t_poll(void* c, struct pollfd* f, nfds_t n, int t) { return self(c)->do_poll(f, n, t); }

uint32_t round_up(uint32_t v, uint32_t a) { return a <= 1 ? v : (v + a - 1) / a * a; }

void copy_name(uint8_t* dst, size_t cap, const char* src) {
  std::memset(dst, 0, cap);
  if (src != nullptr) std::strncpy(reinterpret_cast<char*>(dst), src, cap - 1);
}

}  // namespace

SimDriver::SimDriver(const SimConfig& config) : config_(config) {
  table_ = Syscalls{t_open, t_close, t_ioctl, t_mmap, t_munmap, t_poll, this};
  if (config_.device_caps == 0) config_.device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  if (config_.colorspace == 0) config_.colorspace = V4L2_COLORSPACE_SRGB;
  if (config_.num_formats > 0 && config_.formats[0].num_sizes > 0) {
    v4l2_format f;
    std::memset(&f, 0, sizeof f);
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.pixelformat = config_.formats[0].fourcc;
    f.fmt.pix.width = static_cast<uint32_t>(config_.formats[0].sizes[0][0]);
    f.fmt.pix.height = static_cast<uint32_t>(config_.formats[0].sizes[0][1]);
    apply_format(&f, true);
  }
}

int SimDriver::fail(int err) {
  errno = err;
  return -1;
}

bool SimDriver::valid_fd(int fd) const {
  return fd >= kFdBase && fd < kFdBase + kSimMaxFds && fds_[fd - kFdBase].open;
}

const SimFormat* SimDriver::find_format(uint32_t fourcc) const {
  for (int i = 0; i < config_.num_formats; ++i) {
    if (config_.formats[i].fourcc == fourcc) return &config_.formats[i];
  }
  return nullptr;
}

void SimDriver::fill_pattern(uint32_t fourcc, uint32_t w, uint32_t h, uint32_t stride, uint32_t seq,
                             uint8_t* dst) {
  auto v = [seq](uint32_t x, uint32_t y, uint32_t c) {
    return static_cast<uint8_t>((x * 7 + y * 13 + c * 101 + seq * 3) & 0xff);
  };
  switch (fourcc) {
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY:
      for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < (w + 1) / 2 * 4; ++x) dst[y * stride + x] = v(x, y, 0);
      }
      break;
    case V4L2_PIX_FMT_NV12:
      for (uint32_t y = 0; y < h + (h + 1) / 2; ++y) {
        for (uint32_t x = 0; x < (w + 1) / 2 * 2; ++x) dst[y * stride + x] = v(x, y, 1);
      }
      break;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24:
      for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w * 3; ++x) dst[y * stride + x] = v(x, y, 2);
      }
      break;
    case V4L2_PIX_FMT_GREY:
      for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) dst[y * stride + x] = v(x, y, 3);
      }
      break;
    default:
      break;
  }
}

void SimDriver::apply_format(void* arg, bool set) {
  v4l2_pix_format& p = static_cast<v4l2_format*>(arg)->fmt.pix;
  const SimFormat* sf = find_format(p.pixelformat);
  if (sf == nullptr) sf = &config_.formats[0];
  // Nearest listed size (v4l2_find_nearest_size: smallest |dw| + |dh|).
  int best = 0;
  int64_t best_d = -1;
  for (int i = 0; i < sf->num_sizes; ++i) {
    const int64_t d = (sf->sizes[i][0] > static_cast<int32_t>(p.width)
                           ? sf->sizes[i][0] - static_cast<int64_t>(p.width)
                           : static_cast<int64_t>(p.width) - sf->sizes[i][0]) +
                      (sf->sizes[i][1] > static_cast<int32_t>(p.height)
                           ? sf->sizes[i][1] - static_cast<int64_t>(p.height)
                           : static_cast<int64_t>(p.height) - sf->sizes[i][1]);
    if (best_d < 0 || d < best_d) {
      best_d = d;
      best = i;
    }
  }
  const uint32_t w = static_cast<uint32_t>(sf->sizes[best][0]);
  const uint32_t h = static_cast<uint32_t>(sf->sizes[best][1]);
  uint32_t bpl = 0, size = 0;
  switch (sf->fourcc) {
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY:
      bpl = round_up((w + 1) / 2 * 4, config_.stride_align);
      size = bpl * h;
      break;
    case V4L2_PIX_FMT_NV12:
      bpl = round_up((w + 1) / 2 * 2, config_.stride_align);
      size = bpl * (h + (h + 1) / 2);
      break;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24:
      bpl = round_up(w * 3, config_.stride_align);
      size = bpl * h;
      break;
    case V4L2_PIX_FMT_GREY:
      bpl = round_up(w, config_.stride_align);
      size = bpl * h;
      break;
    default:  // compressed: bytesperline 0, sizeimage an upper bound
      bpl = 0;
      size = w * h * 2 + 4096;
      break;
  }
  std::memset(&p, 0, sizeof p);
  p.width = w;
  p.height = h;
  p.pixelformat = sf->fourcc;
  p.field = V4L2_FIELD_NONE;
  p.bytesperline = bpl;
  p.sizeimage = size;
  p.colorspace = config_.colorspace;
  p.priv = V4L2_PIX_FMT_PRIV_MAGIC;
  p.ycbcr_enc = config_.ycbcr_enc;
  p.quantization = config_.quantization;
  if (set) {
    fourcc_ = p.pixelformat;
    width_ = w;
    height_ = h;
    bpl_ = bpl;
    sizeimage_ = size;
  }
}

int SimDriver::do_open(const char* path, int flags) {
  ++stats_.opens;
  if (unplugged_ || path == nullptr || config_.path == nullptr ||
      std::strcmp(path, config_.path) != 0) {
    return fail(ENOENT);
  }
  if (config_.exclusive_open) return fail(EBUSY);
  for (int i = 0; i < kSimMaxFds; ++i) {
    if (!fds_[i].open) {
      fds_[i].open = true;
      fds_[i].nonblock = (flags & O_NONBLOCK) != 0;
      ++stats_.open_fds;
      return kFdBase + i;
    }
  }
  return fail(EMFILE);
}

int SimDriver::do_close(int fd) {
  ++stats_.closes;
  if (!valid_fd(fd)) return fail(EBADF);
  fds_[fd - kFdBase].open = false;
  --stats_.open_fds;
  if (owner_ == fd) {  // vb2_fop_release: the owner's close stops streaming, frees the queue
    streaming_ = false;
    qlen_ = dlen_ = 0;
    owner_ = -1;
    for (uint32_t i = 0; i < num_bufs_; ++i) {
      if (bufs_[i].mapped == 0) {
        bufs_[i].mem = synthetic::HeapArray<uint8_t>();
        --stats_.allocated;
      }
    }
    num_bufs_ = 0;
  }
  return 0;
}

void SimDriver::capture_one() {
  const uint32_t i = queue_[qhead_];
  qhead_ = (qhead_ + 1) % kSimMaxBuffers;
  --qlen_;
  Buf& b = bufs_[i];
  if (config_.skip_every > 0 && (stats_.frames_captured + 1) % config_.skip_every == 0) ++sequence_;
  b.sequence = sequence_++;
  b.timestamp_us = kClockStartUs + static_cast<int64_t>(b.sequence) * kFramePeriodUs;
  b.flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF;
  ++stats_.frames_captured;
  if (fourcc_ == V4L2_PIX_FMT_MJPEG || fourcc_ == V4L2_PIX_FMT_JPEG) {
    const size_t n = config_.jpeg_bytes < b.mem.size() ? config_.jpeg_bytes : b.mem.size();
    if (n > 0) std::memcpy(b.mem.data(), config_.jpeg, n);
    b.bytesused = static_cast<uint32_t>(n);
  } else {
    fill_pattern(fourcc_, width_, height_, bpl_, b.sequence, b.mem.data());
    b.bytesused = sizeimage_;
  }
  if (config_.error_every > 0 && stats_.frames_captured % config_.error_every == 0) {
    b.flags |= V4L2_BUF_FLAG_ERROR;
  }
  if (config_.short_every > 0 &&
      stats_.frames_captured % static_cast<int64_t>(config_.short_every) == 0) {
    b.bytesused /= 2;
  }
  b.queued = false;
  b.done = true;
  done_[(dhead_ + dlen_) % kSimMaxBuffers] = i;
  ++dlen_;
}

int SimDriver::do_poll(struct pollfd* fds, nfds_t nfds, int timeout_ms) {
  ++stats_.polls;
  (void)timeout_ms;  // virtual time: a timeout returns at once
  if (nfds != 1 || fds == nullptr) return fail(EINVAL);
  pollfd& p = fds[0];
  p.revents = 0;
  if (!valid_fd(p.fd)) {
    p.revents = POLLNVAL;
    return 1;
  }
  if (config_.unplug_after >= 0 && dequeued_ >= config_.unplug_after) unplugged_ = true;
  if (unplugged_) {  // v4l2_poll() on an unregistered node
    p.revents = static_cast<short>(POLLERR | POLLHUP | POLLPRI);
    return 1;
  }
  if (!streaming_ || p.fd != owner_) {  // vb2_poll: not streaming -> EPOLLERR
    p.revents = POLLERR;
    return 1;
  }
  ++polls_;
  if (config_.spurious_every > 0 && polls_ % config_.spurious_every == 0) {
    p.revents = static_cast<short>(p.events & POLLIN);
    return 1;
  }
  if (dlen_ == 0 && qlen_ > 0 && !config_.stalled) capture_one();
  if (dlen_ == 0) return 0;  // timed out
  p.revents = static_cast<short>(p.events & (POLLIN | POLLRDNORM));
  return 1;
}

void* SimDriver::do_mmap(size_t length, int prot, int flags, int fd, long long offset) {
  ++stats_.mmaps;
  if (!valid_fd(fd)) {
    errno = EBADF;
    return MAP_FAILED;
  }
  if (unplugged_) {
    errno = ENODEV;
    return MAP_FAILED;
  }
  const uint64_t idx = static_cast<uint64_t>(offset) >> kCookieShift;
  if ((flags & MAP_SHARED) == 0 || (prot & PROT_READ) == 0 || offset < 0 ||
      (static_cast<uint64_t>(offset) & ((1u << kCookieShift) - 1)) != 0 || idx >= num_bufs_ ||
      length == 0 || length > bufs_[idx].mem.size()) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  ++bufs_[idx].mapped;
  ++stats_.mapped;
  return bufs_[idx].mem.data();
}

int SimDriver::do_munmap(void* addr, size_t length) {
  ++stats_.munmaps;
  (void)length;
  for (uint32_t i = 0; i < num_bufs_; ++i) {
    if (bufs_[i].mem.data() == addr && bufs_[i].mapped > 0) {
      --bufs_[i].mapped;
      --stats_.mapped;
      return 0;
    }
  }
  for (Buf& b : bufs_) {  // a buffer whose queue was already released (close before munmap)
    if (b.mem.data() == addr && b.mapped > 0) {
      --b.mapped;
      --stats_.mapped;
      if (b.mapped == 0) {
        b.mem = synthetic::HeapArray<uint8_t>();
        --stats_.allocated;
      }
      return 0;
    }
  }
  return fail(EINVAL);
}

int SimDriver::do_ioctl(int fd, unsigned long request, void* arg) {
  ++stats_.ioctls;
  if (!valid_fd(fd)) return fail(EBADF);
  if (config_.not_v4l2) return fail(ENOTTY);
  if (unplugged_) return fail(ENODEV);
  if (arg == nullptr) return fail(EFAULT);
  const bool other_owner = owner_ >= 0 && owner_ != fd;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      v4l2_capability* c = static_cast<v4l2_capability*>(arg);
      std::memset(c, 0, sizeof *c);
      copy_name(c->driver, sizeof c->driver, config_.driver);
      copy_name(c->card, sizeof c->card, config_.card);
      copy_name(c->bus_info, sizeof c->bus_info, "platform:sim-000");
      c->version = (6u << 16) | (1u << 8);
      c->device_caps = config_.device_caps;
      c->capabilities = config_.device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      v4l2_fmtdesc* d = static_cast<v4l2_fmtdesc*>(arg);
      const uint32_t listed =
          static_cast<uint32_t>(config_.num_formats) + (config_.enum_extra != 0 ? 1u : 0u);
      if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE ||
          (config_.device_caps & V4L2_CAP_VIDEO_CAPTURE) == 0 || d->index >= listed) {
        return fail(EINVAL);
      }
      const uint32_t index = d->index;
      std::memset(d, 0, sizeof *d);
      d->index = index;
      d->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      d->pixelformat = index < static_cast<uint32_t>(config_.num_formats)
                           ? config_.formats[index].fourcc
                           : config_.enum_extra;
      if (d->pixelformat == V4L2_PIX_FMT_MJPEG || d->pixelformat == V4L2_PIX_FMT_JPEG) {
        d->flags = V4L2_FMT_FLAG_COMPRESSED;
      }
      copy_name(d->description, sizeof d->description, "simulated");
      return 0;
    }
    case VIDIOC_G_FMT: {
      v4l2_format* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || config_.num_formats == 0) return fail(EINVAL);
      f->fmt.pix.pixelformat = fourcc_;
      f->fmt.pix.width = width_;
      f->fmt.pix.height = height_;
      apply_format(f, false);
      return 0;
    }
    case VIDIOC_TRY_FMT:
    case VIDIOC_S_FMT: {
      v4l2_format* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || config_.num_formats == 0) return fail(EINVAL);
      if (config_.legacy_einval && find_format(f->fmt.pix.pixelformat) == nullptr) {
        return fail(EINVAL);
      }
      const bool set = request == VIDIOC_S_FMT;
      if (set && (other_owner || num_bufs_ > 0)) return fail(EBUSY);  // vb2_is_busy()
      apply_format(f, set);
      return 0;
    }
    case VIDIOC_REQBUFS: {
      ++stats_.reqbufs;
      v4l2_requestbuffers* r = static_cast<v4l2_requestbuffers*>(arg);
      if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      if (r->memory != V4L2_MEMORY_MMAP || config_.reject_mmap_io) return fail(EINVAL);
      if (other_owner) return fail(EBUSY);
      if (streaming_) return fail(EBUSY);
      for (uint32_t i = 0; i < num_bufs_; ++i) {
        if (bufs_[i].mapped > 0) return fail(EBUSY);  // "memory in use, cannot free"
      }
      for (uint32_t i = 0; i < num_bufs_; ++i) {
        bufs_[i] = Buf();
        --stats_.allocated;
      }
      num_bufs_ = 0;
      qlen_ = dlen_ = 0;
      if (r->count == 0) {
        owner_ = -1;
        return 0;
      }
      uint32_t n = r->count;
      if (n < config_.min_buffers) n = config_.min_buffers;
      if (n > config_.max_buffers) n = config_.max_buffers;
      if (n > static_cast<uint32_t>(kSimMaxBuffers)) n = kSimMaxBuffers;
      const size_t len = (static_cast<size_t>(sizeimage_) + 4095) / 4096 * 4096;
      for (uint32_t i = 0; i < n; ++i) {
        bufs_[i].mem = synthetic::HeapArray<uint8_t>(len);
        ++stats_.allocated;
      }
      num_bufs_ = n;
      r->count = n;
      owner_ = fd;
      return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
    case VIDIOC_DQBUF: {
      v4l2_buffer* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP) {
        return fail(EINVAL);
      }
      if (other_owner) return fail(EBUSY);
      if (request == VIDIOC_DQBUF) {
        ++stats_.dqbufs;
        if (!streaming_) return fail(EINVAL);
        if (dlen_ == 0) {
          ++stats_.eagain;
          return fail(fds_[fd - kFdBase].nonblock ? EAGAIN : EINVAL);  // blocking: never here
        }
        const uint32_t i = done_[dhead_];
        dhead_ = (dhead_ + 1) % kSimMaxBuffers;
        --dlen_;
        ++dequeued_;
        bufs_[i].done = false;
        b->index = i;
      } else if (b->index >= num_bufs_) {
        return fail(EINVAL);
      }
      Buf& buf = bufs_[b->index];
      if (request == VIDIOC_QBUF) {
        ++stats_.qbufs;
        if (buf.queued || buf.done) return fail(EINVAL);
        buf.queued = true;
        queue_[(qhead_ + qlen_) % kSimMaxBuffers] = b->index;
        ++qlen_;
      }
      if (request == VIDIOC_QUERYBUF) ++stats_.querybufs;
      b->length = static_cast<uint32_t>(buf.mem.size());
      b->m.offset = b->index << kCookieShift;
      b->bytesused = request == VIDIOC_DQBUF ? buf.bytesused : 0;
      b->sequence = buf.sequence;
      b->timestamp.tv_sec = static_cast<time_t>(buf.timestamp_us / 1000000);
      b->timestamp.tv_usec = static_cast<suseconds_t>(buf.timestamp_us % 1000000);
      b->field = V4L2_FIELD_NONE;
      b->flags =
          (request == VIDIOC_DQBUF ? buf.flags
                                   : static_cast<uint32_t>(V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)) |
          (buf.mapped ? V4L2_BUF_FLAG_MAPPED : 0u) | (buf.queued ? V4L2_BUF_FLAG_QUEUED : 0u) |
          (buf.done ? V4L2_BUF_FLAG_DONE : 0u);
      return 0;
    }
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      if (other_owner) return fail(EBUSY);
      if (request == VIDIOC_STREAMON) {
        if (num_bufs_ == 0) return fail(EINVAL);
        streaming_ = true;
        return 0;
      }
      // STREAMOFF: every buffer returns to the dequeued state.
      streaming_ = false;
      for (uint32_t i = 0; i < num_bufs_; ++i) bufs_[i].queued = bufs_[i].done = false;
      qlen_ = dlen_ = 0;
      return 0;
    }
    default:
      return fail(ENOTTY);
  }
}

}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam
