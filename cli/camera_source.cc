#include "cli/camera_source.h"

#include "host/dataset/calibration_io.h"
#if DEEPTAM_HAVE_V4L2
#include "ports/capture/v4l2/v4l2_source.h"
#endif
#if DEEPTAM_HAVE_LIBCAMERA
#include "ports/capture/libcamera/libcamera_source.h"
#endif

namespace deeptam {
namespace cli {
namespace {

// Skips frames before `first` and ends the stream after `last` (Frame::index renumbered from
// `first`, as a recorded range would be).
class RangeSource final : public capture::FrameSource {
 public:
  RangeSource(std::unique_ptr<capture::FrameSource> inner, int64_t first, int64_t last)
      : inner_(std::move(inner)), first_(first), last_(last) {
    info_ = inner_->info();
    info_.first_index = first;
    if (last >= 0) info_.frame_count = last - first + 1;
  }
  const capture::SourceInfo& info() const override { return info_; }
  Status next(capture::Frame* f) override {
    for (;;) {
      if (last_ >= 0 && count_ > last_) {
        f->end_of_stream = true;
        return Status::kOk;
      }
      DEEPTAM_RETURN_IF_ERROR(inner_->next(f));
      if (f->end_of_stream) return Status::kOk;
      f->index = count_++;
      if (f->index >= first_) return Status::kOk;
    }
  }
  Status rewind() override { return inner_->rewind(); }
  const char* last_error() const override { return inner_->last_error(); }

 private:
  std::unique_ptr<capture::FrameSource> inner_;
  capture::SourceInfo info_;
  int64_t first_, last_, count_ = 0;
};

// A camera source S opened with `options` into *src; kDeviceError with its message.
template <typename S, typename Options>
Status open_source(const Options& options, std::unique_ptr<capture::FrameSource>* src,
                   std::string* error) {
  auto s = std::make_unique<S>();
  if (s->open(options) != Status::kOk) {
    *error = s->last_error();
    return Status::kDeviceError;
  }
  *src = std::move(s);
  return Status::kOk;
}

}  // namespace

bool parse_camera_spec(const std::string& text, CameraSpec* out, std::string* error) {
  if (text.rfind("v4l2:", 0) == 0 && text.size() > 5) {
    out->kind = CameraSpec::Kind::kV4l2;
    out->device = text.substr(5);
    return true;
  }
  if (text == "libcamera" || text.rfind("libcamera:", 0) == 0) {
    out->kind = CameraSpec::Kind::kLibcamera;
    out->device = text.size() > 10 ? text.substr(10) : "";
    return true;
  }
  *error = "unknown camera '" + text + "' (v4l2:/dev/videoN, libcamera or libcamera:ID)";
  return false;
}

Status open_camera_source(const std::string& spec_text, const std::string& intrinsics_file,
                          int64_t first, int64_t last, std::unique_ptr<capture::FrameSource>* out,
                          std::string* error) {
  CameraSpec spec;
  if (!parse_camera_spec(spec_text, &spec, error)) return Status::kInvalidArgument;
  if (intrinsics_file.empty()) {
    *error = "--camera needs --intrinsics CALIB (fx fy cx cy width height [k1 k2 p1 p2 k3])";
    return Status::kInvalidArgument;
  }
  capture::Calibration calib;
  // The reader wants a positive depth factor; a colour camera has no depth.
  DEEPTAM_RETURN_IF_ERROR(dataset::read_intrinsics_file(intrinsics_file, 1.0, &calib, error));
  calib.depth_factor = 0;
  std::unique_ptr<capture::FrameSource> src;
  if (spec.kind == CameraSpec::Kind::kV4l2) {
#if DEEPTAM_HAVE_V4L2
    capture::v4l2::V4l2Options o;
    o.device = spec.device.c_str();
    o.calibration = calib;
    DEEPTAM_RETURN_IF_ERROR(open_source<capture::v4l2::V4l2Source>(o, &src, error));
#else
    *error = "this build has no V4L2 source (DEEPTAM_WITH_V4L2)";
    return Status::kUnsupported;
#endif
  } else {
#if DEEPTAM_HAVE_LIBCAMERA
    capture::libcam::LibcameraOptions o;
    o.camera_id = spec.device.c_str();
    o.calibration = calib;
    DEEPTAM_RETURN_IF_ERROR(open_source<capture::libcam::LibcameraSource>(o, &src, error));
#else
    *error = "this build has no libcamera source (install libcamera-dev, DEEPTAM_WITH_LIBCAMERA)";
    return Status::kUnsupported;
#endif
  }
  if (first > 0 || last >= 0) {
    *out = std::make_unique<RangeSource>(std::move(src), first, last);
  } else {
    *out = std::move(src);
  }
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
