// conv2d_f32_avx2 and tconv2d_f32_avx2: the float32 convolutions (conv2d_f32_reference.cc,
// tconv2d_f32_reference.cc) eight output channels per AVX2 register, bit-identical with them:
// each lane holds one output's sum and adds the same products in the same order (bias, then the
// taps u, v ascending that have a source pixel, c ascending), with a separate multiply and add
// (no FMA), so every lane rounds exactly as the reference's scalar sum does. The float domain is
// the accuracy path (float models, calibration, the quantization reports); this makes it several
// times faster without a second definition of its result.
// Packed constants (pack hook at Engine::init; packed into the workspace by run() when
// call.packed is null): the weights in blocks of 8 outputs, [ceil(Cout/8)][kh][kw][Cin][8] f32,
// lanes past Cout zero. Workspace: the packed size (the no-pack case). supports(): what the
// reference supports, weights below 2^28 elements. Tiles: output rows (output_row_tiles).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace ports {
namespace avx2 {
namespace {

constexpr int32_t kLanes = 8;
constexpr int64_t kMaxWeights = int64_t{1} << 28;
// Output blocks summed together per pixel: independent chains that hide the add latency.
constexpr int32_t kBlocksPerStep = 4;

int64_t blocks_of(const ConvGeometry& g) { return (g.out_c + kLanes - 1) / kLanes; }

int64_t taps_of(const ConvGeometry& g) { return int64_t{g.kernel_h} * g.kernel_w * g.in_c; }

size_t packed_bytes(const ConvGeometry& g) {
  return static_cast<size_t>(blocks_of(g) * taps_of(g) * kLanes) * sizeof(float);
}

bool geometry_of(const KernelCall& call, bool transposed, ConvGeometry* g) {
  if (!conv_geometry(call, transposed, /*s8=*/false, g) || !conv_f32_types_ok(call)) return false;
  return int64_t{g->out_c} * taps_of(*g) < kMaxWeights;
}

// OHWI weights -> [block][u][v][c][lane]; the lanes past Cout are zero and never stored.
void pack_weights(const ConvGeometry& g, const float* w, float* packed) {
  const int64_t taps = taps_of(g);
  for (int64_t blk = 0; blk < blocks_of(g); ++blk) {
    float* dst = packed + blk * taps * kLanes;
    for (int64_t t = 0; t < taps; ++t) {
      for (int32_t k = 0; k < kLanes; ++k) {
        const int64_t o = blk * kLanes + k;
        dst[t * kLanes + k] = o < g.out_c ? w[o * taps + t] : 0.0f;
      }
    }
  }
}

inline __m256 activate(__m256 acc, const ConvGeometry& g) {
  if (g.activation == Activation::kNone) return acc;
  const __m256 neg = _mm256_cmp_ps(acc, _mm256_setzero_ps(), _CMP_LT_OQ);
  const __m256 low = g.activation == Activation::kRelu
                         ? _mm256_setzero_ps()
                         : _mm256_mul_ps(_mm256_set1_ps(g.alpha), acc);
  return _mm256_blendv_ps(acc, low, neg);
}

// Outputs [8 b0, 8 (b0 + B)) of one pixel, B blocks as B independent sums.
template <int32_t B, typename Source>
inline void pixel_blocks(const ConvGeometry& g, const float* packed, const float* bias, int64_t b0,
                         Source source, float* out) {
  const int64_t taps = taps_of(g);
  __m256 acc[static_cast<size_t>(B)];
  for (int32_t j = 0; j < B; ++j) {
    alignas(32) float lanes[kLanes];
    for (int32_t k = 0; k < kLanes; ++k) {
      const int64_t o = (b0 + j) * kLanes + k;
      lanes[k] = o < g.out_c ? bias[o] : 0.0f;
    }
    acc[j] = _mm256_load_ps(lanes);
  }
  for (int32_t u = 0; u < g.kernel_h; ++u) {
    for (int32_t v = 0; v < g.kernel_w; ++v) {
      const float* px = source(u, v);
      if (px == nullptr) continue;
      const float* w = packed + (b0 * taps + (int64_t{u} * g.kernel_w + v) * g.in_c) * kLanes;
      for (int32_t c = 0; c < g.in_c; ++c) {
        const __m256 xc = _mm256_broadcast_ss(px + c);
        for (int32_t j = 0; j < B; ++j) {
          const __m256 wv = _mm256_loadu_ps(w + (j * taps + c) * kLanes);
          acc[j] = _mm256_add_ps(acc[j], _mm256_mul_ps(wv, xc));
        }
      }
    }
  }
  for (int32_t j = 0; j < B; ++j) {
    const __m256 r = activate(acc[j], g);
    const int64_t o0 = (b0 + j) * kLanes;
    if (o0 + kLanes <= g.out_c) {
      _mm256_storeu_ps(out + o0, r);
    } else {
      alignas(32) float lanes[kLanes];
      _mm256_store_ps(lanes, r);
      std::memcpy(out + o0, lanes, static_cast<size_t>(g.out_c - o0) * sizeof(float));
    }
  }
}

template <typename Source>
void conv_pixel(const ConvGeometry& g, const float* packed, const float* bias, Source source,
                float* out) {
  const int64_t blocks = blocks_of(g);
  int64_t b = 0;
  for (; b + kBlocksPerStep <= blocks; b += kBlocksPerStep) {
    pixel_blocks<kBlocksPerStep>(g, packed, bias, b, source, out);
  }
  switch (blocks - b) {
    case 3:
      pixel_blocks<3>(g, packed, bias, b, source, out);
      break;
    case 2:
      pixel_blocks<2>(g, packed, bias, b, source, out);
      break;
    case 1:
      pixel_blocks<1>(g, packed, bias, b, source, out);
      break;
    default:
      break;
  }
}

const float* packed_or_pack(const KernelCall& call, const ConvGeometry& g) {
  if (call.packed != nullptr) return static_cast<const float*>(call.packed);
  auto* ws = static_cast<float*>(call.workspace);
  pack_weights(g, call.inputs[1].as<const float>(), ws);
  return ws;
}

Status run_conv(const KernelCall& call, bool transposed) {
  ConvGeometry g;
  if (!geometry_of(call, transposed, &g)) return Status::kInvalidArgument;
  if (call.packed == nullptr &&
      (call.workspace == nullptr || call.workspace_bytes < packed_bytes(g))) {
    return Status::kInvalidArgument;
  }
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const float* packed = packed_or_pack(call, g);
  const float* bias = call.inputs[2].as<const float>();
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    for (int32_t oy = y0; oy < y1; ++oy) {
      for (int32_t ox = 0; ox < g.out_w; ++ox) {
        const auto source = [&](int32_t u, int32_t v) {
          return conv_f32_source(g, x, transposed, b, oy, ox, u, v);
        };
        conv_pixel(g, packed, bias, source, y.pixel<float>(b, oy, ox));
      }
    }
  }
  return Status::kOk;
}

size_t bytes_for(const KernelCall& call, bool transposed) {
  ConvGeometry g;
  return geometry_of(call, transposed, &g) ? packed_bytes(g) : 0;
}

Status pack_for(const KernelCall& call, bool transposed, void* packed) {
  ConvGeometry g;
  if (!geometry_of(call, transposed, &g) || packed == nullptr) return Status::kInvalidArgument;
  pack_weights(g, call.inputs[1].as<const float>(), static_cast<float*>(packed));
  return Status::kOk;
}

}  // namespace

bool conv2d_f32_avx2_supports(const KernelCall& call) {
  ConvGeometry g;
  return geometry_of(call, false, &g);
}
size_t conv2d_f32_avx2_workspace(const KernelCall& call) { return bytes_for(call, false); }
Status conv2d_f32_avx2(const KernelCall& call) { return run_conv(call, false); }
size_t conv2d_f32_avx2_pack_bytes(const KernelCall& call) { return bytes_for(call, false); }
Status conv2d_f32_avx2_pack(const KernelCall& call, void* packed) {
  return pack_for(call, false, packed);
}

bool tconv2d_f32_avx2_supports(const KernelCall& call) {
  ConvGeometry g;
  return geometry_of(call, true, &g);
}
size_t tconv2d_f32_avx2_workspace(const KernelCall& call) { return bytes_for(call, true); }
Status tconv2d_f32_avx2(const KernelCall& call) { return run_conv(call, true); }
size_t tconv2d_f32_avx2_pack_bytes(const KernelCall& call) { return bytes_for(call, true); }
Status tconv2d_f32_avx2_pack(const KernelCall& call, void* packed) {
  return pack_for(call, true, packed);
}

}  // namespace avx2
}  // namespace ports
}  // namespace deeptam
