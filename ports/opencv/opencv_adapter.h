// cv::Mat as deeptam inputs (docs/opencv.md): zero-copy views where the layouts agree, and
// conversions into caller buffers where they do not. Needs OpenCV core only (no imgproc). No
// allocation, no OpenCV call that can throw: only the Mat header (type, size, step, data) is read.
//   CV_8UC3 RGB, continuous        -> geometry::ImageRef (kRgbU8Hwc), a view of m.data
//   CV_8UC3 BGR (OpenCV's default) -> copy_rgb(): channel swap into a caller buffer
//   CV_8UC3 with row padding (ROI) -> copy_rgb(): row-by-row copy
//   CV_16UC1 depth (mm, factor)    -> DepthRef (kU16), a view: geometry::resample_depth_u16()
//   CV_32FC1 depth (metres)        -> DepthRef (kF32Metres), a view: geometry::resample_depth()
//   either depth, any step         -> copy_depth_m(): metres into a caller buffer
#ifndef DEEPTAM_PORTS_OPENCV_OPENCV_ADAPTER_H_
#define DEEPTAM_PORTS_OPENCV_OPENCV_ADAPTER_H_

#include <cstddef>
#include <cstdint>
#include <opencv2/core/mat.hpp>

#include "deeptam/geometry/tracking_input.h"
#include "deeptam/status.h"

namespace deeptam {
namespace opencv {

/// Channel order of a CV_8UC3 image. OpenCV's imread / VideoCapture deliver kBgr.
enum class ChannelOrder : uint8_t { kRgb, kBgr };

enum class DepthFormat : uint8_t {
  kU16,        ///< raw u16, metres = value / depth_factor; 0 invalid
  kF32Metres,  ///< float metres; invalid <= 0 or non-finite
};

/// A non-owning depth map.
struct DepthRef {
  const void* data = nullptr;
  DepthFormat format = DepthFormat::kF32Metres;
  int32_t width = 0, height = 0;
};

/// Zero-copy view of a continuous CV_8UC3 RGB image. kUnsupported: another type (or order kBgr:
/// use copy_rgb()); kInvalidArgument: empty, not 2-D, not continuous (use copy_rgb()), null out.
/// `why` (optional, why_bytes long) receives the reason.
Status image_view(const cv::Mat& m, ChannelOrder order, geometry::ImageRef* out,
                  char* why = nullptr, size_t why_bytes = 0);

/// Copies a CV_8UC3 image of any row step into rgb (W·H·3 bytes, R,G,B interleaved), swapping
/// B and R for kBgr, and points *out at rgb. kUnsupported: another type; kInvalidArgument: empty,
/// not 2-D, null pointers, capacity < W·H·3, rgb overlapping m.
Status copy_rgb(const cv::Mat& m, ChannelOrder order, uint8_t* rgb, size_t capacity,
                geometry::ImageRef* out, char* why = nullptr, size_t why_bytes = 0);

/// Zero-copy view of a continuous CV_16UC1 or CV_32FC1 depth map. Errors as image_view().
Status depth_view(const cv::Mat& m, DepthRef* out, char* why = nullptr, size_t why_bytes = 0);

/// Writes metres into depth_m (W·H floats) from CV_16UC1 (value / depth_factor; 0 and 65535,
/// the 7-Scenes / Kinect "no depth" marker, become 0 as in the dataset reader) or CV_32FC1
/// (copied; depth_factor ignored), any row step. kInvalidArgument: depth_factor <= 0 for u16,
/// capacity < W·H, null pointers; kUnsupported: another type.
Status copy_depth_m(const cv::Mat& m, double depth_factor, float* depth_m, size_t capacity,
                    char* why = nullptr, size_t why_bytes = 0);

}  // namespace opencv
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_OPENCV_OPENCV_ADAPTER_H_
