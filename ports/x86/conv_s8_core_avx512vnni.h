// Shared core of conv2d_s8_6x64c4_avx512vnni and tconv2d_s8_avx512vnni: weight packing for
// vpdpbusd, padded u8 row cache, the register-blocked MR x (16*NB) microkernel and the SIMD
// requantization epilogue (matches lib/kernels/requant.h bit for bit).
//
// Included only by *_avx512vnni.cc TUs (compiled with the AVX-512 VNNI flags). Everything here
// has internal linkage (anonymous namespace), so no AVX-512 code can be picked by the linker for
// another TU (docs/style.md 2.1). Includes only the headers a port TU may include.
//
// Arithmetic. vpdpbusd multiplies unsigned activation bytes by signed weight bytes into exact
// int32 lanes (no int16 saturation, docs/style.md 2.5). Activations enter as xu = x + 128 (s8) or
// xu = x (u8); padded taps hold xu = zpu = zp_in + 128 (or zp_in), so
//   acc = [bias - sum_taps sum_c w * zpu[c]] + sum_taps sum_c w * xu
//       = bias + sum_valid_taps w * (x - zp_in)       (exact modulo 2^32, like wrap_s32).
// The bracket is computed once per call while packing (vpdpbusd of zpu with the packed weights)
// and initialises the accumulators.
//
// Requantization of an int32 lane (requant_round, total = 31 - shift in [1, 62]):
//   p  = acc * mult (exact int64, vpmuldq on even and odd lanes)
//   r  = p >> (total - 1)                                (vpsravq)
//   r  = clamp(r, -2^20, 2^20)                           (monotone, so no result changes)
//   q  = (r + 1 + 2 zp_out) >> 1 = floor((p + 2^(total-1)) / 2^total) + zp_out
//   y  = saturate_s8(max(q, qmin))                       (vpmovsdb clamps to [-128, 127])
// Narrow blocks (every live pair has shift <= -2, i.e. total - 1 >= 32; the usual case) take a
// 32-bit path: r = hi32(p) >> (total - 33), which equals p >> (total - 1) (floor of a floor) and
// fits int32 (|p| < 2^62), so no clamp; 13 instead of 21 vector ops per 16 outputs. The max with
// qmin is skipped when qmin is -128 (none, leaky ReLU): vpmovsdb saturates there anyway.
//
// Accumulation and epilogue are separate functions: the microkernel stores its accumulators to
// a stack tile and calls the (non-inlined) epilogue, so the epilogue's registers and its variants
// never change the register allocation of the vpdpbusd loop (GCC 12 spilled an accumulator of
// the 12 x 32 loop when the epilogue was inlined, and the loops of the tail tiles carried a
// register copy per vpdpbusd when it was called once per vector).
#ifndef DEEPTAM_PORTS_X86_CONV_S8_CORE_AVX512VNNI_H_
#define DEEPTAM_PORTS_X86_CONV_S8_CORE_AVX512VNNI_H_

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
namespace avx512vnni {
namespace {

constexpr int kLanes = 16;       // int32 lanes = output channels per block
constexpr int kBlockBytes = 64;  // one packed weight vector: 16 channels x 4 input channels
constexpr size_t kAlign = 64;

constexpr size_t align_up(size_t v) { return (v + kAlign - 1) & ~(kAlign - 1); }

/// Requantization constants of one 16-channel block. sh = total - 1 (wide block) or
/// total - 33 (narrow block: every live pair has shift <= -2); narrow[0] says which.
struct alignas(64) RequantBlock {
  int32_t mult_pos[kLanes], mult_neg[kLanes], sh_pos[kLanes], sh_neg[kLanes];
  int32_t narrow[kLanes];
};

/// Activation conversion of a call: s8 (flip the sign bit) or u8 (as is), and the u8 value of
/// a padded tap for every input channel (zp + 128 or zp), 0 beyond in_c.
struct InputCoding {
  bool flip = true;
  int32_t cin = 0, cin4 = 0, k4 = 0;
};

static inline int32_t zpu_of(const TensorView& x, int32_t c) {
  const int32_t zp = quant_zero_point(x.quant, c);
  return x.dtype == DType::kS8 ? zp + 128 : zp;
}

/// The u8 value of a padded tap per input channel (zpu_of), 0 for the channels beyond in_c.
static inline void pack_zero_points(const TensorView& x, const InputCoding& ic, uint8_t* zpu) {
  for (int32_t c = 0; c < ic.cin4; ++c) {
    zpu[c] = static_cast<uint8_t>(c < ic.cin ? zpu_of(x, c) : 0);
  }
}

/// s8/u8 input with per-tensor or per-channel zero points whose u8 form fits a byte.
static inline bool input_zero_points_ok(const TensorView& x) {
  if (x.dtype != DType::kS8 && x.dtype != DType::kU8) return false;
  if (x.quant.zero_point == nullptr || x.quant.count < 1) return false;
  for (int32_t c = 0; c < x.quant.count; ++c) {
    const int32_t v = zpu_of(x, c);
    if (v < 0 || v > 255) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Weight packing: sub-kernel taps (th x tw), each mapped to a source tap of the OHWI tensor or to
// -1 (zero weights). Layout [ocb][th][tw][k4][16 lanes][4 bytes]; lanes beyond cout are zero.
// Also writes bias_corr[ocb][16] = bias - sum w * zpu (wrap-around) for this sub-kernel.
// ---------------------------------------------------------------------------------------------
struct PackSpec {
  const int8_t* w = nullptr;            // OHWI
  int32_t cout = 0, cin = 0, taps = 0;  // taps = kh * kw of the source tensor
  const int32_t* src_tap = nullptr;     // th * tw entries; null: identity
  int32_t sub_taps = 0;
};

static inline void pack_weights(const PackSpec& s, const InputCoding& ic, const uint8_t* zpu,
                                const int32_t* bias, int8_t* dst, int32_t* bias_corr) {
  const int32_t nocb = (s.cout + kLanes - 1) / kLanes;
  const int64_t row = int64_t{s.taps} * s.cin;  // bytes per output channel
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (int32_t ob = 0; ob < nocb; ++ob) {
    const int32_t o0 = ob * kLanes;
    const int32_t nl = s.cout - o0 < kLanes ? s.cout - o0 : kLanes;
    const __mmask16 lm = static_cast<__mmask16>((1u << nl) - 1u);
    const __m512i base = _mm512_mullo_epi32(_mm512_add_epi32(lane, _mm512_set1_epi32(o0)),
                                            _mm512_set1_epi32(static_cast<int32_t>(row)));
    __m512i sum = _mm512_setzero_si512();
    for (int32_t t = 0; t < s.sub_taps; ++t) {
      const int32_t st = s.src_tap != nullptr ? s.src_tap[t] : t;
      for (int32_t g = 0; g < ic.k4; ++g) {
        __m512i v = _mm512_setzero_si512();
        if (st >= 0) {
          const int32_t off = st * s.cin + 4 * g;
          if ((s.cin & 3) == 0) {
            v = _mm512_mask_i32gather_epi32(v, lm, _mm512_add_epi32(base, _mm512_set1_epi32(off)),
                                            s.w, 1);
          } else {
            alignas(64) int8_t tmp[kBlockBytes] = {};
            for (int32_t j = 0; j < nl; ++j) {
              const int8_t* src = s.w + int64_t{o0 + j} * row + off;
              for (int32_t b = 0; b < 4 && 4 * g + b < s.cin; ++b) tmp[4 * j + b] = src[b];
            }
            v = _mm512_load_si512(tmp);
          }
        }
        _mm512_store_si512(dst, v);
        dst += kBlockBytes;
        int32_t z4 = 0;
        std::memcpy(&z4, zpu + 4 * g, 4);
        sum = _mm512_dpbusd_epi32(sum, _mm512_set1_epi32(z4), v);
      }
    }
    const __m512i b = _mm512_maskz_loadu_epi32(lm, bias + o0);
    _mm512_store_si512(bias_corr + int64_t{ob} * kLanes, _mm512_sub_epi32(b, sum));
  }
}

static inline void pack_requant(const int32_t* table, int32_t cout, RequantBlock* dst) {
  const int32_t nocb = (cout + kLanes - 1) / kLanes;
  for (int32_t ob = 0; ob < nocb; ++ob) {
    RequantBlock& r = dst[ob];
    bool narrow = true;
    for (int32_t j = 0; j < kLanes; ++j) {
      const int32_t o = ob * kLanes + j;
      if (o < cout) {
        const RequantChannel rc = requant_channel(table, o);
        r.mult_pos[j] = rc.mult_pos;
        r.mult_neg[j] = rc.mult_neg;
        r.sh_pos[j] = 30 - rc.shift_pos;  // total - 1
        r.sh_neg[j] = 30 - rc.shift_neg;
        // A dead pair (mult 0) gives p = 0 whatever the shift.
        narrow = narrow && (rc.mult_pos == 0 || rc.shift_pos <= -2) &&
                 (rc.mult_neg == 0 || rc.shift_neg <= -2);
      } else {
        r.mult_pos[j] = r.mult_neg[j] = r.sh_pos[j] = r.sh_neg[j] = 0;
      }
    }
    for (int32_t j = 0; j < kLanes; ++j) {
      if (narrow) {
        r.sh_pos[j] = r.sh_pos[j] >= 32 ? r.sh_pos[j] - 32 : 0;
        r.sh_neg[j] = r.sh_neg[j] >= 32 ? r.sh_neg[j] - 32 : 0;
      }
      r.narrow[j] = narrow ? 1 : 0;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Padded u8 rows: [left pad][in_w pixels][right pad], cin4 bytes per pixel.
// ---------------------------------------------------------------------------------------------
static inline void fill_pad_pixels(const uint8_t* zpu, int32_t cin4, int32_t count, uint8_t* dst) {
  for (int32_t p = 0; p < count; ++p)
    std::memcpy(dst + int64_t{p} * cin4, zpu, static_cast<size_t>(cin4));
}

static inline __mmask64 byte_mask(int32_t n) {
  return n >= 64 ? ~__mmask64{0} : (n <= 0 ? __mmask64{0} : ((__mmask64{1} << n) - 1));
}

static inline void convert_row(const uint8_t* src, int64_t src_stride, int32_t w,
                               const InputCoding& ic, uint8_t* dst) {
  const __m512i flip = _mm512_set1_epi8(ic.flip ? static_cast<char>(0x80) : 0);
  if (ic.cin == ic.cin4 && src_stride == ic.cin4) {
    // Dense rows: one contiguous run of w * cin4 bytes.
    const int64_t n = int64_t{w} * ic.cin4;
    int64_t k = 0;
    for (; k + 64 <= n; k += 64) {
      _mm512_storeu_si512(dst + k, _mm512_xor_si512(_mm512_loadu_si512(src + k), flip));
    }
    if (k < n) {
      const __mmask64 m = byte_mask(static_cast<int32_t>(n - k));
      const __m512i v = _mm512_xor_si512(_mm512_maskz_loadu_epi8(m, src + k), flip);
      _mm512_mask_storeu_epi8(dst + k, m, v);
    }
    return;
  }
  int32_t x0 = 0;
  if ((ic.cin == 1 || ic.cin == 2) && src_stride == ic.cin) {
    // Dense 1- or 2-channel rows (e.g. the motion net's flow input): 16 pixels per vector,
    // zero-extended to a quad each (the extra bytes meet zero weights).
    for (; x0 + 16 <= w; x0 += 16) {
      const uint8_t* s = src + int64_t{x0} * ic.cin;
      const __m512i v =
          ic.cin == 2
              ? _mm512_cvtepu16_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(s)))
              : _mm512_cvtepu8_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(s)));
      _mm512_storeu_si512(dst + int64_t{x0} * 4, _mm512_xor_si512(v, flip));
    }
  }
  if (ic.cin4 <= 64 && x0 < w) {
    // One plain load and store of V >= cin4 bytes per pixel while both stay inside the row:
    // the bytes past cin that this copies are multiplied by zero weights, and each store's
    // overhang is overwritten by the next pixel (pixels run in order; the last pixels, whose
    // overhang would reach the right pad or past the input, take the masked path below).
    const auto plain = [&](auto tag) {
      using V = decltype(tag);
      constexpr int64_t kV = sizeof(V);
      const int64_t in_room = int64_t{w - 1} * src_stride + ic.cin;  // to the row's last byte
      const int64_t out_room = int64_t{w} * ic.cin4;                 // the row's pixel bytes
      for (; x0 < w; ++x0) {
        const int64_t xs = int64_t{x0} * src_stride, xd = int64_t{x0} * ic.cin4;
        if (xs + kV > in_room || xd + kV > out_room) break;
        if constexpr (kV == 16) {
          const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + xs));
          _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + xd),
                           _mm_xor_si128(v, _mm512_castsi512_si128(flip)));
        } else if constexpr (kV == 32) {
          const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src + xs));
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + xd),
                              _mm256_xor_si256(v, _mm512_castsi512_si256(flip)));
        } else {
          _mm512_storeu_si512(dst + xd, _mm512_xor_si512(_mm512_loadu_si512(src + xs), flip));
        }
      }
    };
    if (ic.cin4 <= 16) {
      plain(__m128i{});
    } else if (ic.cin4 <= 32) {
      plain(__m256i{});
    } else {
      plain(__m512i{});
    }
  }
  // Per pixel, masked; bytes beyond cin become 0x80 (or 0): they meet zero weights.
  src += int64_t{x0} * src_stride;
  dst += int64_t{x0} * ic.cin4;
  w -= x0;
  for (int32_t c = 0; c < ic.cin4; c += 64) {
    const __mmask64 mi = byte_mask(ic.cin - c), mo = byte_mask(ic.cin4 - c);
    const uint8_t* s = src + c;
    uint8_t* d = dst + c;
    for (int32_t x = 0; x < w; ++x) {
      const __m512i v =
          _mm512_xor_si512(_mm512_maskz_loadu_epi8(mi, s + int64_t{x} * src_stride), flip);
      _mm512_mask_storeu_epi8(d + int64_t{x} * ic.cin4, mo, v);
    }
  }
}

/// Cache of converted rows: slot = row mod slots, so any window of `slots` consecutive rows
/// lives at once. Rows outside [0, in_h) are the shared pad row.
struct RowCache {
  uint8_t* base = nullptr;  // slots rows
  const uint8_t* pad_row = nullptr;
  int64_t row_bytes = 0;
  int32_t slots = 0;
  int32_t held[16] = {};
  const uint8_t* src = nullptr;  // input batch image
  int64_t src_row_stride = 0, src_pix_stride = 0;
  int32_t in_h = 0, in_w = 0, left = 0;
  InputCoding ic;

  void reset(const uint8_t* image) {
    src = image;
    for (int32_t s = 0; s < slots; ++s) held[s] = INT32_MIN;
  }
  const uint8_t* row(int32_t iy) {
    if (iy < 0 || iy >= in_h) return pad_row;
    const int32_t s = iy % slots;
    uint8_t* r = base + s * row_bytes;
    if (held[s] != iy) {
      convert_row(src + iy * src_row_stride, src_pix_stride, in_w, ic, r + int64_t{left} * ic.cin4);
      held[s] = iy;
    }
    return r;
  }
};

/// Sets up the pad row and the left/right pads of every slot (they never change).
static inline void init_rows(RowCache* rc, const uint8_t* zpu, int32_t wp) {
  uint8_t* pad = rc->base + int64_t{rc->slots} * rc->row_bytes;
  fill_pad_pixels(zpu, rc->ic.cin4, wp, pad);
  rc->pad_row = pad;
  for (int32_t s = 0; s < rc->slots; ++s) {
    uint8_t* r = rc->base + s * rc->row_bytes;
    fill_pad_pixels(zpu, rc->ic.cin4, rc->left, r);
    const int32_t right = wp - rc->left - rc->in_w;
    fill_pad_pixels(zpu, rc->ic.cin4, right, r + int64_t{rc->left + rc->in_w} * rc->ic.cin4);
  }
}

/// The row cache of a call over input x: `slots` rows of `row_bytes` at `base` (the pad row
/// after them), `left` padded pixels before each row's in_w and wp pixels in all, pads set up.
static inline RowCache make_row_cache(uint8_t* base, size_t row_bytes, int32_t slots,
                                      const TensorView& x, int32_t in_h, int32_t in_w, int32_t left,
                                      const InputCoding& ic, const uint8_t* zpu, int32_t wp) {
  RowCache rc;
  rc.base = base;
  rc.row_bytes = static_cast<int64_t>(row_bytes);
  rc.slots = slots;
  rc.src_pix_stride = x.pixel_stride;
  rc.src_row_stride = int64_t{x.w} * x.pixel_stride;
  rc.in_h = in_h;
  rc.in_w = in_w;
  rc.left = left;
  rc.ic = ic;
  init_rows(&rc, zpu, wp);
  return rc;
}

// ---------------------------------------------------------------------------------------------
// Microkernel.
// ---------------------------------------------------------------------------------------------
struct TileArgs;
/// Requantizes mr x NB accumulator vectors (row-major, NB per pixel) and stores them.
using EpilogueFn = void (*)(const __m512i* acc, int32_t mr, const TileArgs& a, int32_t px0);

struct TileArgs {
  const uint8_t* rows[16];  // th row pointers at the input of the tile's pixel 0
  // The tw taps of a row are adjacent pixels of the row cache (cin4 = 4 k4 bytes apart) and the
  // packed weights are [th][tw][k4], so a row's tw * k4 quads are one contiguous run.
  int32_t th = 0, tw = 0, k4 = 0;
  int64_t pix_step = 0;             // bytes between the inputs of consecutive output pixels
  const int8_t* weights = nullptr;  // packed block of the group's first oc block
  int64_t block_stride = 0;         // bytes between oc blocks in the packed weights
  const int32_t* bias = nullptr;    // corrected bias of the first block
  const RequantBlock* rq = nullptr;
  int8_t* out = nullptr;         // channel 0 of the group, pixel 0
  int64_t out_step = 0;          // bytes between output pixels
  __mmask16 last_mask = 0xFFFF;  // store mask of the group's last block
  int32_t zp2p1 = 1, qmin = -128;
  EpilogueFn epilogue = nullptr;  // set by run_all_blocks for the group
};

/// Exact 64-bit requantization of 16 lanes (any shift).
__attribute__((always_inline)) static inline __m512i requant16_wide(__m512i acc,
                                                                    const RequantBlock& q) {
  const __m512i lo32 = _mm512_set1_epi64(0xFFFFFFFFll);
  const __m512i lim_hi = _mm512_set1_epi64(1ll << 20), lim_lo = _mm512_set1_epi64(-(1ll << 20));
  const __mmask16 neg = _mm512_cmplt_epi32_mask(acc, _mm512_setzero_si512());
  const __m512i mult =
      _mm512_mask_blend_epi32(neg, _mm512_load_si512(q.mult_pos), _mm512_load_si512(q.mult_neg));
  const __m512i tm1 =
      _mm512_mask_blend_epi32(neg, _mm512_load_si512(q.sh_pos), _mm512_load_si512(q.sh_neg));
  __m512i pe = _mm512_mul_epi32(acc, mult);
  __m512i po = _mm512_mul_epi32(_mm512_srli_epi64(acc, 32), _mm512_srli_epi64(mult, 32));
  pe = _mm512_srav_epi64(pe, _mm512_and_si512(tm1, lo32));
  po = _mm512_srav_epi64(po, _mm512_srli_epi64(tm1, 32));
  pe = _mm512_max_epi64(_mm512_min_epi64(pe, lim_hi), lim_lo);
  po = _mm512_max_epi64(_mm512_min_epi64(po, lim_hi), lim_lo);
  return _mm512_mask_blend_epi32(0xAAAA, pe, _mm512_slli_epi64(po, 32));
}

/// 32-bit requantization of a narrow block: hi32(p) >> (total - 33) == p >> (total - 1).
__attribute__((always_inline)) static inline __m512i requant16_narrow(__m512i acc,
                                                                      const RequantBlock& q) {
  const __m512i odd_hi =
      _mm512_setr_epi32(1, 17, 3, 19, 5, 21, 7, 23, 9, 25, 11, 27, 13, 29, 15, 31);
  const __mmask16 neg = _mm512_cmplt_epi32_mask(acc, _mm512_setzero_si512());
  const __m512i mult =
      _mm512_mask_blend_epi32(neg, _mm512_load_si512(q.mult_pos), _mm512_load_si512(q.mult_neg));
  const __m512i sh =
      _mm512_mask_blend_epi32(neg, _mm512_load_si512(q.sh_pos), _mm512_load_si512(q.sh_neg));
  const __m512i pe = _mm512_mul_epi32(acc, mult);
  const __m512i po = _mm512_mul_epi32(_mm512_srli_epi64(acc, 32), _mm512_srli_epi64(mult, 32));
  const __m512i hi = _mm512_permutex2var_epi32(pe, odd_hi, po);  // hi32 of every lane's p
  return _mm512_srav_epi32(hi, sh);
}

/// r (= p >> (total - 1), fits int32) -> s8: (r + 1 + 2 zp_out) >> 1, max qmin, saturate.
template <bool kMax>
__attribute__((always_inline)) static inline __m128i finish16(__m512i r, __m512i zp2p1,
                                                              __m512i qmin) {
  r = _mm512_srai_epi32(_mm512_add_epi32(r, zp2p1), 1);
  if (kMax) r = _mm512_max_epi32(r, qmin);
  return _mm512_cvtsepi32_epi8(r);
}

/// Requantizes one vector with the block's constants and saturates it to 16 bytes.
template <bool kMax>
__attribute__((always_inline)) static inline __m128i requant_store16(__m512i v,
                                                                     const RequantBlock& q,
                                                                     bool narrow, __m512i zp2p1,
                                                                     __m512i qmin) {
  const __m512i r = narrow ? requant16_narrow(v, q) : requant16_wide(v, q);
  return finish16<kMax>(r, zp2p1, qmin);
}

/// kHalf: the last block has at most 8 live lanes (e.g. Cout 24), so the last blocks of two
/// pixels share one requantization: lanes 0-7 pixel i, lanes 8-15 pixel i + 1, with the block's
/// constants repeated in both halves (saves a quarter of the epilogue of a 24-channel layer).
template <int NB, bool kMax, bool kHalf>
__attribute__((noinline)) static void epilogue(const __m512i* acc, int32_t mr, const TileArgs& a,
                                               int32_t px0) {
  const __m512i zp2p1 = _mm512_set1_epi32(a.zp2p1), qmin = _mm512_set1_epi32(a.qmin);
  bool narrow[static_cast<size_t>(NB)];
#pragma GCC unroll 4
  for (int j = 0; j < NB; ++j) narrow[j] = a.rq[j].narrow[0] != 0;
  constexpr int kFull = kHalf ? NB - 1 : NB;  // blocks requantized one pixel at a time
  for (int32_t i = 0; i < mr; ++i) {
    int8_t* o = a.out + (px0 + i) * a.out_step;
#pragma GCC unroll 4
    for (int j = 0; j < kFull; ++j) {
      const __m128i y = requant_store16<kMax>(acc[i * NB + j], a.rq[j], narrow[j], zp2p1, qmin);
      if (j + 1 < NB) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(o + j * kLanes), y);
      } else {
        _mm_mask_storeu_epi8(o + j * kLanes, a.last_mask, y);
      }
    }
  }
  if constexpr (kHalf) {
    constexpr int j = NB - 1;
    const RequantBlock& q = a.rq[j];
    RequantBlock h;
    const auto twice = [](const int32_t* v) {
      const __m512i x = _mm512_load_si512(v);
      return _mm512_shuffle_i64x2(x, x, 0x44);  // lanes 0-7, 0-7
    };
    _mm512_store_si512(h.mult_pos, twice(q.mult_pos));
    _mm512_store_si512(h.mult_neg, twice(q.mult_neg));
    _mm512_store_si512(h.sh_pos, twice(q.sh_pos));
    _mm512_store_si512(h.sh_neg, twice(q.sh_neg));
    int32_t i = 0;
    for (; i + 2 <= mr; i += 2) {
      int8_t* o0 = a.out + (px0 + i) * a.out_step + j * kLanes;
      int8_t* o1 = o0 + a.out_step;
      const __m512i v =
          _mm512_inserti64x4(acc[i * NB + j], _mm512_castsi512_si256(acc[(i + 1) * NB + j]), 1);
      const __m128i y = requant_store16<kMax>(v, h, narrow[j], zp2p1, qmin);
      _mm_mask_storeu_epi8(o0, a.last_mask, y);
      _mm_mask_storeu_epi8(o1, a.last_mask, _mm_srli_si128(y, 8));
    }
    if (i < mr) {
      int8_t* o0 = a.out + (px0 + i) * a.out_step + j * kLanes;
      _mm_mask_storeu_epi8(o0, a.last_mask,
                           requant_store16<kMax>(acc[i * NB + j], q, narrow[j], zp2p1, qmin));
    }
  }
}

template <int NB>
static inline EpilogueFn epilogue_for(int32_t qmin, bool half) {
  if (half) return qmin > -128 ? &epilogue<NB, true, true> : &epilogue<NB, false, true>;
  return qmin > -128 ? &epilogue<NB, true, false> : &epilogue<NB, false, false>;
}

template <int MR, int NB>
static inline void tile(const TileArgs& a, int32_t px0) {
  __m512i acc[static_cast<size_t>(MR)][static_cast<size_t>(NB)];
#pragma GCC unroll 4
  for (int j = 0; j < NB; ++j) {
    const __m512i b = _mm512_load_si512(a.bias + j * kLanes);
#pragma GCC unroll 24
    for (int i = 0; i < MR; ++i) acc[i][j] = b;
  }
  const int8_t* wp = a.weights;
  const int64_t ps = a.pix_step;
  const int32_t nq = a.tw * a.k4;  // quads per tap row
  // One step: 4 input channels of every pixel against NB weight vectors.
  const auto step = [&](const uint8_t* p) __attribute__((always_inline)) {
    __m512i w[static_cast<size_t>(NB)];
#pragma GCC unroll 4
    for (int j = 0; j < NB; ++j) w[j] = _mm512_load_si512(wp + j * a.block_stride);
#pragma GCC unroll 24
    for (int i = 0; i < MR; ++i) {
      int32_t x4;
      std::memcpy(&x4, p + i * ps, 4);
      const __m512i xb = _mm512_set1_epi32(x4);
#pragma GCC unroll 4
      for (int j = 0; j < NB; ++j) acc[i][j] = _mm512_dpbusd_epi32(acc[i][j], xb, w[j]);
    }
    wp += kBlockBytes;
  };
  for (int32_t u = 0; u < a.th; ++u) {
    const uint8_t* p = a.rows[u] + px0 * ps;
    const uint8_t* const end = p + 4 * static_cast<int64_t>(nq);
    // Two steps per iteration: half the loop overhead (scalar ops that compete with vpdpbusd
    // for ports 0 and 5).
    for (; p + 8 <= end; p += 8) {
      step(p);
      step(p + 4);
    }
    if (p < end) step(p);
  }
  __m512i tile_acc[static_cast<size_t>(MR * NB)];
#pragma GCC unroll 24
  for (int i = 0; i < MR; ++i) {
#pragma GCC unroll 4
    for (int j = 0; j < NB; ++j) _mm512_store_si512(&tile_acc[i * NB + j], acc[i][j]);
  }
  a.epilogue(tile_acc, MR, a, px0);
}

/// Pixel-block sizes per oc-block count: about 24 accumulators.
template <int NB>
struct Mr;
template <>
struct Mr<4> {
  static constexpr int value = 6;
};
template <>
struct Mr<3> {
  static constexpr int value = 8;
};
template <>
struct Mr<2> {
  static constexpr int value = 12;
};
template <>
struct Mr<1> {
  static constexpr int value = 12;
};

template <int NB, int M>
static inline void tail(const TileArgs& a, int32_t px0, int32_t n) {
  if constexpr (M > 0) {
    if (n == M) {
      tile<M, NB>(a, px0);
    } else {
      tail<NB, M - 1>(a, px0, n);
    }
  }
}

template <int NB>
static inline void run_pixels(const TileArgs& a, int32_t n) {
  constexpr int kMr = Mr<NB>::value;
  int32_t px = 0;
  for (; px + kMr <= n; px += kMr) tile<kMr, NB>(a, px);
  if (px < n) tail<NB, kMr - 1>(a, px, n - px);
}

/// Runs n output pixels for oc blocks [ob0, ob0 + nb) (nb in 1..4).
static inline void run_group(const TileArgs& a, int32_t nb, int32_t n) {
  switch (nb) {
    case 4:
      run_pixels<4>(a, n);
      break;
    case 3:
      run_pixels<3>(a, n);
      break;
    case 2:
      run_pixels<2>(a, n);
      break;
    default:
      run_pixels<1>(a, n);
      break;
  }
}

/// Runs n output pixels over all cout channels, in groups of up to 4 oc blocks.
/// `t` holds the geometry; weights/bias/out point at block 0.
static inline void run_all_blocks(TileArgs t, int32_t cout, int32_t n) {
  const int32_t nocb = (cout + kLanes - 1) / kLanes;
  const int8_t* w0 = t.weights;
  const int32_t* b0 = t.bias;
  const RequantBlock* r0 = t.rq;
  int8_t* out0 = t.out;
  for (int32_t ob = 0; ob < nocb;) {
    const int32_t left = nocb - ob;
    const int32_t nb = left >= 4 ? 4 : left;
    t.weights = w0 + ob * t.block_stride;
    t.bias = b0 + ob * kLanes;
    t.rq = r0 + ob;
    t.out = out0 + ob * kLanes;
    const int32_t last_lanes = (ob + nb == nocb) ? cout - (nocb - 1) * kLanes : kLanes;
    t.last_mask = static_cast<__mmask16>((1u << last_lanes) - 1u);
    const bool half = last_lanes <= 8;
    switch (nb) {
      case 4:
        t.epilogue = epilogue_for<4>(t.qmin, half);
        break;
      case 3:
        t.epilogue = epilogue_for<3>(t.qmin, half);
        break;
      case 2:
        t.epilogue = epilogue_for<2>(t.qmin, half);
        break;
      default:
        t.epilogue = epilogue_for<1>(t.qmin, half);
        break;
    }
    run_group(t, nb, n);
    ob += nb;
  }
}

}  // namespace
}  // namespace avx512vnni
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_X86_CONV_S8_CORE_AVX512VNNI_H_
