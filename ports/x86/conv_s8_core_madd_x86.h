// Shared core of the AVX2 and SSE4.1 conv2d_s8 / tconv2d_s8 kernels: weights widened to int16
// and packed for (v)pmaddwd, an int16 row cache of (x - zp_in), the register-blocked
// MR x (L*NB) microkernel and an exact SIMD requantization epilogue (matches
// lib/kernels/requant.h bit for bit).
//
// Included only by *_avx2.cc and *_sse41.cc TUs, each after defining DEEPTAM_MADD_NS (avx2 or
// sse41). Everything has internal linkage (anonymous namespace), so code compiled with one ISA's
// flags cannot be picked by the linker for another TU (docs/style.md 2.1). The AVX2 traits exist
// only when __AVX2__ is defined, the SSE4.1 traits when __SSE4_1__ is.
//
// Arithmetic (docs/style.md 2.5: no saturating int16 accumulation of full-range products). Both
// operands are widened first: xs = x - zp_in in [-255, 255] (int16), w in [-127, 127] (int16).
// (v)pmaddwd multiplies pairs of int16 and adds each pair into an int32 lane exactly
// (|sum| <= 2 * 255 * 127), then (v)paddd accumulates with int32 wrap-around, like wrap_s32.
// Padded taps hold xs = 0, so they add exactly 0 and the accumulators start at the plain bias.
//
// Requantization of an int32 lane (requant_round, total = 31 - shift in [1, 62]):
//   p = acc * mult                         exact int64, (v)pmuldq on even and odd lanes
//   r = p >> (total - 1)                   arithmetic; emulated as ((p ^ s) >>> n) ^ s with
//                                          s = sign mask of p (AVX2 has vpsrlvq only; SSE4.1
//                                          shifts both qwords by one count: two shifts + blend)
//   r = clamp(r, -2^20, 2^20)              monotone, changes no result (AVX2: vpcmpgtq; SSE4.1
//                                          has no pcmpgtq: "fits in int32" test on the dwords,
//                                          then pminsd/pmaxsd)
//   q = (r + 1 + 2 zp_out) >> 1            = floor((p + 2^(total-1)) / 2^total) + zp_out
//   y = saturate_s8(max(q, qmin))          packssdw + packsswb clamp to [-128, 127]
// AVX2, narrow block (every live pair of the 8 channels has shift <= -2, i.e. total - 1 >= 32;
// the usual case, decided at pack time): r = hi32(p) >> (total - 33) with vpsravd, a floor of a
// floor equal to p >> (total - 1) and within int32, so no 64-bit shift and no clamp (about half
// the epilogue ops). max(qmin) is skipped when qmin is -128 (the packs saturate there).
#ifndef DEEPTAM_PORTS_X86_CONV_S8_CORE_MADD_X86_H_
#define DEEPTAM_PORTS_X86_CONV_S8_CORE_MADD_X86_H_

#ifndef DEEPTAM_MADD_NS
#error "define DEEPTAM_MADD_NS (avx2 or sse41) before including this header"
#endif

#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace ports {
namespace DEEPTAM_MADD_NS {
namespace {

constexpr size_t kAlign = 64;
constexpr size_t align_up(size_t v) { return (v + kAlign - 1) & ~(kAlign - 1); }

/// Requantization constants of one block of L output channels. tm1_* = total - 1, or, in a
/// narrow block (AVX2 only: every live pair has shift <= -2, i.e. total - 1 >= 32, the usual
/// case), total - 33.
template <int L>
struct alignas(32) MaddRequant {
  static constexpr size_t kN = static_cast<size_t>(L);
  int32_t mult_pos[kN], mult_neg[kN], tm1_pos[kN], tm1_neg[kN];
  int32_t narrow;
};

// ---------------------------------------------------------------------------------------------
// ISA traits: V, kLanes, load, bcast32, madd_acc, requant (L int32 lanes -> L int8 bytes).
// ---------------------------------------------------------------------------------------------
#if defined(__AVX2__)
struct Avx2 {
  using V = __m256i;
  static constexpr int kLanes = 8;
  static inline V zero() { return _mm256_setzero_si256(); }
  static inline V load(const void* p) { return _mm256_load_si256(static_cast<const V*>(p)); }
  static inline V bcast32(const uint8_t* p) {
    int32_t v;
    std::memcpy(&v, p, 4);
    return _mm256_set1_epi32(v);
  }
  static inline V madd_acc(V acc, V x, V w) {
    return _mm256_add_epi32(acc, _mm256_madd_epi16(x, w));
  }
  // Arithmetic right shift of each int64 lane by the count in the same lane (0..63).
  static inline __m256i sra64(__m256i x, __m256i n) {
    const __m256i s = _mm256_cmpgt_epi64(_mm256_setzero_si256(), x);
    return _mm256_xor_si256(_mm256_srlv_epi64(_mm256_xor_si256(x, s), n), s);
  }
  static inline __m256i clamp64(__m256i x) {
    const __m256i hi = _mm256_set1_epi64x(1ll << 20), lo = _mm256_set1_epi64x(-(1ll << 20));
    x = _mm256_blendv_epi8(x, hi, _mm256_cmpgt_epi64(x, hi));
    return _mm256_blendv_epi8(x, lo, _mm256_cmpgt_epi64(lo, x));
  }
  static inline void requant(V acc, const MaddRequant<8>& q, int32_t zp2p1, int32_t qmin,
                             int8_t* out, int n) {
    const __m256i neg = _mm256_cmpgt_epi32(_mm256_setzero_si256(), acc);
    const __m256i mult = _mm256_blendv_epi8(load(q.mult_pos), load(q.mult_neg), neg);
    const __m256i tm1 = _mm256_blendv_epi8(load(q.tm1_pos), load(q.tm1_neg), neg);
    __m256i pe = _mm256_mul_epi32(acc, mult);
    __m256i po = _mm256_mul_epi32(_mm256_srli_epi64(acc, 32), _mm256_srli_epi64(mult, 32));
    __m256i r;
    if (q.narrow != 0) {
      // floor(hi32(p) / 2^(total-33)) = floor(p / 2^(total-1)), which fits int32: no clamp.
      r = _mm256_blend_epi32(_mm256_srli_epi64(pe, 32), po, 0xAA);
      r = _mm256_srav_epi32(r, tm1);
    } else {
      const __m256i lo32 = _mm256_set1_epi64x(0xFFFFFFFFll);
      pe = clamp64(sra64(pe, _mm256_and_si256(tm1, lo32)));
      po = clamp64(sra64(po, _mm256_srli_epi64(tm1, 32)));
      r = _mm256_blend_epi32(pe, _mm256_slli_epi64(po, 32), 0xAA);
    }
    r = _mm256_srai_epi32(_mm256_add_epi32(r, _mm256_set1_epi32(zp2p1)), 1);
    if (qmin > -128) r = _mm256_max_epi32(r, _mm256_set1_epi32(qmin));
    const __m256i p16 = _mm256_packs_epi32(r, r);     // per 128-bit half: r0..3 r0..3
    const __m256i p8 = _mm256_packs_epi16(p16, p16);  // per half: r0..3 x4
    const __m128i y =
        _mm_unpacklo_epi32(_mm256_castsi256_si128(p8), _mm256_extracti128_si256(p8, 1));
    if (n == 8) {
      _mm_storel_epi64(reinterpret_cast<__m128i*>(out), y);
    } else {
      alignas(16) int8_t tmp[16];
      _mm_store_si128(reinterpret_cast<__m128i*>(tmp), y);
      std::memcpy(out, tmp, static_cast<size_t>(n));
    }
  }
};
#endif  // __AVX2__

#if defined(__SSE4_1__) && !defined(__AVX2__)
struct Sse41 {
  using V = __m128i;
  static constexpr int kLanes = 4;
  static inline V zero() { return _mm_setzero_si128(); }
  static inline V load(const void* p) { return _mm_load_si128(static_cast<const V*>(p)); }
  static inline V bcast32(const uint8_t* p) {
    int32_t v;
    std::memcpy(&v, p, 4);
    return _mm_set1_epi32(v);
  }
  static inline V madd_acc(V acc, V x, V w) { return _mm_add_epi32(acc, _mm_madd_epi16(x, w)); }
  // Arithmetic right shift of qword 0 by n_lo's low qword and qword 1 by n_hi's.
  static inline __m128i sra64(__m128i x, __m128i n_lo, __m128i n_hi) {
    const __m128i s = _mm_shuffle_epi32(_mm_srai_epi32(x, 31), _MM_SHUFFLE(3, 3, 1, 1));
    const __m128i u = _mm_xor_si128(x, s);
    const __m128i r = _mm_blend_epi16(_mm_srl_epi64(u, n_lo), _mm_srl_epi64(u, n_hi), 0xF0);
    return _mm_xor_si128(r, s);
  }
  // Low dword of each qword = the qword clamped to [-2^20, 2^20] (no pcmpgtq in SSE4.1).
  static inline __m128i clamp64(__m128i x) {
    const __m128i hi = _mm_shuffle_epi32(x, _MM_SHUFFLE(3, 3, 1, 1));
    const __m128i lo_sign = _mm_shuffle_epi32(_mm_srai_epi32(x, 31), _MM_SHUFFLE(2, 2, 0, 0));
    const __m128i fits = _mm_cmpeq_epi32(hi, lo_sign);
    const __m128i sat = _mm_xor_si128(_mm_srai_epi32(hi, 31), _mm_set1_epi32(1 << 20));
    const __m128i r = _mm_blendv_epi8(sat, x, fits);
    return _mm_max_epi32(_mm_min_epi32(r, _mm_set1_epi32(1 << 20)), _mm_set1_epi32(-(1 << 20)));
  }
  static inline void requant(V acc, const MaddRequant<4>& q, int32_t zp2p1, int32_t qmin,
                             int8_t* out, int n) {
    const __m128i neg = _mm_cmpgt_epi32(_mm_setzero_si128(), acc);
    const __m128i mult = _mm_blendv_epi8(load(q.mult_pos), load(q.mult_neg), neg);
    const __m128i tm1 = _mm_blendv_epi8(load(q.tm1_pos), load(q.tm1_neg), neg);
    const __m128i te = _mm_and_si128(tm1, _mm_set1_epi64x(0xFFFFFFFFll));  // counts of lanes 0, 2
    const __m128i to = _mm_srli_epi64(tm1, 32);                            // lanes 1, 3
    __m128i pe = _mm_mul_epi32(acc, mult);
    __m128i po = _mm_mul_epi32(_mm_srli_epi64(acc, 32), _mm_srli_epi64(mult, 32));
    pe = clamp64(sra64(pe, te, _mm_unpackhi_epi64(te, te)));
    po = clamp64(sra64(po, to, _mm_unpackhi_epi64(to, to)));
    __m128i r = _mm_blend_epi16(pe, _mm_slli_epi64(po, 32), 0xCC);
    r = _mm_srai_epi32(_mm_add_epi32(r, _mm_set1_epi32(zp2p1)), 1);
    r = _mm_max_epi32(r, _mm_set1_epi32(qmin));
    const __m128i p16 = _mm_packs_epi32(r, r);
    const int32_t y = _mm_cvtsi128_si32(_mm_packs_epi16(p16, p16));
    std::memcpy(out, &y, static_cast<size_t>(n));
  }
};
#endif  // __SSE4_1__ && !__AVX2__

// ---------------------------------------------------------------------------------------------
// Packing (init time or first thing in run()): sub-kernel taps (th x tw), each mapped to a
// source tap of the OHWI tensor or to -1 (zero weights). Layout [ocb][taps][k2][L][2] int16;
// channels beyond cin and lanes beyond cout are zero. bias [ocb][L] (0 beyond cout).
// ---------------------------------------------------------------------------------------------
struct MaddPackSpec {
  const int8_t* w = nullptr;            // OHWI
  int32_t cout = 0, cin = 0, taps = 0;  // taps = kh * kw of the source tensor
  const int32_t* src_tap = nullptr;     // sub_taps entries; null: identity
  int32_t sub_taps = 0;
};

template <int L>
static inline void madd_pack_weights(const MaddPackSpec& s, int16_t* dst) {
  const int32_t nocb = (s.cout + L - 1) / L;
  const int32_t k2 = (s.cin + 1) / 2;
  const int64_t row = int64_t{s.taps} * s.cin;
  for (int32_t ob = 0; ob < nocb; ++ob) {
    for (int32_t t = 0; t < s.sub_taps; ++t) {
      const int32_t st = s.src_tap != nullptr ? s.src_tap[t] : t;
      for (int32_t g = 0; g < k2; ++g) {
        for (int32_t j = 0; j < L; ++j) {
          const int32_t o = ob * L + j;
          for (int32_t b = 0; b < 2; ++b) {
            const int32_t c = 2 * g + b;
            int16_t v = 0;
            if (st >= 0 && o < s.cout && c < s.cin)
              v = s.w[int64_t{o} * row + int64_t{st} * s.cin + c];
            *dst++ = v;
          }
        }
      }
    }
  }
}

template <int L>
static inline void madd_pack_bias(const int32_t* bias, int32_t cout, int32_t* dst) {
  const int32_t n = (cout + L - 1) / L * L;
  for (int32_t o = 0; o < n; ++o) dst[o] = o < cout ? bias[o] : 0;
}

template <int L>
static inline void madd_pack_requant(const int32_t* table, int32_t cout, MaddRequant<L>* dst) {
  const int32_t nocb = (cout + L - 1) / L;
  for (int32_t ob = 0; ob < nocb; ++ob) {
    MaddRequant<L>& r = dst[ob];
    // The narrow path needs a per-lane 32-bit shift (vpsravd): AVX2 (L == 8) only.
    bool narrow = L == 8;
    for (int32_t j = 0; j < L && ob * L + j < cout; ++j) {
      const RequantChannel rc = requant_channel(table, ob * L + j);
      narrow = narrow && (rc.mult_pos == 0 || rc.shift_pos <= -2) &&
               (rc.mult_neg == 0 || rc.shift_neg <= -2);
    }
    const int32_t bias_tm1 = narrow ? 32 : 0;
    r.narrow = narrow ? 1 : 0;
    for (int32_t j = 0; j < L; ++j) {
      const int32_t o = ob * L + j;
      if (o < cout) {
        const RequantChannel rc = requant_channel(table, o);
        r.mult_pos[j] = rc.mult_pos;
        r.mult_neg[j] = rc.mult_neg;
        // total - 1 (narrow: total - 33; a dead pair, mult 0, gives 0 whatever its shift).
        r.tm1_pos[j] = rc.mult_pos == 0 && narrow ? 0 : 30 - rc.shift_pos - bias_tm1;
        r.tm1_neg[j] = rc.mult_neg == 0 && narrow ? 0 : 30 - rc.shift_neg - bias_tm1;
      } else {
        r.mult_pos[j] = r.mult_neg[j] = r.tm1_pos[j] = r.tm1_neg[j] = 0;
      }
    }
  }
}

/// zp16[c] = zp_in of channel c (0 beyond cin: those channels meet zero weights anyway).
static inline void madd_pack_zero_points(const TensorView& x, int32_t cin2, int16_t* zp16) {
  for (int32_t c = 0; c < cin2; ++c) {
    zp16[c] = static_cast<int16_t>(c < x.c ? quant_zero_point(x.quant, c) : 0);
  }
}

/// s8/u8 input with per-tensor or per-channel zero points in the dtype's range.
static inline bool madd_input_ok(const TensorView& x) {
  if (x.dtype != DType::kS8 && x.dtype != DType::kU8) return false;
  if (x.quant.zero_point == nullptr || x.quant.count < 1) return false;
  const int32_t lo = x.dtype == DType::kS8 ? -128 : 0, hi = x.dtype == DType::kS8 ? 127 : 255;
  for (int32_t c = 0; c < x.quant.count; ++c) {
    const int32_t zp = quant_zero_point(x.quant, c);
    if (zp < lo || zp > hi) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// int16 row cache: [left pad][in_w pixels][right pad], cin2 int16 per pixel, pads 0.
// ---------------------------------------------------------------------------------------------
static inline void madd_convert_row(const uint8_t* src, int64_t src_stride, int32_t w, int32_t cin,
                                    int32_t cin2, bool s8, const int16_t* zp16, int16_t* dst) {
  for (int32_t x = 0; x < w; ++x) {
    const uint8_t* s = src + int64_t{x} * src_stride;
    int16_t* d = dst + int64_t{x} * cin2;
    int32_t c = 0;
    for (; c + 8 <= cin; c += 8) {
      const __m128i b = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(s + c));
      const __m128i v = s8 ? _mm_cvtepi8_epi16(b) : _mm_cvtepu8_epi16(b);
      const __m128i z = _mm_loadu_si128(reinterpret_cast<const __m128i*>(zp16 + c));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(d + c), _mm_sub_epi16(v, z));
    }
    for (; c < cin; ++c) {
      const int32_t v = s8 ? static_cast<int32_t>(static_cast<int8_t>(s[c])) : int32_t{s[c]};
      d[c] = static_cast<int16_t>(v - zp16[c]);
    }
    for (; c < cin2; ++c) d[c] = 0;
  }
}

/// A row whose pixels are packed (pixel stride == cin == cin2, even cin) with zero points that
/// repeat every 8 values (one per tensor, or cin in {2, 4, 8}) is one contiguous vector of
/// in_w * cin values: converted 8 at a time, no per-pixel tail (the small-cin input layers).
static inline void madd_convert_packed_row(const uint8_t* src, int32_t n, bool s8, __m128i zpat,
                                           const int16_t* zp16, int32_t cin, int16_t* dst) {
  int32_t k = 0;
  for (; k + 8 <= n; k += 8) {
    const __m128i b = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(src + k));
    const __m128i v = s8 ? _mm_cvtepi8_epi16(b) : _mm_cvtepu8_epi16(b);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + k), _mm_sub_epi16(v, zpat));
  }
  for (; k < n; ++k) {
    const int32_t v = s8 ? static_cast<int32_t>(static_cast<int8_t>(src[k])) : int32_t{src[k]};
    dst[k] = static_cast<int16_t>(v - zp16[k % cin]);
  }
}

struct MaddRowCache {
  uint8_t* base = nullptr;  // slots rows, then the pad row
  const uint8_t* pad_row = nullptr;
  int64_t row_bytes = 0;
  int32_t slots = 0;
  int32_t held[16] = {};
  const uint8_t* src = nullptr;
  int64_t src_row_stride = 0, src_pix_stride = 0;
  int32_t in_h = 0, in_w = 0, left = 0, cin = 0, cin2 = 0, wp = 0;
  bool s8 = true, packed_row = false;
  const int16_t* zp16 = nullptr;
  __m128i zpat = _mm_setzero_si128();

  void init(bool per_tensor_zp) {
    std::memset(base, 0, static_cast<size_t>(int64_t{slots + 1} * row_bytes));
    pad_row = base + int64_t{slots} * row_bytes;
    packed_row = src_pix_stride == cin && cin == cin2 && (per_tensor_zp || 8 % cin == 0);
    if (packed_row) {
      alignas(16) int16_t pat[8];
      for (int32_t k = 0; k < 8; ++k) pat[k] = zp16[k % cin];
      zpat = _mm_load_si128(reinterpret_cast<const __m128i*>(pat));
    }
  }
  void reset(const uint8_t* image) {
    src = image;
    for (int32_t s = 0; s < slots; ++s) held[s] = INT32_MIN;
  }
  const uint8_t* row(int32_t iy) {
    if (iy < 0 || iy >= in_h) return pad_row;
    const int32_t s = iy % slots;
    uint8_t* r = base + s * row_bytes;
    if (held[s] != iy) {
      int16_t* d = reinterpret_cast<int16_t*>(r) + int64_t{left} * cin2;
      if (packed_row) {
        madd_convert_packed_row(src + iy * src_row_stride, in_w * cin, s8, zpat, zp16, cin, d);
      } else {
        madd_convert_row(src + iy * src_row_stride, src_pix_stride, in_w, cin, cin2, s8, zp16, d);
      }
      held[s] = iy;
    }
    return r;
  }
};

// ---------------------------------------------------------------------------------------------
// Microkernel: MR output pixels x NB blocks of L channels. Taps along w and input-channel pairs
// are one contiguous loop (row pixels are cin2 int16 apart, packed taps are k2 vectors apart).
// ---------------------------------------------------------------------------------------------
template <int L>
struct MaddTileArgs {
  const uint8_t* rows[16];
  int32_t th = 0, inner = 0;  // inner = tw * k2
  int64_t pix_step = 0;       // bytes between the inputs of consecutive output pixels
  const uint8_t* weights = nullptr;
  int64_t block_stride = 0;  // bytes between oc blocks
  const int32_t* bias = nullptr;
  const MaddRequant<L>* rq = nullptr;
  int8_t* out = nullptr;
  int64_t out_step = 0;
  int32_t last_lanes = L;
  int32_t zp2p1 = 1, qmin = -128;
};

template <class A, int MR, int NB>
static inline void madd_tile(const MaddTileArgs<A::kLanes>& a, int32_t px0) {
  using V = typename A::V;
  constexpr int L = A::kLanes;
  constexpr int64_t kVecBytes = 4 * L;
  V acc[static_cast<size_t>(MR)][static_cast<size_t>(NB)];
  for (int j = 0; j < NB; ++j) {
    const V b = A::load(a.bias + j * L);
    for (int i = 0; i < MR; ++i) acc[i][j] = b;
  }
  const uint8_t* wp = a.weights;
  const int64_t ps = a.pix_step;
  for (int32_t u = 0; u < a.th; ++u) {
    const uint8_t* p = a.rows[u] + px0 * ps;
    for (int32_t q = 0; q < a.inner; ++q) {
      V w[static_cast<size_t>(NB)];
      for (int j = 0; j < NB; ++j) w[j] = A::load(wp + j * a.block_stride);
      for (int i = 0; i < MR; ++i) {
        const V xb = A::bcast32(p + i * ps + 4 * q);
        for (int j = 0; j < NB; ++j) acc[i][j] = A::madd_acc(acc[i][j], xb, w[j]);
      }
      wp += kVecBytes;
    }
  }
  for (int i = 0; i < MR; ++i) {
    int8_t* o = a.out + (px0 + i) * a.out_step;
    for (int j = 0; j < NB; ++j) {
      A::requant(acc[i][j], a.rq[j], a.zp2p1, a.qmin, o + j * L, j + 1 < NB ? L : a.last_lanes);
    }
  }
}

template <int NB>
struct MaddMr;
template <>
struct MaddMr<3> {
  static constexpr int value = 4;
};
template <>
struct MaddMr<2> {
  static constexpr int value = 6;
};
template <>
struct MaddMr<1> {
  static constexpr int value = 8;
};

template <class A, int NB, int M>
static inline void madd_tail(const MaddTileArgs<A::kLanes>& a, int32_t px0, int32_t n) {
  if constexpr (M > 0) {
    if (n == M) {
      madd_tile<A, M, NB>(a, px0);
    } else {
      madd_tail<A, NB, M - 1>(a, px0, n);
    }
  }
}

template <class A, int NB>
static inline void madd_run_pixels(const MaddTileArgs<A::kLanes>& a, int32_t n) {
  constexpr int kMr = MaddMr<NB>::value;
  int32_t px = 0;
  for (; px + kMr <= n; px += kMr) madd_tile<A, kMr, NB>(a, px);
  if (px < n) madd_tail<A, NB, kMr - 1>(a, px, n - px);
}

/// n output pixels over all cout channels, in groups of up to 3 blocks (4 left: 2 + 2).
template <class A>
static inline void madd_run_all_blocks(MaddTileArgs<A::kLanes> t, int32_t cout, int32_t n) {
  constexpr int L = A::kLanes;
  const int32_t nocb = (cout + L - 1) / L;
  const uint8_t* w0 = t.weights;
  const int32_t* b0 = t.bias;
  const MaddRequant<L>* r0 = t.rq;
  int8_t* out0 = t.out;
  for (int32_t ob = 0; ob < nocb;) {
    const int32_t left = nocb - ob;
    const int32_t nb = left == 4 ? 2 : (left >= 3 ? 3 : left);
    t.weights = w0 + ob * t.block_stride;
    t.bias = b0 + ob * L;
    t.rq = r0 + ob;
    t.out = out0 + ob * L;
    t.last_lanes = (ob + nb == nocb) ? cout - (nocb - 1) * L : L;
    switch (nb) {
      case 3:
        madd_run_pixels<A, 3>(t, n);
        break;
      case 2:
        madd_run_pixels<A, 2>(t, n);
        break;
      default:
        madd_run_pixels<A, 1>(t, n);
        break;
    }
    ob += nb;
  }
}

// ---------------------------------------------------------------------------------------------
// conv2d driver.
// Packed region P: weights align64(nocb*kh*kw*k2*4L) | bias align64(nocb*L*4) |
//   requant nocb*sizeof(MaddRequant<L>) | zp16 align64(2*cin2). Workspace: P + (kh + 1) *
//   align64(Wp*2*cin2) + 64.
// ---------------------------------------------------------------------------------------------
struct MaddConvLayout {
  int32_t nocb = 0, k2 = 0, cin2 = 0, wp = 0, slots = 0, left = 0;
  int32_t jh = 0, jw = 0, classes = 1;  // tconv: sub-kernel size and phase classes
  size_t class_weights = 0;
  size_t weights = 0, bias = 0, rq = 0, zp = 0, pack_total = 0, rows = 0, row_bytes = 0, total = 0;
};

template <int L>
static inline MaddConvLayout madd_layout(const ConvGeometry& g, bool transposed) {
  MaddConvLayout l;
  l.nocb = (g.out_c + L - 1) / L;
  l.k2 = (g.in_c + 1) / 2;
  l.cin2 = 2 * l.k2;
  if (transposed) {
    l.jh = (g.kernel_h + g.stride_h - 1) / g.stride_h;
    l.jw = (g.kernel_w + g.stride_w - 1) / g.stride_w;
    l.classes = g.stride_h * g.stride_w;
    l.left = l.jw - 1;
    const int32_t mmax = (g.out_w - 1 + g.pad_left) / g.stride_w;
    l.wp = l.left + (g.in_w > mmax + 1 ? g.in_w : mmax + 1);
    l.slots = l.jh;
  } else {
    l.jh = g.kernel_h;
    l.jw = g.kernel_w;
    l.left = g.pad_left;
    l.wp = g.in_w + g.pad_left + g.pad_right;
    l.slots = g.kernel_h;
  }
  l.class_weights = static_cast<size_t>(int64_t{l.nocb} * l.jh * l.jw * l.k2 * 4 * L);
  l.weights = 0;
  l.bias = align_up(l.class_weights * static_cast<size_t>(l.classes));
  l.rq = l.bias + align_up(static_cast<size_t>(int64_t{l.classes} * l.nocb * L * 4));
  l.zp = l.rq + static_cast<size_t>(l.nocb) * sizeof(MaddRequant<L>);
  l.pack_total = align_up(l.zp + align_up(static_cast<size_t>(2 * l.cin2)));
  l.row_bytes = align_up(static_cast<size_t>(int64_t{l.wp} * 2 * l.cin2));
  l.rows = l.pack_total;
  l.total = l.rows + static_cast<size_t>(l.slots + 1) * l.row_bytes + kAlign;
  return l;
}

static inline bool madd_geometry_ok(const KernelCall& call, bool transposed, ConvGeometry* g) {
  if (!conv_geometry(call, transposed, /*s8=*/true, g) || !conv_s8_types_ok(call)) return false;
  if (!madd_input_ok(call.inputs[0])) return false;
  if (g->out_h < 1 || g->out_w < 1) return false;
  if (transposed) {
    if ((g->kernel_h + g->stride_h - 1) / g->stride_h > 16) return false;
    if (g->kernel_w * g->kernel_h > 4096) return false;
  } else if (g->kernel_h > 16) {
    return false;
  }
  // Packed int16 weights (twice the bytes) stay below 2^31.
  return call.inputs[1].elements() < (int64_t{1} << 29);
}

template <int L>
static inline void madd_pack_all(const KernelCall& call, const ConvGeometry& g,
                                 const MaddConvLayout& l, bool transposed, uint8_t* dst) {
  MaddPackSpec ps;
  ps.w = call.inputs[1].as<const int8_t>();
  ps.cout = g.out_c;
  ps.cin = g.in_c;
  ps.taps = g.kernel_h * g.kernel_w;
  int16_t* wdst = reinterpret_cast<int16_t*>(dst + l.weights);
  int32_t* bdst = reinterpret_cast<int32_t*>(dst + l.bias);
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  if (!transposed) {
    ps.sub_taps = ps.taps;
    madd_pack_weights<L>(ps, wdst);
    madd_pack_bias<L>(bias, g.out_c, bdst);
  } else {
    int32_t src_tap[4096];
    ps.sub_taps = l.jh * l.jw;
    ps.src_tap = src_tap;
    for (int32_t ry = 0; ry < g.stride_h; ++ry) {
      for (int32_t rx = 0; rx < g.stride_w; ++rx) {
        for (int32_t a = 0; a < l.jh; ++a) {
          for (int32_t b = 0; b < l.jw; ++b) {
            const int32_t u = ry + (l.jh - 1 - a) * g.stride_h;
            const int32_t v = rx + (l.jw - 1 - b) * g.stride_w;
            src_tap[a * l.jw + b] = (u < g.kernel_h && v < g.kernel_w) ? u * g.kernel_w + v : -1;
          }
        }
        const int32_t cls = ry * g.stride_w + rx;
        madd_pack_weights<L>(ps, wdst + l.class_weights / 2 * static_cast<size_t>(cls));
        madd_pack_bias<L>(bias, g.out_c, bdst + int64_t{cls} * l.nocb * L);
      }
    }
  }
  madd_pack_requant<L>(call.inputs[3].as<const int32_t>(), g.out_c,
                       reinterpret_cast<MaddRequant<L>*>(dst + l.rq));
  madd_pack_zero_points(call.inputs[0], l.cin2, reinterpret_cast<int16_t*>(dst + l.zp));
}

template <class A>
static inline size_t madd_pack_bytes(const KernelCall& call, bool transposed) {
  ConvGeometry g;
  if (!madd_geometry_ok(call, transposed, &g)) return 0;
  return madd_layout<A::kLanes>(g, transposed).pack_total;
}

template <class A>
static inline size_t madd_workspace(const KernelCall& call, bool transposed) {
  ConvGeometry g;
  if (!madd_geometry_ok(call, transposed, &g)) return 0;
  return madd_layout<A::kLanes>(g, transposed).total;
}

template <class A>
static inline Status madd_pack(const KernelCall& call, bool transposed, void* packed) {
  ConvGeometry g;
  if (!madd_geometry_ok(call, transposed, &g) || packed == nullptr) {
    return Status::kInvalidArgument;
  }
  madd_pack_all<A::kLanes>(call, g, madd_layout<A::kLanes>(g, transposed), transposed,
                           static_cast<uint8_t*>(packed));
  return Status::kOk;
}

template <class A>
static inline Status madd_run(const KernelCall& call, bool transposed) {
  constexpr int L = A::kLanes;
  ConvGeometry g;
  if (!madd_geometry_ok(call, transposed, &g)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const MaddConvLayout l = madd_layout<L>(g, transposed);
  if (call.workspace == nullptr || call.workspace_bytes < l.total) return Status::kInvalidArgument;
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  if (pk == nullptr) {  // direct call (no engine pack step): pack into the workspace
    madd_pack_all<L>(call, g, l, transposed, ws);
    pk = ws;
  }
  const int32_t* bias = reinterpret_cast<const int32_t*>(pk + l.bias);
  const MaddRequant<L>* rq = reinterpret_cast<const MaddRequant<L>*>(pk + l.rq);

  MaddRowCache rc;
  rc.base = ws + l.rows;
  rc.row_bytes = static_cast<int64_t>(l.row_bytes);
  rc.slots = l.slots;
  rc.src_pix_stride = x.pixel_stride;
  rc.src_row_stride = int64_t{x.w} * x.pixel_stride;
  rc.in_h = g.in_h;
  rc.in_w = g.in_w;
  rc.left = l.left;
  rc.cin = g.in_c;
  rc.cin2 = l.cin2;
  rc.wp = l.wp;
  rc.s8 = x.dtype == DType::kS8;
  rc.zp16 = reinterpret_cast<const int16_t*>(pk + l.zp);
  rc.init(x.quant.count == 1);

  const int64_t pix_bytes = int64_t{2} * l.cin2;
  MaddTileArgs<L> t;
  t.th = l.jh;
  t.inner = l.jw * l.k2;
  t.block_stride = int64_t{l.jh} * l.jw * l.k2 * 4 * L;
  t.rq = rq;
  const int32_t zp_out = y.zero_point();
  t.zp2p1 = 2 * zp_out + 1;
  t.qmin = activation_qmin(g.activation, zp_out);
  if (!transposed) {
    t.pix_step = int64_t{g.stride_w} * pix_bytes;
    t.weights = pk + l.weights;
    t.bias = bias;
    t.out_step = y.pixel_stride;
    for (int32_t b = 0; b < g.batch; ++b) {
      int32_t y0 = 0, y1 = 0;
      if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
      rc.reset(x.pixel<const uint8_t>(b, 0, 0));
      for (int32_t oy = y0; oy < y1; ++oy) {
        for (int32_t u = 0; u < g.kernel_h; ++u)
          t.rows[u] = rc.row(oy * g.stride_h + u - g.pad_top);
        t.out = y.pixel<int8_t>(b, oy, 0);
        madd_run_all_blocks<A>(t, g.out_c, g.out_w);
      }
    }
    return Status::kOk;
  }
  t.pix_step = pix_bytes;
  t.out_step = int64_t{g.stride_w} * y.pixel_stride;
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    rc.reset(x.pixel<const uint8_t>(b, 0, 0));
    for (int32_t oy = y0; oy < y1; ++oy) {
      const int32_t ry = (oy + g.pad_top) % g.stride_h;
      const int32_t my = (oy + g.pad_top) / g.stride_h;
      const uint8_t* rows[16];
      for (int32_t a = 0; a < l.jh; ++a) rows[a] = rc.row(my - (l.jh - 1) + a);
      for (int32_t rx = 0; rx < g.stride_w; ++rx) {
        const int32_t x0 = ((rx - g.pad_left) % g.stride_w + g.stride_w) % g.stride_w;
        if (x0 >= g.out_w) continue;
        const int32_t m0 = (x0 + g.pad_left) / g.stride_w;
        const int32_t count = (g.out_w - 1 - x0) / g.stride_w + 1;
        for (int32_t a = 0; a < l.jh; ++a) t.rows[a] = rows[a] + int64_t{m0} * pix_bytes;
        const int32_t cls = ry * g.stride_w + rx;
        t.weights = pk + l.weights + l.class_weights * static_cast<size_t>(cls);
        t.bias = bias + int64_t{cls} * l.nocb * L;
        t.out = y.pixel<int8_t>(b, oy, x0);
        madd_run_all_blocks<A>(t, g.out_c, count);
      }
    }
  }
  return Status::kOk;
}

}  // namespace
}  // namespace DEEPTAM_MADD_NS
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_X86_CONV_S8_CORE_MADD_X86_H_
