// Camera pixel formats -> interleaved RGB u8: the pure conversion step of the V4L2 and libcamera
// frame sources, a function of (layout, bytes) only, so it can be tested against a naive
// reference and fuzzed (every read is bounds-checked against `bytes` before the first pixel).
//
// YUV -> RGB uses 16-bit fixed-point coefficients derived from the matrix's Kr/Kb (BT.601 or
// BT.709, limited "studio" range 16..235/240 or full range), rounded to nearest: within 1 of the
// exact real-valued formula. Chroma is taken from the co-sited sample (no interpolation).
#ifndef DEEPTAM_PORTS_CAPTURE_V4L2_PIXEL_CONVERT_H_
#define DEEPTAM_PORTS_CAPTURE_V4L2_PIXEL_CONVERT_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/status.h"

namespace deeptam {
namespace capture {

/// Pixel formats the camera sources convert. Names follow V4L2 (V4L2_PIX_FMT_*).
enum class PixelFormat : uint8_t {
  kYuyv,   ///< packed 4:2:2, Y0 U Y1 V (V4L2 'YUYV', libcamera YUYV)
  kUyvy,   ///< packed 4:2:2, U Y0 V Y1 (V4L2 'UYVY')
  kNv12,   ///< Y plane, then interleaved U V plane at half resolution (V4L2 'NV12')
  kRgb24,  ///< R G B bytes (V4L2 'RGB3'; libcamera BGR888)
  kBgr24,  ///< B G R bytes (V4L2 'BGR3'; libcamera RGB888)
  kGrey,   ///< 8-bit luma (V4L2 'GREY', libcamera R8)
  kMjpeg,  ///< one JPEG image per frame (V4L2 'MJPG' / 'JPEG'); needs libjpeg
};

/// YCbCr -> RGB matrix and range (V4L2 ycbcr_enc + quantization).
enum class YuvMatrix : uint8_t { kBt601Limited, kBt601Full, kBt709Limited, kBt709Full };

/// "YUYV", "UYVY", "NV12", "RGB24", "BGR24", "GREY", "MJPEG".
const char* pixel_format_name(PixelFormat f);

/// Whether this build converts `f` (MJPEG only when libjpeg was found).
bool pixel_format_supported(PixelFormat f);

/// One frame's memory layout. `stride` is the bytes per line of the first plane; NV12's chroma
/// plane has the same stride and starts at stride * height (V4L2 single-planar NV12).
struct PixelLayout {
  PixelFormat format = PixelFormat::kYuyv;
  int32_t width = 0, height = 0;  ///< pixels, > 0
  size_t stride = 0;              ///< bytes per line (0 for MJPEG)
  YuvMatrix matrix = YuvMatrix::kBt601Limited;
};

/// Smallest stride of a line for `format` at `width` (YUYV: 2 * ceil(width/2) * 2 bytes).
/// 0 for MJPEG.
size_t min_stride(PixelFormat format, int32_t width);

/// Bytes a frame of `layout` occupies (0 for MJPEG: variable). 0 as well for an invalid layout.
size_t frame_bytes(const PixelLayout& layout);

/// Converts one frame (`bytes` bytes at `data`) into RGB (width * 3 bytes per pixel row, rows
/// `rgb_stride` bytes apart). kInvalidArgument: null pointers, non-positive size, stride below
/// min_stride(), rgb_stride < width * 3, or `bytes` < frame_bytes(); for MJPEG also a corrupt
/// stream or one whose size differs from the layout's. kUnsupported: MJPEG without libjpeg.
/// Raw formats allocate nothing; MJPEG decoding allocates inside libjpeg (freed before return).
Status convert_to_rgb(const PixelLayout& layout, const uint8_t* data, size_t bytes, uint8_t* rgb,
                      size_t rgb_stride);

/// NV12 with separate planes (libcamera hands each plane its own offset). Unchecked apart from
/// null pointers: the planes must hold height and ceil(height/2) lines of their strides.
Status convert_nv12_planes_to_rgb(const uint8_t* y, size_t y_stride, const uint8_t* uv,
                                  size_t uv_stride, int32_t width, int32_t height, YuvMatrix matrix,
                                  uint8_t* rgb, size_t rgb_stride);

/// One YCbCr sample -> RGB with the fixed-point arithmetic of convert_to_rgb() (the scalar
/// definition the converters follow, exposed for tests).
void yuv_to_rgb_pixel(YuvMatrix matrix, int y, int u, int v, uint8_t* rgb);

}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_V4L2_PIXEL_CONVERT_H_
