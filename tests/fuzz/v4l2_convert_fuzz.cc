// libFuzzer target: the camera frame conversion (ports/capture/v4l2/pixel_convert.h) on arbitrary
// layouts and bytes. The first 6 input bytes choose the format, matrix, width and height (1..64)
// and extra stride; the rest is the frame. The RGB output is exactly width*3*height bytes on the
// heap, so any write outside it is caught. A conversion must succeed exactly when the layout is
// valid and the bytes cover frame_bytes() (MJPEG: when the stream decodes to that size).
// Built with DEEPTAM_BUILD_FUZZERS=ON (clang).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "ports/capture/v4l2/pixel_convert.h"

using deeptam::Status;
namespace capture = deeptam::capture;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 6) return 0;
  capture::PixelLayout l;
  l.format = static_cast<capture::PixelFormat>(data[0] % 7);
  l.matrix = static_cast<capture::YuvMatrix>(data[1] % 4);
  l.width = 1 + data[2] % 64;
  l.height = 1 + data[3] % 64;
  const size_t min = capture::min_stride(l.format, l.width);
  l.stride = data[4] == 255 ? min / 2 : min + data[4] % 8;  // sometimes too small
  const bool small_rgb = data[5] == 255;
  const std::vector<uint8_t> frame(data + 6, data + size);  // exactly the frame's bytes
  const size_t rgb_stride = static_cast<size_t>(l.width) * 3 - (small_rgb ? 1 : 0);
  std::vector<uint8_t> rgb(static_cast<size_t>(l.width) * 3 * static_cast<size_t>(l.height));
  const Status s = capture::convert_to_rgb(l, frame.data(), frame.size(), rgb.data(), rgb_stride);
  if (l.format != capture::PixelFormat::kMjpeg) {
    const size_t need = capture::frame_bytes(l);
    const bool valid = l.stride >= min && !small_rgb && need > 0 && frame.size() >= need;
    if ((s == Status::kOk) != valid) std::abort();
  } else if (s == Status::kOk && small_rgb) {
    std::abort();
  }
  return 0;
}
