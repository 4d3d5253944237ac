// The sampling row of the mapper's fixed-point cost volume (lib/mapping/cost_volume.cc,
// docs/mapping.md "Fixed point"): the hot loop of cost_volume_s8 as a stage kernel of the
// KernelTable (StageKernel::kCostVolumeRow), and the box / confidence / aggregation of one row
// that every kernel runs after its sampling (cost_volume_accumulate_row below, integer only).
//
// Sampling, for one image row y and every label l and pixel x of it (cost-volume size w x h):
//   q      = λ_l (fixed band) or base_row[x]·λ_l (narrow band): the label's inverse depth,
//            usable when 0 < q <= FLT_MAX;
//   warp   = the keyframe → frame projection of the fronto-parallel plane at inverse depth q,
//            affine in (x, y, q) (set_row_frame, lib/mapping/cost_volume_row.h):
//            E_k = ((e_k[0] + y·e_k[2]) + q·e_k[3]) + x·e_k[1] for E = U, V, D (float32, this
//            order, no FMA), r = 1/D (one correctly rounded division), s_x = U·r, s_y = V·r;
//   inside = −1 < s_x < w and −1 < s_y < h (float32); then p = floor(s·2^15 + 0.5) (int32,
//            Q15), tap column i = p >> 15, floor-tap weight w = 2^15 − (p & (2^15 − 1));
//   valid  = inside, q usable, 2^15 < p_x < (w − 2)·2^15 and 2^15 < p_y < (h − 2)·2^15 (a tap
//            of positive weight lies in the radius-2 interior M0);
//   Ĩ_c    = the Q15 bilinear of v = 2·u8 − 255: horizontal pass rounded to Q7, vertical pass
//            rounded to Q10 (out-of-image taps are 0; lanes not inside: 0);
//   a[l·w + x] = 5·|K_R − Ĩ_R| + 16·|K_G − Ĩ_G| + 11·|K_B − Ĩ_B| (K in Q10 of v), uint32;
//   mask[x]    = interior(x, y) ∧ all labels valid (0 / 1).
// Every kernel reproduces lib/kernels/cost_volume_row_reference.cc bit for bit (the same float32
// expression in every lane; then integers only).
#ifndef DEEPTAM_LIB_KERNELS_PARAMS_COST_VOLUME_ROW_H_
#define DEEPTAM_LIB_KERNELS_PARAMS_COST_VOLUME_ROW_H_

#include <cstddef>
#include <cstdint>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "deeptam/kernel_abi.h"

namespace deeptam {

/// The confidence table: entry i holds G_i = round(g(i/4590)·2^20), g(Δ) = 1 − exp(−10·Δ²), in
/// bits 0..20 and G_{i+1} − G_i (< 2^10) in bits 21..31, one entry per 2^15 cost units (the cost
/// denominator is 4590·2^15), so one 32-bit load gives both ends of the interpolation.
constexpr int32_t kCostVolumeGStepBits = 15;
constexpr int32_t kCostVolumeGEntries = 4592;
constexpr int32_t kCostVolumeGBits = 20;
constexpr uint32_t kCostVolumeGLow = (1u << 21) - 1;

/// One row of one frame: sample row y (when a != nullptr), then box-filter, weigh and
/// aggregate row acc_y of the same frame from the ring (when num != nullptr).
struct CostVolumeRowArgs {
  float eu[4] = {}, ev[4] = {}, ed[4] = {};   ///< warp coefficients of (1, x, y, q)
  int32_t width = 0, height = 0, labels = 0;  ///< w, h >= 1; labels 2..64
  int32_t y = 0;                              ///< sampled row, 0..h-1
  const float* lambda = nullptr;              ///< label scales λ_l
  const float* base_row = nullptr;            ///< narrow band: row y of B (w floats); null: fixed
  const uint8_t* key_row = nullptr;           ///< keyframe row y, u8 RGB interleaved (3w bytes)
  const uint8_t* frame = nullptr;             ///< frame image, u8 RGB interleaved (3·w·h bytes)
  uint32_t* a = nullptr;                      ///< out: labels x w weighted differences
  uint8_t* mask = nullptr;                    ///< out: w validity bytes
  // Accumulation of row acc_y (cost_volume_accumulate_row).
  const uint32_t* rows[3] = {};       ///< a of rows acc_y − 1 (null at the top), acc_y, acc_y + 1
  const uint8_t* acc_mask = nullptr;  ///< mask of row acc_y
  const uint32_t* table = nullptr;    ///< kCostVolumeGEntries entries (kCostVolumeGBits)
  uint32_t* cost = nullptr;           ///< scratch: labels x w box sums S
  uint32_t* best = nullptr;           ///< scratch: w
  uint32_t* conf = nullptr;           ///< scratch: w
  uint64_t* num = nullptr;            ///< in/out: labels x w, Σ conf·S
  uint64_t* den = nullptr;            ///< in/out: w, Σ conf
};

/// The row's arguments as a stage kernel receives them: KernelCall::args points to one
/// CostVolumeRowArgs (the other fields of the call are unused). Entries are named
/// `cost_volume_row_<isa>`, need no workspace and accept every row (supports() is true).
static inline const CostVolumeRowArgs& cost_volume_row_args(const KernelCall& call) {
  return *static_cast<const CostVolumeRowArgs*>(call.args);
}
static inline bool cost_volume_row_supports(const KernelCall& call) { return call.args != nullptr; }
static inline size_t cost_volume_row_workspace(const KernelCall& /*call*/) { return 0; }

namespace cost_volume_detail {

// S = the 3×3 box sum of a (zero padded) of one label: three rows, r0 / r2 possibly null.
template <bool kTop, bool kBottom>
inline void box_row(const uint32_t* r0, const uint32_t* r1, const uint32_t* r2, size_t w,
                    uint32_t* s) {
  const auto col = [&](size_t x) { return r1[x] + (kTop ? r0[x] : 0u) + (kBottom ? r2[x] : 0u); };
  if (w == 1) {
    s[0] = col(0);
    return;
  }
  s[0] = col(0) + col(1);
  for (size_t x = 1; x + 1 < w; ++x) s[x] = col(x - 1) + col(x) + col(x + 1);
  s[w - 1] = col(w - 2) + col(w - 1);
}

}  // namespace cost_volume_detail

/// Row acc_y of one frame into the aggregation sums (integers only, so every ISA's compilation
/// of it gives the same bytes; each port kernel calls it from its own translation unit):
///   S_l   = 3×3 box sum of a (zero padded), exact (< 2^28);
///   G_l   = g((S_l − min_l S_l)/denominator) in Q20: with d = S_l − min S, e = table[d >> 15],
///           G = (e & kCostVolumeGLow) + (((e >> 21)·(d & (2^15 − 1)) + 2^14) >> 15);
///   conf  = mask · Σ_l G_l (< 2^26; the normalization by N − 1 cancels in num / den);
///   num_l += conf·S_l, den += conf (uint64).
static inline void cost_volume_accumulate_row(const CostVolumeRowArgs& g) {
  using cost_volume_detail::box_row;
  const size_t w = static_cast<size_t>(g.width), n = static_cast<size_t>(g.labels);
  const uint32_t *r0 = g.rows[0], *r1 = g.rows[1], *r2 = g.rows[2];
  for (size_t l = 0; l < n; ++l) {
    const size_t o = l * w;
    uint32_t* s = g.cost + o;
    if (r0 != nullptr && r2 != nullptr) {
      box_row<true, true>(r0 + o, r1 + o, r2 + o, w, s);
    } else if (r0 != nullptr) {
      box_row<true, false>(r0 + o, r1 + o, nullptr, w, s);
    } else if (r2 != nullptr) {
      box_row<false, true>(nullptr, r1 + o, r2 + o, w, s);
    } else {
      box_row<false, false>(nullptr, r1 + o, nullptr, w, s);
    }
  }
  uint32_t* best = g.best;
  uint32_t* conf = g.conf;
  for (size_t x = 0; x < w; ++x) best[x] = g.cost[x];
  for (size_t l = 1; l < n; ++l) {
    const uint32_t* s = g.cost + l * w;
    for (size_t x = 0; x < w; ++x) best[x] = s[x] < best[x] ? s[x] : best[x];
  }
  for (size_t x = 0; x < w; ++x) conf[x] = 0;
  for (size_t l = 0; l < n; ++l) {
    const uint32_t* s = g.cost + l * w;
    size_t x = 0;
#if defined(__AVX2__)
    // The same integer steps, 8 pixels at a time (one gather of the packed entries).
    const __m256i low = _mm256_set1_epi32(static_cast<int32_t>(kCostVolumeGLow));
    const __m256i frac = _mm256_set1_epi32((1 << kCostVolumeGStepBits) - 1);
    const __m256i round = _mm256_set1_epi32(1 << (kCostVolumeGStepBits - 1));
    for (; x + 8 <= w; x += 8) {
      const __m256i d =
          _mm256_sub_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + x)),
                           _mm256_loadu_si256(reinterpret_cast<const __m256i*>(best + x)));
      const __m256i e = _mm256_i32gather_epi32(reinterpret_cast<const int*>(g.table),
                                               _mm256_srli_epi32(d, kCostVolumeGStepBits), 4);
      const __m256i step = _mm256_mullo_epi32(_mm256_srli_epi32(e, 21), _mm256_and_si256(d, frac));
      const __m256i gq =
          _mm256_add_epi32(_mm256_and_si256(e, low),
                           _mm256_srli_epi32(_mm256_add_epi32(step, round), kCostVolumeGStepBits));
      __m256i* c = reinterpret_cast<__m256i*>(conf + x);
      _mm256_storeu_si256(c, _mm256_add_epi32(_mm256_loadu_si256(c), gq));
    }
#endif
    for (; x < w; ++x) {
      const uint32_t d = s[x] - best[x];
      const uint32_t e = g.table[d >> kCostVolumeGStepBits];
      const uint32_t step = (e >> 21) * (d & ((1u << kCostVolumeGStepBits) - 1));
      conf[x] += (e & kCostVolumeGLow) +
                 ((step + (1u << (kCostVolumeGStepBits - 1))) >> kCostVolumeGStepBits);
    }
  }
  for (size_t x = 0; x < w; ++x) {
    conf[x] = g.acc_mask[x] != 0 ? conf[x] : 0u;
    g.den[x] += conf[x];
  }
  for (size_t l = 0; l < n; ++l) {
    const uint32_t* s = g.cost + l * w;
    uint64_t* num = g.num + l * w;
    for (size_t x = 0; x < w; ++x) num[x] += uint64_t{conf[x]} * s[x];
  }
}

}  // namespace deeptam

#endif  // DEEPTAM_LIB_KERNELS_PARAMS_COST_VOLUME_ROW_H_
