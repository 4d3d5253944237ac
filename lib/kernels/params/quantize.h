// What the vector quantize kernels (float32 -> s8, quantize_s8_reference.cc) share: the runs of
// contiguous elements of a tile, and the per-lane parameter tables. ISA-neutral.
//
// Runs: with dense pixels (pixel_stride == C on both sides) the rows of a tile are one run of
// rows·W·C elements; otherwise each pixel is a run of C. A run starts at channel 0.
// Tables: the channel of element e of a run is e mod P (P = C per channel, 1 per tensor), so a
// vector of L lanes starting at channel k needs the parameters of channels k, k+1, ... mod P;
// the workspace holds them for every k in [0, P): scale[k·L + j], zero_point[k·L + j].
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_QUANTIZE_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_QUANTIZE_H_

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {

/// The period P of the output's parameters along a run.
static inline int32_t quantize_period(const TensorView& y) { return y.quant.count > 1 ? y.c : 1; }

/// Workspace bytes of the tables for `lanes` lanes.
static inline size_t quantize_tables_bytes(const KernelCall& call, int32_t lanes) {
  if (call.outputs == nullptr || call.num_outputs < 1) return 0;
  return static_cast<size_t>(quantize_period(call.outputs[0])) * static_cast<size_t>(lanes) *
         (sizeof(float) + sizeof(int32_t));
}

/// Fills the tables in the workspace; returns the scales (the zero points follow them).
static inline float* quantize_fill_tables(const KernelCall& call, int32_t lanes) {
  const TensorView& y = call.outputs[0];
  const int32_t p = quantize_period(y);
  auto* scale = static_cast<float*>(call.workspace);
  auto* zp = reinterpret_cast<int32_t*>(scale + static_cast<ptrdiff_t>(p) * lanes);
  for (int32_t k = 0; k < p; ++k) {
    for (int32_t j = 0; j < lanes; ++j) {
      const int32_t c = (k + j) % p;
      scale[k * lanes + j] = quant_scale(y.quant, c);
      zp[k * lanes + j] = quant_zero_point(y.quant, c);
    }
  }
  return scale;
}

/// Calls run(x, y, n) for every run of the call's tile (float32 input, s8 output).
template <typename Run>
inline void quantize_for_each_run(const KernelCall& call, Run run) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const bool dense = x.pixel_stride == x.c && y.pixel_stride == y.c;
  for (int32_t b = 0; b < y.n; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, y.h, &y0, &y1)) continue;
    if (dense) {
      run(x.pixel<const float>(b, y0, 0), y.pixel<int8_t>(b, y0, 0), int64_t{y1 - y0} * y.w * y.c);
      continue;
    }
    for (int32_t iy = y0; iy < y1; ++iy) {
      for (int32_t ix = 0; ix < y.w; ++ix) {
        run(x.pixel<const float>(b, iy, ix), y.pixel<int8_t>(b, iy, ix), int64_t{y.c});
      }
    }
  }
}

/// What a vector quantize kernel supports: the reference's cases with a float32 input.
static inline bool quantize_f32_supported(const KernelCall& call) {
  return quantize_s8_reference_supports(call) && call.inputs[0].dtype == DType::kF32;
}

/// The body of a vector quantize kernel of kLanes lanes: checks the call and its workspace,
/// fills the tables and walks every run of the tile in blocks of kLanes elements, calling
/// block(x, scales, zero_points, y) to quantize kLanes floats at x into kLanes bytes at y with the
/// parameters of the block's first channel. A run's last partial block goes through zero-padded
/// copies, so nothing past the run is read or written.
template <int32_t kLanes, typename Block>
inline Status quantize_f32_runs(const KernelCall& call, Block block) {
  if (!quantize_f32_supported(call)) return Status::kInvalidArgument;
  if (call.workspace_bytes < quantize_tables_bytes(call, kLanes)) return Status::kInvalidArgument;
  const int32_t period = quantize_period(call.outputs[0]);
  const float* scales = quantize_fill_tables(call, kLanes);
  const auto* zps =
      reinterpret_cast<const int32_t*>(scales + static_cast<ptrdiff_t>(period) * kLanes);
  const int32_t step = kLanes % period;
  quantize_for_each_run(call, [&](const float* x, int8_t* y, int64_t n) {
    int32_t k = 0;  // channel of the block's first element (a run starts at channel 0)
    int64_t e = 0;
    for (; e + kLanes <= n; e += kLanes) {
      block(x + e, scales + k * kLanes, zps + k * kLanes, y + e);
      k += step;
      if (k >= period) k -= period;
    }
    if (e == n) return;
    const auto rest = static_cast<size_t>(n - e);
    alignas(32) float in[static_cast<size_t>(kLanes)] = {};
    std::memcpy(in, x + e, rest * sizeof(float));
    alignas(16) int8_t out[static_cast<size_t>(kLanes)];
    block(in, scales + k * kLanes, zps + k * kLanes, out);
    std::memcpy(y + e, out, rest);
  });
  return Status::kOk;
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_QUANTIZE_H_
