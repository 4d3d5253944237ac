#include "ports/opencv/opencv_adapter.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <limits>

namespace deeptam {
namespace opencv {
namespace {

Status fail(Status s, char* why, size_t why_bytes, const char* fmt, ...) {
  if (why != nullptr && why_bytes > 0) {
    va_list args;
    va_start(args, fmt);
    std::vsnprintf(why, why_bytes, fmt, args);
    va_end(args);
  }
  return s;
}

const char* type_name(int type) {
  switch (type) {
    case CV_8UC1:
      return "CV_8UC1";
    case CV_8UC3:
      return "CV_8UC3";
    case CV_8UC4:
      return "CV_8UC4";
    case CV_16UC1:
      return "CV_16UC1";
    case CV_16SC1:
      return "CV_16SC1";
    case CV_32FC1:
      return "CV_32FC1";
    case CV_32FC3:
      return "CV_32FC3";
    case CV_64FC1:
      return "CV_64FC1";
    default:
      return "an OpenCV type";
  }
}

// Empty, not 2-D or too large for int32 sizes: the checks every entry point shares.
Status check_shape(const cv::Mat& m, char* why, size_t why_bytes) {
  if (m.empty() || m.data == nullptr)
    return fail(Status::kInvalidArgument, why, why_bytes, "empty cv::Mat");
  if (m.dims != 2) {
    return fail(Status::kInvalidArgument, why, why_bytes, "cv::Mat has %d dimensions, expected 2",
                m.dims);
  }
  return Status::kOk;
}

size_t pixels(const cv::Mat& m) {
  return static_cast<size_t>(m.rows) * static_cast<size_t>(m.cols);
}

bool overlaps(const void* a, size_t a_bytes, const cv::Mat& m) {
  const uint8_t* p = static_cast<const uint8_t*>(a);
  const uint8_t* begin = m.datastart;
  const uint8_t* end = m.dataend;
  return p < end && begin < p + a_bytes;
}

}  // namespace

Status image_view(const cv::Mat& m, ChannelOrder order, geometry::ImageRef* out, char* why,
                  size_t why_bytes) {
  if (out == nullptr) return fail(Status::kInvalidArgument, why, why_bytes, "null ImageRef");
  DEEPTAM_RETURN_IF_ERROR(check_shape(m, why, why_bytes));
  if (m.type() != CV_8UC3) {
    return fail(Status::kUnsupported, why, why_bytes, "image type %s, expected CV_8UC3",
                type_name(m.type()));
  }
  if (order != ChannelOrder::kRgb) {
    return fail(Status::kUnsupported, why, why_bytes,
                "BGR image: deeptam images are RGB, convert with copy_rgb()");
  }
  if (!m.isContinuous()) {
    return fail(
        Status::kInvalidArgument, why, why_bytes,
        "image rows are not contiguous (row step %zu bytes for %d columns, a ROI?): use copy_rgb()",
        m.step[0], m.cols);
  }
  out->data = m.data;
  out->format = geometry::ImageFormat::kRgbU8Hwc;
  out->width = m.cols;
  out->height = m.rows;
  return Status::kOk;
}

Status copy_rgb(const cv::Mat& m, ChannelOrder order, uint8_t* rgb, size_t capacity,
                geometry::ImageRef* out, char* why, size_t why_bytes) {
  if (out == nullptr || rgb == nullptr) {
    return fail(Status::kInvalidArgument, why, why_bytes, "null output buffer or ImageRef");
  }
  DEEPTAM_RETURN_IF_ERROR(check_shape(m, why, why_bytes));
  if (m.type() != CV_8UC3) {
    return fail(Status::kUnsupported, why, why_bytes, "image type %s, expected CV_8UC3",
                type_name(m.type()));
  }
  const size_t row_bytes = static_cast<size_t>(m.cols) * 3;
  const size_t need = row_bytes * static_cast<size_t>(m.rows);
  if (capacity < need) {
    return fail(Status::kInvalidArgument, why, why_bytes, "rgb buffer holds %zu bytes, need %zu",
                capacity, need);
  }
  if (overlaps(rgb, need, m)) {
    return fail(Status::kInvalidArgument, why, why_bytes, "rgb buffer overlaps the cv::Mat");
  }
  for (int y = 0; y < m.rows; ++y) {
    const uint8_t* s = m.ptr<uint8_t>(y);
    uint8_t* d = rgb + static_cast<size_t>(y) * row_bytes;
    if (order == ChannelOrder::kRgb) {
      std::memcpy(d, s, row_bytes);
    } else {
      for (size_t x = 0; x < row_bytes; x += 3) {
        d[x] = s[x + 2];
        d[x + 1] = s[x + 1];
        d[x + 2] = s[x];
      }
    }
  }
  out->data = rgb;
  out->format = geometry::ImageFormat::kRgbU8Hwc;
  out->width = m.cols;
  out->height = m.rows;
  return Status::kOk;
}

Status depth_view(const cv::Mat& m, DepthRef* out, char* why, size_t why_bytes) {
  if (out == nullptr) return fail(Status::kInvalidArgument, why, why_bytes, "null DepthRef");
  DEEPTAM_RETURN_IF_ERROR(check_shape(m, why, why_bytes));
  DepthFormat format;
  if (m.type() == CV_16UC1) {
    format = DepthFormat::kU16;
  } else if (m.type() == CV_32FC1) {
    format = DepthFormat::kF32Metres;
  } else {
    return fail(Status::kUnsupported, why, why_bytes,
                "depth type %s, expected CV_16UC1 (raw) or CV_32FC1 (metres)", type_name(m.type()));
  }
  if (!m.isContinuous()) {
    return fail(Status::kInvalidArgument, why, why_bytes,
                "depth rows are not contiguous (row step %zu bytes for %d columns, a ROI?): use "
                "copy_depth_m()",
                m.step[0], m.cols);
  }
  out->data = m.data;
  out->format = format;
  out->width = m.cols;
  out->height = m.rows;
  return Status::kOk;
}

Status copy_depth_m(const cv::Mat& m, double depth_factor, float* depth_m, size_t capacity,
                    char* why, size_t why_bytes) {
  if (depth_m == nullptr)
    return fail(Status::kInvalidArgument, why, why_bytes, "null depth buffer");
  DEEPTAM_RETURN_IF_ERROR(check_shape(m, why, why_bytes));
  if (m.type() != CV_16UC1 && m.type() != CV_32FC1) {
    return fail(Status::kUnsupported, why, why_bytes,
                "depth type %s, expected CV_16UC1 (raw) or CV_32FC1 (metres)", type_name(m.type()));
  }
  if (capacity < pixels(m)) {
    return fail(Status::kInvalidArgument, why, why_bytes, "depth buffer holds %zu floats, need %zu",
                capacity, pixels(m));
  }
  if (overlaps(depth_m, pixels(m) * sizeof(float), m)) {
    return fail(Status::kInvalidArgument, why, why_bytes, "depth buffer overlaps the cv::Mat");
  }
  const size_t w = static_cast<size_t>(m.cols);
  if (m.type() == CV_32FC1) {
    for (int y = 0; y < m.rows; ++y)
      std::memcpy(depth_m + static_cast<size_t>(y) * w, m.ptr<float>(y), w * sizeof(float));
    return Status::kOk;
  }
  if (!(depth_factor > 0) ||
      depth_factor > static_cast<double>(std::numeric_limits<float>::max())) {
    return fail(Status::kInvalidArgument, why, why_bytes, "depth factor %g, expected > 0",
                depth_factor);
  }
  // Same arithmetic as the dataset reader: metres = float(value / factor).
  for (int y = 0; y < m.rows; ++y) {
    const uint16_t* s = m.ptr<uint16_t>(y);
    float* d = depth_m + static_cast<size_t>(y) * w;
    for (size_t x = 0; x < w; ++x) {
      d[x] = (s[x] == 0 || s[x] == 65535) ? 0.0f : static_cast<float>(s[x] / depth_factor);
    }
  }
  return Status::kOk;
}

}  // namespace opencv
}  // namespace deeptam
