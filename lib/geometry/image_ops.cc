// ReplaceNonfinite and the in-graph decimation of docs/design.md §2.5.
#include "deeptam/geometry/image_ops.h"

#include <cmath>

namespace deeptam {
namespace geometry {

void replace_nonfinite(const float* x, size_t n, float value, float* y) {
  for (size_t i = 0; i < n; ++i) y[i] = std::isfinite(x[i]) ? x[i] : value;
}

namespace {

// TF 1.4 resize_nearest_neighbor, align_corners = false: src = min(floor(i·scale), n−1) with
// scale = float(n) / float(n/2) (exactly 2 for even n, so src = 2i).
int32_t half_source(int32_t i, int32_t n) {
  // NOLINTNEXTLINE(bugprone-integer-division): TF's float(n / 2), reproduced exactly
  const float scale = static_cast<float>(n) / static_cast<float>(n / 2);
  const auto s = static_cast<int32_t>(std::floor(static_cast<float>(i) * scale));
  return s < n - 1 ? s : n - 1;
}

bool valid_steps(int32_t width, int32_t height, int32_t steps) {
  if (steps < 0 || steps > 16 || width < 1 || height < 1) return false;
  return (width >> steps) >= 1 && (height >> steps) >= 1;
}

int32_t size_after(int32_t n, int32_t steps) {
  for (int32_t s = 0; s < steps; ++s) n = decimated_size(n);
  return n;
}

}  // namespace

int32_t decimation_source_index(int32_t i, int32_t n, int32_t steps) {
  // Compose the per-step maps from the finest level down: index at level s reads level s−1.
  int32_t sizes[17];
  sizes[0] = n;
  for (int32_t s = 1; s <= steps; ++s) sizes[s] = decimated_size(sizes[s - 1]);
  for (int32_t s = steps; s >= 1; --s) i = half_source(i, sizes[s - 1]);
  return i;
}

Status decimate2(const float* in, int32_t channels, int32_t width, int32_t height, float* out) {
  return decimate(in, channels, width, height, 1, out);
}

Status decimate(const float* in, int32_t channels, int32_t width, int32_t height, int32_t steps,
                float* out) {
  if (in == nullptr || out == nullptr || channels < 1 || !valid_steps(width, height, steps)) {
    return Status::kInvalidArgument;
  }
  const int32_t ow = size_after(width, steps), oh = size_after(height, steps);
  const size_t in_plane = static_cast<size_t>(width) * static_cast<size_t>(height);
  const size_t out_plane = static_cast<size_t>(ow) * static_cast<size_t>(oh);
  for (int32_t c = 0; c < channels; ++c) {
    for (int32_t y = 0; y < oh; ++y) {
      const int32_t sy = decimation_source_index(y, height, steps);
      const float* row = in + static_cast<size_t>(c) * in_plane +
                         static_cast<size_t>(sy) * static_cast<size_t>(width);
      float* dst = out + static_cast<size_t>(c) * out_plane +
                   static_cast<size_t>(y) * static_cast<size_t>(ow);
      for (int32_t x = 0; x < ow; ++x) dst[x] = row[decimation_source_index(x, width, steps)];
    }
  }
  return Status::kOk;
}

Status decimate_rgb_u8(const uint8_t* rgb, int32_t width, int32_t height, int32_t steps,
                       float* out_chw) {
  if (rgb == nullptr || out_chw == nullptr || !valid_steps(width, height, steps)) {
    return Status::kInvalidArgument;
  }
  const int32_t ow = size_after(width, steps), oh = size_after(height, steps);
  const size_t out_plane = static_cast<size_t>(ow) * static_cast<size_t>(oh);
  for (int32_t y = 0; y < oh; ++y) {
    const int32_t sy = decimation_source_index(y, height, steps);
    for (int32_t x = 0; x < ow; ++x) {
      const int32_t sx = decimation_source_index(x, width, steps);
      const uint8_t* px =
          rgb +
          (static_cast<size_t>(sy) * static_cast<size_t>(width) + static_cast<size_t>(sx)) * 3;
      const size_t q = static_cast<size_t>(y) * static_cast<size_t>(ow) + static_cast<size_t>(x);
      for (int c = 0; c < 3; ++c)
        out_chw[static_cast<size_t>(c) * out_plane + q] = u8_to_unit(px[c]);
    }
  }
  return Status::kOk;
}

}  // namespace geometry
}  // namespace deeptam
