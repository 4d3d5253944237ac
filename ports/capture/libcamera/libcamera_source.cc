#include "ports/capture/libcamera/libcamera_source.h"

#include <sys/mman.h>

#include <chrono>
#include <condition_variable>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>

#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/logging.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>

#include "ports/capture/libcamera/libcamera_config.h"

namespace deeptam {
namespace capture {
namespace libcam {

namespace lc = libcamera;

namespace {

constexpr lc::PixelFormat kPreferred[] = {
    lc::formats::BGR888, lc::formats::RGB888, lc::formats::YUYV, lc::formats::NV12,
    lc::formats::UYVY,   lc::formats::R8,     lc::formats::MJPEG};

void format_to(char* dst, size_t cap, const char* fmt, va_list ap) {
  if (cap == 0) return;
  std::vsnprintf(dst, cap, fmt, ap);
}

void set_error(char* dst, size_t cap, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
void set_error(char* dst, size_t cap, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  format_to(dst, cap, fmt, ap);
  va_end(ap);
}

// logSetLevel() matches category names exactly (no wildcard): the ones start() and a
// zero-camera enumeration log through.
void quiet_logs() {
  for (const char* c : {"Camera", "CameraManager", "IPAManager", "IPAModule", "IPAProxy",
                        "DeviceEnumerator", "Pipeline", "MediaDevice", "V4L2"}) {
    lc::logSetLevel(c, "ERROR");
  }
}

}  // namespace

bool pixel_format_of_libcamera(const lc::PixelFormat& f, PixelFormat* out) {
  if (f.modifier() != 0) return false;
  if (f == lc::formats::BGR888) {
    *out = PixelFormat::kRgb24;  // DRM BGR888: R, G, B bytes in memory
  } else if (f == lc::formats::RGB888) {
    *out = PixelFormat::kBgr24;
  } else if (f == lc::formats::YUYV) {
    *out = PixelFormat::kYuyv;
  } else if (f == lc::formats::UYVY) {
    *out = PixelFormat::kUyvy;
  } else if (f == lc::formats::NV12) {
    *out = PixelFormat::kNv12;
  } else if (f == lc::formats::R8) {
    *out = PixelFormat::kGrey;
  } else if (f == lc::formats::MJPEG) {
    *out = PixelFormat::kMjpeg;
  } else {
    return false;
  }
  return pixel_format_supported(*out);
}

const lc::PixelFormat* preferred_libcamera_formats(int* count) {
  *count = static_cast<int>(sizeof kPreferred / sizeof kPreferred[0]);
  return kPreferred;
}

Status check_stream_config(const lc::StreamConfiguration& cfg,
                           lc::CameraConfiguration::Status status, const Calibration& calibration,
                           PixelLayout* layout, char* error, size_t error_size) {
  if (status == lc::CameraConfiguration::Invalid) {
    set_error(error, error_size, "configuration invalid (%s)", cfg.toString().c_str());
    return Status::kInvalidArgument;
  }
  PixelFormat pf;
  if (!pixel_format_of_libcamera(cfg.pixelFormat, &pf)) {
    set_error(error, error_size, "no convertible pixel format (the camera chose %s)",
              cfg.pixelFormat.toString().c_str());
    return Status::kUnsupported;
  }
  const int32_t w = static_cast<int32_t>(cfg.size.width), h = static_cast<int32_t>(cfg.size.height);
  if (w <= 0 || h <= 0 || w > 16384 || h > 16384) {
    set_error(error, error_size, "invalid size %dx%d", w, h);
    return Status::kInvalidArgument;
  }
  if (calibration.valid() && (calibration.width != w || calibration.height != h)) {
    set_error(error, error_size,
              "the camera configured %dx%d but the calibration is for %dx%d (calibrate at the "
              "configured size)",
              w, h, calibration.width, calibration.height);
    return Status::kInvalidArgument;
  }
  PixelLayout l;
  l.format = pf;
  l.width = w;
  l.height = h;
  const size_t min = min_stride(pf, w);
  l.stride = pf == PixelFormat::kMjpeg ? 0 : (cfg.stride != 0 ? cfg.stride : min);
  if (l.stride < min) {
    set_error(error, error_size, "stride %u below the minimum %zu for %s", cfg.stride, min,
              pixel_format_name(pf));
    return Status::kDeviceError;
  }
  if (pf != PixelFormat::kMjpeg && cfg.frameSize != 0 && cfg.frameSize < frame_bytes(l)) {
    set_error(error, error_size, "frameSize %u below the %zu bytes of a %s frame", cfg.frameSize,
              frame_bytes(l), pixel_format_name(pf));
    return Status::kDeviceError;
  }
  bool bt709 = false, full = false;
  if (cfg.colorSpace) {
    bt709 = cfg.colorSpace->ycbcrEncoding == lc::ColorSpace::YcbcrEncoding::Rec709;
    full = cfg.colorSpace->range == lc::ColorSpace::Range::Full;
  }
  l.matrix = bt709 ? (full ? YuvMatrix::kBt709Full : YuvMatrix::kBt709Limited)
                   : (full ? YuvMatrix::kBt601Full : YuvMatrix::kBt601Limited);
  *layout = l;
  return Status::kOk;
}

// ------------------------------------------------------------------ the source

struct LibcameraSource::Impl {
  struct Mapping {
    void* base = nullptr;
    size_t length = 0;
  };
  struct Slot {
    Mapping maps[3];
    int num_maps = 0;
    const uint8_t* plane[3] = {nullptr, nullptr, nullptr};
    size_t plane_length[3] = {0, 0, 0};
    int num_planes = 0;
  };

  std::unique_ptr<lc::CameraManager> manager;
  std::shared_ptr<lc::Camera> camera;
  std::unique_ptr<lc::CameraConfiguration> config;
  std::unique_ptr<lc::FrameBufferAllocator> allocator;
  lc::Stream* stream = nullptr;
  std::unique_ptr<lc::Request> requests[kMaxRequests];
  Slot slots[kMaxRequests];
  int num_requests = 0;
  bool acquired = false, started = false, connected = false;
  char id[128] = {0};
  int timeout_ms = 2000;

  std::mutex mutex;
  std::condition_variable ready;
  lc::Request* done[kMaxRequests] = {};
  int done_head = 0, done_count = 0;
  bool disconnected = false;
  int64_t last_sequence = -1;

  void on_completed(lc::Request* r) {  // libcamera's thread
    if (r->status() == lc::Request::RequestCancelled) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (done_count < kMaxRequests) {
        done[(done_head + done_count) % kMaxRequests] = r;
        ++done_count;
      }
    }
    ready.notify_one();
  }
  void on_disconnected() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      disconnected = true;
    }
    ready.notify_one();
  }
};

LibcameraSource::LibcameraSource() = default;
LibcameraSource::~LibcameraSource() { close(); }

int count_cameras() {
  quiet_logs();
  lc::CameraManager cm;
  if (cm.start() != 0) return -1;
  const int n = static_cast<int>(cm.cameras().size());
  cm.stop();
  return n;
}

#define LC_FAIL(status, ...)                                                                      \
  do {                                                                                            \
    int n_ = std::snprintf(error_, sizeof error_, "libcamera: ");                                 \
    if (impl_ && impl_->id[0] != '\0') {                                                          \
      n_ +=                                                                                       \
          std::snprintf(error_ + n_, sizeof error_ - static_cast<size_t>(n_), "%s: ", impl_->id); \
    }                                                                                             \
    std::snprintf(error_ + n_, sizeof error_ - static_cast<size_t>(n_), __VA_ARGS__);             \
    close();                                                                                      \
    return status;                                                                                \
  } while (0)

Status LibcameraSource::open(const LibcameraOptions& o) {
  close();
  error_[0] = '\0';
  delivered_ = dropped_ = 0;
  if (o.buffers < 2 || o.buffers > kMaxRequests || o.timeout_ms <= 0 || o.width < 0 ||
      o.height < 0) {
    LC_FAIL(Status::kInvalidArgument, "options out of range (buffers 2..%d, timeout_ms > 0)",
            kMaxRequests);
  }
  if (o.quiet) quiet_logs();
  impl_ = std::make_unique<Impl>();
  Impl& m = *impl_;
  m.timeout_ms = o.timeout_ms;
  m.manager = std::make_unique<lc::CameraManager>();
  if (m.manager->start() != 0) {
    m.manager.reset();
    LC_FAIL(Status::kDeviceError, "camera manager failed to start");
  }
  const std::vector<std::shared_ptr<lc::Camera>> cams = m.manager->cameras();
  if (cams.empty()) LC_FAIL(Status::kDeviceError, "no cameras found");
  if (o.camera_id == nullptr || o.camera_id[0] == '\0') {
    m.camera = cams.front();
  } else {
    m.camera = m.manager->get(o.camera_id);
    if (!m.camera) {
      std::string list;
      for (const auto& c : cams) list += (list.empty() ? "" : ", ") + c->id();
      LC_FAIL(Status::kDeviceError, "camera %s not found (available: %s)", o.camera_id,
              list.c_str());
    }
  }
  std::snprintf(m.id, sizeof m.id, "%s", m.camera->id().c_str());
  if (m.camera->acquire() != 0) LC_FAIL(Status::kDeviceError, "camera busy (acquire failed)");
  m.acquired = true;
  m.camera->disconnected.connect(&m, &Impl::on_disconnected);
  m.connected = true;

  m.config = m.camera->generateConfiguration({lc::StreamRole::VideoRecording});
  if (!m.config || m.config->size() != 1) {
    LC_FAIL(Status::kUnsupported, "no video stream configuration");
  }
  lc::StreamConfiguration& sc = m.config->at(0);
  // First preferred format the camera lists for the role; else keep its default.
  int npref = 0;
  const lc::PixelFormat* pref = preferred_libcamera_formats(&npref);
  const std::vector<lc::PixelFormat> offered = sc.formats().pixelformats();
  for (int i = 0; i < npref; ++i) {
    PixelFormat pf;
    if (!pixel_format_of_libcamera(pref[i], &pf)) continue;
    bool found = false;
    for (const lc::PixelFormat& f : offered) found = found || f == pref[i];
    if (found) {
      sc.pixelFormat = pref[i];
      break;
    }
  }
  int32_t w = o.width, h = o.height;
  if (w == 0 || h == 0) {
    w = o.calibration.width;
    h = o.calibration.height;
  }
  if (w > 0 && h > 0) sc.size = lc::Size(static_cast<unsigned>(w), static_cast<unsigned>(h));
  sc.bufferCount = static_cast<unsigned>(o.buffers);
  char why[200];
  const Status cs =
      check_stream_config(sc, m.config->validate(), o.calibration, &layout_, why, sizeof why);
  if (cs != Status::kOk) LC_FAIL(cs, "%s", why);
  if (m.camera->configure(m.config.get()) != 0) {
    LC_FAIL(Status::kDeviceError, "configure failed (%s)", sc.toString().c_str());
  }
  m.stream = sc.stream();
  m.allocator = std::make_unique<lc::FrameBufferAllocator>(m.camera);
  if (m.allocator->allocate(m.stream) < 0)
    LC_FAIL(Status::kDeviceError, "buffer allocation failed");
  const auto& buffers = m.allocator->buffers(m.stream);
  const int n = static_cast<int>(buffers.size() < static_cast<size_t>(kMaxRequests)
                                     ? buffers.size()
                                     : static_cast<size_t>(kMaxRequests));
  for (int i = 0; i < n; ++i) {
    lc::FrameBuffer* fb = buffers[static_cast<size_t>(i)].get();
    Impl::Slot& slot = m.slots[i];
    const auto& planes = fb->planes();
    if (planes.empty() || planes.size() > 3)
      LC_FAIL(Status::kUnsupported, "%zu planes", planes.size());
    slot.num_planes = static_cast<int>(planes.size());
    for (size_t p = 0; p < planes.size(); ++p) {
      // One mapping per distinct dmabuf, from offset 0 to the end of its last plane.
      const int fd = planes[p].fd.get();
      int mi = -1;
      for (size_t q = 0; q < p; ++q) {
        if (planes[q].fd.get() == fd) mi = static_cast<int>(q);
      }
      if (mi < 0) {
        size_t end = 0;
        for (const auto& pl : planes) {
          if (pl.fd.get() == fd && static_cast<size_t>(pl.offset) + pl.length > end) {
            end = static_cast<size_t>(pl.offset) + pl.length;
          }
        }
        void* base = ::mmap(nullptr, end, PROT_READ, MAP_SHARED, fd, 0);
        if (base == MAP_FAILED) LC_FAIL(Status::kDeviceError, "mmap of buffer %d failed", i);
        slot.maps[slot.num_maps].base = base;
        slot.maps[slot.num_maps].length = end;
        ++slot.num_maps;
        slot.plane[p] = static_cast<const uint8_t*>(base) + planes[p].offset;
      } else {
        slot.plane[p] = slot.plane[mi] - planes[static_cast<size_t>(mi)].offset + planes[p].offset;
      }
      slot.plane_length[p] = planes[p].length;
    }
    m.requests[i] = m.camera->createRequest(static_cast<uint64_t>(i));
    if (!m.requests[i] || m.requests[i]->addBuffer(m.stream, fb) != 0) {
      LC_FAIL(Status::kDeviceError, "request setup failed");
    }
    m.num_requests = i + 1;
  }
  if (m.num_requests < 2) LC_FAIL(Status::kDeviceError, "too few buffers (%d)", m.num_requests);
  m.camera->requestCompleted.connect(&m, &Impl::on_completed);
  if (m.camera->start() != 0) LC_FAIL(Status::kDeviceError, "start failed");
  m.started = true;
  for (int i = 0; i < m.num_requests; ++i) {
    if (m.camera->queueRequest(m.requests[i].get()) != 0) {
      LC_FAIL(Status::kDeviceError, "queueRequest failed");
    }
  }
  info_ = SourceInfo();
  info_.frame_count = -1;
  info_.calibration = o.calibration;
  if (!o.calibration.valid()) {
    info_.calibration.width = layout_.width;
    info_.calibration.height = layout_.height;
  }
  return Status::kOk;
}

void LibcameraSource::close() {
  if (!impl_) return;
  Impl& m = *impl_;
  if (m.started) m.camera->stop();  // completes the pending requests as cancelled
  m.started = false;
  if (m.camera && m.connected) {
    m.camera->requestCompleted.disconnect(&m);
    m.camera->disconnected.disconnect(&m);
  }
  for (int i = 0; i < kMaxRequests; ++i) {
    for (int k = 0; k < m.slots[i].num_maps; ++k)
      ::munmap(m.slots[i].maps[k].base, m.slots[i].maps[k].length);
    m.slots[i] = Impl::Slot();
    m.requests[i].reset();
  }
  if (m.allocator && m.stream != nullptr) m.allocator->free(m.stream);
  m.allocator.reset();
  m.config.reset();
  if (m.acquired) m.camera->release();
  m.camera.reset();
  if (m.manager) m.manager->stop();
  m.manager.reset();
  impl_.reset();
}

Status LibcameraSource::rewind() {
  std::snprintf(error_, sizeof error_, "libcamera: a live camera cannot rewind");
  return Status::kUnsupported;
}

Status LibcameraSource::next(Frame* frame) {
  if (frame == nullptr || !impl_ || !impl_->started) {
    std::snprintf(error_, sizeof error_, "libcamera: not open");
    return Status::kInvalidArgument;
  }
  Impl& m = *impl_;
  const Status bs = check_frame_buffers(info_, *frame);
  if (bs != Status::kOk) {
    std::snprintf(error_, sizeof error_,
                  "libcamera: %s: frame buffers: rgb needs %zu bytes, "
                  "64-byte aligned",
                  m.id, info_.rgb_bytes());
    return bs;
  }
  frame->end_of_stream = false;
  for (int drops = 0;;) {
    lc::Request* r = nullptr;
    {
      std::unique_lock<std::mutex> lock(m.mutex);
      const bool got = m.ready.wait_for(lock, std::chrono::milliseconds(m.timeout_ms),
                                        [&m] { return m.done_count > 0 || m.disconnected; });
      if (m.disconnected) {
        std::snprintf(error_, sizeof error_, "libcamera: %s: camera disconnected", m.id);
        return Status::kDeviceError;
      }
      if (!got) {
        std::snprintf(error_, sizeof error_, "libcamera: %s: no frame within %d ms", m.id,
                      m.timeout_ms);
        return Status::kTimeout;
      }
      r = m.done[m.done_head];
      m.done_head = (m.done_head + 1) % kMaxRequests;
      --m.done_count;
    }
    const int i = static_cast<int>(r->cookie());
    lc::FrameBuffer* fb = r->findBuffer(m.stream);
    Status cs = Status::kInvalidArgument;
    double t = 0;
    if (fb != nullptr && i >= 0 && i < m.num_requests) {
      const lc::FrameMetadata& md = fb->metadata();
      if (m.last_sequence >= 0 && static_cast<int64_t>(md.sequence) > m.last_sequence + 1) {
        dropped_ += static_cast<int64_t>(md.sequence) - m.last_sequence - 1;
      }
      m.last_sequence = md.sequence;
      t = static_cast<double>(md.timestamp) * 1e-9;
      const Impl::Slot& s = m.slots[i];
      if (md.status == lc::FrameMetadata::FrameSuccess) {
        const size_t used = md.planes().size() > 0 && md.planes()[0].bytesused > 0
                                ? md.planes()[0].bytesused
                                : s.plane_length[0];
        if (layout_.format == PixelFormat::kNv12 && s.num_planes >= 2) {
          cs = convert_nv12_planes_to_rgb(s.plane[0], layout_.stride, s.plane[1], layout_.stride,
                                          layout_.width, layout_.height, layout_.matrix, frame->rgb,
                                          static_cast<size_t>(layout_.width) * 3);
        } else {
          cs = convert_to_rgb(layout_, s.plane[0],
                              used < s.plane_length[0] ? used : s.plane_length[0], frame->rgb,
                              static_cast<size_t>(layout_.width) * 3);
        }
      }
    }
    r->reuse(lc::Request::ReuseBuffers);
    if (m.camera->queueRequest(r) != 0) {
      std::snprintf(error_, sizeof error_, "libcamera: %s: queueRequest failed", m.id);
      return Status::kDeviceError;
    }
    if (cs != Status::kOk) {
      ++dropped_;
      if (++drops > 30) {
        std::snprintf(error_, sizeof error_, "libcamera: %s: %d frames in a row dropped", m.id,
                      drops);
        return Status::kDeviceError;
      }
      continue;
    }
    frame->index = delivered_++;
    frame->timestamp = t;
    frame->width = layout_.width;
    frame->height = layout_.height;
    frame->has_depth = false;
    frame->has_pose = false;
    frame->calibration = info_.calibration;
    return Status::kOk;
  }
}

}  // namespace libcam
}  // namespace capture
}  // namespace deeptam
