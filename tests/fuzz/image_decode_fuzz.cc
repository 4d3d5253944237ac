// libFuzzer target: the project's image decoders (host/io/image_io.h, over libpng
// and libjpeg-turbo) on arbitrary bytes must never crash, leak or read/write out of bounds, and
// must refuse images beyond the pixel limit before allocating them. Every input goes through
// decode_image_rgb8 (PNG or JPEG by signature) and decode_png_gray16 (the depth path).
// The limit is lowered to 512x512 pixels here so hostile headers cost little time per run.
// Built with DEEPTAM_BUILD_FUZZERS=ON (clang).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "host/io/image_io.h"

namespace {

constexpr int64_t kFuzzMaxPixels = 512 * 512;
volatile uint64_t g_sink;

template <typename T>
void check(deeptam::Status s, const deeptam::synthetic::HeapArray<T>& out, int w, int h,
           const char* why, size_t channels) {
  if (s != deeptam::Status::kOk) {
    if (s != deeptam::Status::kInvalidArgument || why == nullptr || why[0] == '\0') std::abort();
    return;
  }
  if (w < 1 || h < 1 || static_cast<int64_t>(w) * h > kFuzzMaxPixels) std::abort();
  if (out.size() != static_cast<size_t>(w) * static_cast<size_t>(h) * channels) std::abort();
  uint64_t acc = 0;
  acc += static_cast<uint64_t>(out.data()[0]) + static_cast<uint64_t>(out.data()[out.size() - 1]);
  g_sink = acc;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> copy(data, data + size);  // exactly `size` bytes: ASan sees overreads
  {
    deeptam::synthetic::HeapArray<uint8_t> rgb;
    int w = 0, h = 0;
    const char* why = nullptr;
    const deeptam::Status s = deeptam::synthetic::decode_image_rgb8(copy.data(), copy.size(), &rgb,
                                                                    &w, &h, &why, kFuzzMaxPixels);
    check(s, rgb, w, h, why, 3);
  }
  {
    deeptam::synthetic::HeapArray<uint16_t> depth;
    int w = 0, h = 0;
    const char* why = nullptr;
    const deeptam::Status s = deeptam::synthetic::decode_png_gray16(
        copy.data(), copy.size(), &depth, &w, &h, &why, kFuzzMaxPixels);
    check(s, depth, w, h, why, 1);
  }
  return 0;
}
