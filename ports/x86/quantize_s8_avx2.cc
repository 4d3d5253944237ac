// quantize_s8_avx2: quantize_s8_reference for float32 inputs, eight elements per register and
// bit-identical with it: the same IEEE division x / s, round to nearest even (vroundps; the
// reference's nearbyint in the default rounding mode), the same clamp in float, NaN -> zp.
// Integer inputs (a zero-point change) stay with the reference. Runs and per-lane parameter
// tables: lib/kernels/params/quantize.h. Workspace: the tables (64 bytes per channel per
// channel-quantized output, 64 bytes per tensor). Tiles: output rows (output_row_tiles).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/quantize.h"

namespace deeptam {
namespace ports {
namespace avx2 {
namespace {

constexpr int32_t kLanes = 8;

inline __m128i quantize8(__m256 x, __m256 scale, __m256i zp) {
  const __m256 v = _mm256_div_ps(x, scale);
  const __m256 nan = _mm256_cmp_ps(v, v, _CMP_UNORD_Q);
  const __m256 lo = _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_set1_epi32(-128), zp));
  const __m256 hi = _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_set1_epi32(127), zp));
  __m256 r = _mm256_round_ps(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  r = _mm256_min_ps(_mm256_max_ps(r, lo), hi);
  r = _mm256_andnot_ps(nan, r);  // NaN: real 0, so the zero point
  const __m256i q = _mm256_add_epi32(zp, _mm256_cvttps_epi32(r));
  const __m128i w = _mm_packs_epi32(_mm256_castsi256_si128(q), _mm256_extracti128_si256(q, 1));
  return _mm_packs_epi16(w, w);  // in range already: the saturation changes nothing
}

// kLanes floats at x into kLanes bytes at y (quantize_f32_runs' block).
void quantize_block(const float* x, const float* scale, const int32_t* zp, int8_t* y) {
  _mm_storel_epi64(reinterpret_cast<__m128i*>(y),
                   quantize8(_mm256_loadu_ps(x), _mm256_loadu_ps(scale),
                             _mm256_loadu_si256(reinterpret_cast<const __m256i*>(zp))));
}

}  // namespace

bool quantize_s8_avx2_supports(const KernelCall& call) { return quantize_f32_supported(call); }

size_t quantize_s8_avx2_workspace(const KernelCall& call) {
  return quantize_tables_bytes(call, kLanes);
}

Status quantize_s8_avx2(const KernelCall& call) {
  return quantize_f32_runs<kLanes>(call, quantize_block);
}

}  // namespace avx2
}  // namespace ports
}  // namespace deeptam
