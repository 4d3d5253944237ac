// quantize_s8_avx2: quantize_s8_reference for float32 inputs, eight elements per register and
// bit-identical with it: the same IEEE division x / s, round to nearest even (vroundps; the
// reference's nearbyint in the default rounding mode), the same clamp in float, NaN -> zp.
// Integer inputs (a zero-point change) stay with the reference. Runs and per-lane parameter
// tables: lib/kernels/params/quantize.h. Workspace: the tables (64 bytes per channel per
// channel-quantized output, 64 bytes per tensor). Tiles: output rows (output_row_tiles).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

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

void quantize_run(const float* x, int8_t* y, int64_t n, const float* scales, const int32_t* zps,
                  int32_t period) {
  const int32_t step = kLanes % period;
  int32_t k = 0;
  int64_t e = 0;
  for (; e + kLanes <= n; e += kLanes) {
    const __m128i q =
        quantize8(_mm256_loadu_ps(x + e), _mm256_loadu_ps(scales + k * kLanes),
                  _mm256_loadu_si256(reinterpret_cast<const __m256i*>(zps + k * kLanes)));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(y + e), q);
    k += step;
    if (k >= period) k -= period;
  }
  if (e == n) return;
  const auto rest = static_cast<size_t>(n - e);
  alignas(32) float in[kLanes] = {};
  std::memcpy(in, x + e, rest * sizeof(float));
  alignas(16) int8_t out[16];
  _mm_store_si128(
      reinterpret_cast<__m128i*>(out),
      quantize8(_mm256_load_ps(in), _mm256_loadu_ps(scales + k * kLanes),
                _mm256_loadu_si256(reinterpret_cast<const __m256i*>(zps + k * kLanes))));
  std::memcpy(y + e, out, rest);
}

}  // namespace

bool quantize_s8_avx2_supports(const KernelCall& call) { return quantize_f32_supported(call); }

size_t quantize_s8_avx2_workspace(const KernelCall& call) {
  return quantize_tables_bytes(call, kLanes);
}

Status quantize_s8_avx2(const KernelCall& call) {
  return quantize_f32_runs(call, kLanes, quantize_run);
}

}  // namespace avx2
}  // namespace ports
}  // namespace deeptam
