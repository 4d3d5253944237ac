// TransferKeyFrame2, DepthToFlow and the bilinear backward warp (docs/design.md §4.1-§4.3).
// float32, sequential, reference evaluation order; built with -ffp-contract=off so that the
// outputs equal the lmbspecialops CPU kernels bit for bit (shared/deeptam/fixtures).
#include "deeptam/geometry/render.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "lib/geometry/projection.h"

namespace deeptam {
namespace geometry {
namespace {

// What pass 1 computed for a source pixel, reused by pass 2 (the same projection and footprint:
// computing them once halves the projections, the values are the same bits).
struct SplatSource {
  int32_t i0, j0;  // i0 == kNoSplat: the pixel does not splat
  float a, b, z2;
};
constexpr int32_t kNoSplat = std::numeric_limits<int32_t>::min();

}  // namespace

size_t transfer_keyframe_projection_bytes(int32_t width, int32_t height) {
  if (width < 1 || height < 1) return 0;
  return static_cast<size_t>(width) * static_cast<size_t>(height) * sizeof(SplatSource);
}

size_t transfer_keyframe_sums_bytes(int32_t width, int32_t height, int32_t channels) {
  if (width < 1 || height < 1 || channels < 1) return 0;
  return static_cast<size_t>(width) * static_cast<size_t>(height) *
         (1 + static_cast<size_t>(channels)) * sizeof(float);
}

size_t transfer_keyframe_scratch_bytes(int32_t width, int32_t height, int32_t channels) {
  if (channels < 1) return 0;
  return transfer_keyframe_projection_bytes(width, height) +
         transfer_keyframe_sums_bytes(width, height, channels);
}

namespace {

// The scratch bytes a rendering needs: the projections unless it reads another's, the sums
// unless it has its own.
size_t scratch_needed(const TransferArgs& a) {
  return (a.projections != nullptr ? 0 : transfer_keyframe_projection_bytes(a.width, a.height)) +
         (a.sums != nullptr ? 0 : transfer_keyframe_sums_bytes(a.width, a.height, a.channels));
}

bool transfer_args_ok(const TransferArgs& a, int32_t row_begin, int32_t row_end) {
  return a.image != nullptr && a.depth != nullptr && a.image2 != nullptr && a.depth2 != nullptr &&
         a.channels >= 1 && a.width >= 1 && a.height >= 1 &&
         (a.scratch != nullptr || scratch_needed(a) == 0) && a.scratch_bytes >= scratch_needed(a) &&
         reinterpret_cast<uintptr_t>(a.scratch) % alignof(float) == 0 &&
         reinterpret_cast<uintptr_t>(a.sums) % alignof(float) == 0 && row_begin >= 0 &&
         row_begin <= row_end && row_end <= a.height;
}

size_t plane_of(const TransferArgs& a) {
  return static_cast<size_t>(a.width) * static_cast<size_t>(a.height);
}

// Scratch: the projections (one SplatSource per source pixel), then the splat sums, one block
// of 1 + C floats per target pixel (the weight sum, then the channels): the sums of one target
// share a cache line, and no two planes of sums sit a multiple of 4 KiB apart (the planar sums
// made every channel's load wait on the previous channel's store: 4K aliasing).
SplatSource* sources_of(const TransferArgs& a) { return static_cast<SplatSource*>(a.scratch); }
float* sums_of(const TransferArgs& a) {
  if (a.sums != nullptr) return a.sums;
  return reinterpret_cast<float*>(
      static_cast<uint8_t*>(a.scratch) +
      (a.projections != nullptr ? 0 : transfer_keyframe_projection_bytes(a.width, a.height)));
}

// "Nearest" is the largest inverse depth or the smallest metric depth (the z-buffer holds the
// output representation), so metric depth flips the comparisons.
bool keeps_max(const TransferOptions& o) { return o.pass_near == o.inverse_depth; }

// Phase 1 over the source rows [r0, r1), kChunk pixels at a time: first every pixel's projection
// and footprint without a branch (invalid pixels get harmless stand-in values and a cleared
// flag, so the compiler can vectorize the loop and its divisions), then the SplatSource records.
// Footprint: anchor (i0, j0) = the truncation toward zero of (u − 0.5, v − 0.5) (the reference's
// (int) cast), fractions clamped at 0; positions that cannot touch the image are rejected before
// the cast, which also keeps huge values from overflowing.
template <bool kInverse>
void project_rows(const TransferArgs& a, int32_t r0, int32_t r1) {
  constexpr int32_t kChunk = 64;
  const PinholeCamera cam = PinholeCamera::from_normalized(a.k, a.width, a.height);
  const float fw = static_cast<float>(a.width), fh = static_cast<float>(a.height);
  SplatSource* src_of = sources_of(a);
  alignas(16) int32_t i0s[kChunk], j0s[kChunk], oks[kChunk];
  alignas(16) float as[kChunk], bs[kChunk], z2s[kChunk];
  for (int32_t y = r0; y < r1; ++y) {
    const float* depth_row = a.depth + static_cast<size_t>(y) * static_cast<size_t>(a.width);
    for (int32_t x0 = 0; x0 < a.width; x0 += kChunk) {
      const int32_t n = std::min(kChunk, a.width - x0);
      for (int32_t j = 0; j < n; ++j) {
        float d;
        const bool ok_d = detail::metric_depth(depth_row[x0 + j], kInverse, &d);
        const detail::Projected p =
            detail::project_pixel(cam, x0 + j, y, ok_d ? d : 1.0f, a.R, a.t);
        const float um = p.u - 0.5f, vm = p.v - 0.5f;
        // the finiteness tests of p, then the footprint's in-image test (false for NaN)
        const bool ok = ok_d & detail::finite(p.u) & detail::finite(p.v) & detail::finite(p.z) &
                        (um > -2.0f) & (um < fw) & (vm > -2.0f) & (vm < fh);
        const float uc = ok ? um : 0.0f, vc = ok ? vm : 0.0f;  // no cast of a huge value
        const auto i0 = static_cast<int32_t>(uc), j0 = static_cast<int32_t>(vc);
        const float fa = uc - static_cast<float>(i0), fb = vc - static_cast<float>(j0);
        i0s[j] = i0;
        j0s[j] = j0;
        oks[j] = ok ? 1 : 0;
        as[j] = fa > 0.0f ? fa : 0.0f;
        bs[j] = fb > 0.0f ? fb : 0.0f;
        z2s[j] = kInverse ? 1.0f / (ok ? p.z : 1.0f) : p.z;
      }
      SplatSource* out =
          src_of + static_cast<size_t>(y) * static_cast<size_t>(a.width) + static_cast<size_t>(x0);
      for (int32_t j = 0; j < n; ++j) {
        out[j] = SplatSource{oks[j] != 0 ? i0s[j] : kNoSplat, j0s[j], as[j], bs[j], z2s[j]};
      }
    }
  }
}

}  // namespace

Status transfer_keyframe_project(const TransferArgs& a, int32_t row_begin, int32_t row_end) {
  if (!transfer_args_ok(a, row_begin, row_end) || a.projections != nullptr) {
    return Status::kInvalidArgument;
  }
  (a.options.inverse_depth ? project_rows<true> : project_rows<false>)(a, row_begin, row_end);
  return Status::kOk;
}

namespace {

// Phase 2 over the target rows [r0, r1). Templated on the z-buffer direction and the channel
// count (3, or 0 for any): the hot loops carry no per-tap branch on either.
template <int kChannels, bool kKeepMax>
void render_rows(const TransferArgs& a, const SplatSource* src_of, int32_t r0, int32_t r1) {
  const int32_t width = a.width;
  const int32_t channels = kChannels > 0 ? kChannels : a.channels;
  const size_t plane = plane_of(a), stride = 1 + static_cast<size_t>(channels);
  const float* image = a.image;
  const float tau = a.options.depth_visible_threshold;
  float* zbuf = a.depth2;
  float* sums = sums_of(a);  // per target pixel: the weight sum, then the channels
  const size_t q0 = static_cast<size_t>(r0) * static_cast<size_t>(width);
  const size_t q1 = static_cast<size_t>(r1) * static_cast<size_t>(width);
  const float init = kKeepMax ? 0.0f : std::numeric_limits<float>::infinity();
  for (size_t q = q0; q < q1; ++q) zbuf[q] = init;
  for (size_t i = q0 * stride; i < q1 * stride; ++i) sums[i] = 0.0f;
  // The taps n of a footprint that land in the rows [r0, r1) (r1 <= height).
  const auto in_rows = [&](const SplatSource& sp, int n, size_t* q) {
    const int qx = sp.i0 + (n & 1), qy = sp.j0 + (n >> 1);
    if (qx < 0 || qx >= width || qy < r0 || qy >= r1) return false;
    *q = static_cast<size_t>(qy) * static_cast<size_t>(width) + static_cast<size_t>(qx);
    return true;
  };
  // The footprint's taps in the rows [r0, r1) (all four, or the tested ones at the borders);
  // `sp` is a copy, so that the float stores of the passes cannot make its fields reload.
  const auto for_taps = [&](const SplatSource& sp, const auto& tap) {
    if (sp.i0 >= 0 && sp.i0 + 1 < width && sp.j0 >= r0 && sp.j0 + 1 < r1) {
      const size_t q =
          static_cast<size_t>(sp.j0) * static_cast<size_t>(width) + static_cast<size_t>(sp.i0);
      const size_t row = static_cast<size_t>(width);
      tap(0, q);
      tap(1, q + 1);
      tap(2, q + row);
      tap(3, q + row + 1);
      return;
    }
    for (int n = 0; n < 4; ++n) {
      size_t q;
      if (in_rows(sp, n, &q)) tap(n, q);
    }
  };
  // Pass 1: z-buffer over the full 2x2 footprint (a maximum or minimum: any order).
  for (size_t s = 0; s < plane; ++s) {
    const SplatSource sp = src_of[s];
    if (sp.i0 == kNoSplat || sp.j0 + 1 < r0 || sp.j0 >= r1) continue;
    for_taps(sp, [&](int, size_t q) {
      float& z = zbuf[q];
      if (kKeepMax ? sp.z2 > z : sp.z2 < z) z = sp.z2;
    });
  }
  // Pass 2: visibility-tested bilinear splatting, source raster order, footprint order.
  for (size_t s = 0; s < plane; ++s) {
    const SplatSource sp = src_of[s];
    if (sp.i0 == kNoSplat || sp.j0 + 1 < r0 || sp.j0 >= r1) continue;
    const float wts[4] = {(1.0f - sp.a) * (1.0f - sp.b), sp.a * (1.0f - sp.b), (1.0f - sp.a) * sp.b,
                          sp.a * sp.b};
    float copy[kChannels > 0 ? static_cast<size_t>(kChannels) : size_t{1}];
    for (int c = 0; c < kChannels; ++c) copy[c] = image[static_cast<size_t>(c) * plane + s];
    const float* colour = kChannels > 0 ? copy : image + s;
    for_taps(sp, [&](int n, size_t q) {
      const float old = zbuf[q];
      const bool visible = kKeepMax ? sp.z2 >= tau * old : tau * sp.z2 <= old;
      if (!visible) return;
      float* o = sums + q * stride;
      o[0] += wts[n];
      for (int32_t c = 0; c < channels; ++c) {
        o[1 + c] += wts[n] * (kChannels > 0 ? colour[c] : colour[static_cast<size_t>(c) * plane]);
      }
    });
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t q = q0; q < q1; ++q) {
    const float* o = sums + q * stride;
    for (int32_t c = 0; c < channels; ++c) {
      a.image2[static_cast<size_t>(c) * plane + q] = o[0] != 0.0f ? o[1 + c] / o[0] : nan;
    }
  }
}

const SplatSource* projections_of(const TransferArgs& a) {
  return a.projections != nullptr ? static_cast<const SplatSource*>(a.projections) : sources_of(a);
}

}  // namespace

Status transfer_keyframe_render(const TransferArgs& a, int32_t row_begin, int32_t row_end) {
  if (!transfer_args_ok(a, row_begin, row_end)) return Status::kInvalidArgument;
  const bool three = a.channels == 3;
  if (keeps_max(a.options)) {
    (three ? render_rows<3, true> : render_rows<0, true>)(a, projections_of(a), row_begin, row_end);
  } else {
    (three ? render_rows<3, false> : render_rows<0, false>)(a, projections_of(a), row_begin,
                                                            row_end);
  }
  return Status::kOk;
}

Status transfer_keyframe(const float* image, int32_t channels, const float* depth, int32_t width,
                         int32_t height, const NormalizedIntrinsics& k, const Eigen::Matrix3f& R,
                         const Eigen::Vector3f& t, const TransferOptions& options, float* image2,
                         float* depth2, void* scratch, size_t scratch_bytes) {
  TransferArgs a;
  a.image = image;
  a.channels = channels;
  a.depth = depth;
  a.width = width;
  a.height = height;
  a.k = k;
  a.R = R;
  a.t = t;
  a.options = options;
  a.image2 = image2;
  a.depth2 = depth2;
  a.scratch = scratch;
  a.scratch_bytes = scratch_bytes;
  DEEPTAM_RETURN_IF_ERROR(transfer_keyframe_project(a, 0, height));
  return transfer_keyframe_render(a, 0, height);
}

Status depth_to_flow(const float* depth, int32_t width, int32_t height,
                     const NormalizedIntrinsics& k, const Eigen::Matrix3f& R,
                     const Eigen::Vector3f& t, bool inverse_depth, bool normalize_flow,
                     float* flow) {
  if (depth == nullptr || flow == nullptr || width < 1 || height < 1) {
    return Status::kInvalidArgument;
  }
  const PinholeCamera cam = PinholeCamera::from_normalized(k, width, height);
  const size_t plane = static_cast<size_t>(width) * static_cast<size_t>(height);
  const auto sx = static_cast<float>(1.0 / width), sy = static_cast<float>(1.0 / height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int32_t y = 0; y < height; ++y) {
    for (int32_t x = 0; x < width; ++x) {
      const size_t q = static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x);
      float d;
      if (!detail::metric_depth(depth[q], inverse_depth, &d)) {
        flow[q] = nan;
        flow[plane + q] = nan;
        continue;
      }
      const detail::Projected p = detail::project_pixel(cam, x, y, d, R, t);
      float fx = p.u - (static_cast<float>(x) + 0.5f);
      float fy = p.v - (static_cast<float>(y) + 0.5f);
      if (normalize_flow) {
        fx *= sx;
        fy *= sy;
      }
      flow[q] = fx;
      flow[plane + q] = fy;
    }
  }
  return Status::kOk;
}

Status warp_bilinear(const float* in, int32_t channels, int32_t in_w, int32_t in_h,
                     const float* flow, int32_t out_w, int32_t out_h, float* out) {
  if (in == nullptr || flow == nullptr || out == nullptr || channels < 1 || in_w < 1 || in_h < 1 ||
      out_w < 1 || out_h < 1) {
    return Status::kInvalidArgument;
  }
  const size_t in_plane = static_cast<size_t>(in_w) * static_cast<size_t>(in_h);
  const size_t out_plane = static_cast<size_t>(out_w) * static_cast<size_t>(out_h);
  const auto W = static_cast<float>(in_w), H = static_cast<float>(in_h);
  for (int32_t y = 0; y < out_h; ++y) {
    for (int32_t x = 0; x < out_w; ++x) {
      const size_t q = static_cast<size_t>(y) * static_cast<size_t>(out_w) + static_cast<size_t>(x);
      const float sx = static_cast<float>(x) + flow[q];
      const float sy = static_cast<float>(y) + flow[out_plane + q];
      if (!(sx > -1.0f && sy > -1.0f && sx < W && sy < H)) {
        for (int32_t c = 0; c < channels; ++c) out[static_cast<size_t>(c) * out_plane + q] = 0.0f;
        continue;
      }
      const float ffx = std::floor(sx), ffy = std::floor(sy);
      const int fx = static_cast<int>(ffx), fy = static_cast<int>(ffy);
      const int cx = fx + 1, cy = fy + 1;
      const float dx = static_cast<float>(cx) - sx, dy = static_cast<float>(cy) - sy;
      const bool fx_in = fx >= 0, fy_in = fy >= 0, cx_in = cx <= in_w - 1, cy_in = cy <= in_h - 1;
      for (int32_t c = 0; c < channels; ++c) {
        const float* p = in + static_cast<size_t>(c) * in_plane;
        const auto at = [&](int i, int j) {
          return p[static_cast<size_t>(j) * static_cast<size_t>(in_w) + static_cast<size_t>(i)];
        };
        const float v_ff = fx_in && fy_in ? at(fx, fy) : 0.0f;
        const float v_cc = cx_in && cy_in ? at(cx, cy) : 0.0f;
        const float v_fc = fx_in && cy_in ? at(fx, cy) : 0.0f;
        const float v_cf = cx_in && fy_in ? at(cx, fy) : 0.0f;
        out[static_cast<size_t>(c) * out_plane + q] =
            dx * dy * v_ff + (1.0f - dx) * (1.0f - dy) * v_cc + dx * (1.0f - dy) * v_fc +
            (1.0f - dx) * dy * v_cf;
      }
    }
  }
  return Status::kOk;
}

}  // namespace geometry
}  // namespace deeptam
