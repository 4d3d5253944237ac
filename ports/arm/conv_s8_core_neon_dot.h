// Shared core of conv2d_s8_neon_dot and tconv2d_s8_neon_dot: tile sizes, the s8 row-buffer copy
// of one input pixel (u8 flipped by -128), the SDOT-by-lane register tile, and the SQDMULH + SRSHL
// requantization epilogue (matches lib/kernels/requant.h bit for bit).
//
// Included only by the *_neon_dot.cc TUs (-march=armv8.2-a+dotprod on those objects only, chosen
// only when HWCAP_ASIMDDP is set). Everything here has internal linkage (anonymous namespace),
// so no dot-product code can be picked by the linker for another TU (docs/style.md 2.1).
#ifndef DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_DOT_H_
#define DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_DOT_H_

#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "lib/kernels/params/conv.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace ports {
namespace neon_dot {
namespace {

constexpr int32_t kNr = 16;  // output channels per block
constexpr int32_t kMr = 4;   // output pixels per tile

// Live channels of output-channel block ob, and the channels its packed weights hold (the live
// 4-channel groups: tile() computes no others).
inline int32_t block_channels(int32_t out_c, int32_t ob) {
  return out_c - ob * kNr < kNr ? out_c - ob * kNr : kNr;
}
inline int32_t block_width(int32_t out_c, int32_t ob) {
  return (block_channels(out_c, ob) + 3) & ~3;
}

// Requantization in 32-bit lanes, bit for bit lib/kernels/requant.h (round half toward +inf of the
// exact 64-bit product acc * mult by total = 31 - shift bits). With P = acc * mult = H * 2^31 + L
// (0 <= L < 2^31), SQDMULH gives H exactly, and for shift <= -1 rounding H by -shift bits (SRSHL)
// equals rounding P by total bits: the dropped L lies below the rounding point. For shift >= 0,
// acc is first shifted left by shift + 1 (SQSHL) and H rounded by 1 bit, the same identity; where
// that left shift saturates, |q| >= 2^29 and both sides clamp to the same int8. Three packed
// arrays per sign: mult, the left shift (0 or shift + 1) and the SRSHL amount (shift or -1).
constexpr int32_t kRequantArrays = 6;  // mult, left, right for acc >= 0, then for acc < 0

// What a layer's requant arrays need: a left shift anywhere (some shift >= 0), and a second pair
// for acc < 0 (leaky ReLU). A layer with neither takes 2 ops per 4 channels. (Computing both pairs
// and taking max(q_pos, q_neg), exact for alpha <= 1, costs as much on N1: Q-form SQDMULH is two
// V0 uops, so a second multiply outweighs the selects.)
enum RequantKind : int32_t { kPlain = 0, kLeft = 1, kLeaky = 2 };

// Fills the kRequantArrays arrays of n channels (the first out_c live, the rest dead: output zp)
// at q, and returns the layer's RequantKind bits.
inline int32_t pack_requant(const int32_t* table, int32_t out_c, int32_t n, int32_t* q) {
  int32_t kind = kPlain;
  for (int32_t o = 0; o < n; ++o) {
    const RequantChannel rc = o < out_c ? requant_channel(table, o) : RequantChannel{0, -1, 0, -1};
    const int32_t pair[2][2] = {{rc.mult_pos, rc.shift_pos}, {rc.mult_neg, rc.shift_neg}};
    for (int s = 0; s < 2; ++s) {
      const int32_t shift = pair[s][1];
      q[(3 * s) * n + o] = pair[s][0];
      q[(3 * s + 1) * n + o] = shift >= 0 ? shift + 1 : 0;
      q[(3 * s + 2) * n + o] = shift >= 0 ? -1 : shift;
      if (shift >= 0) kind |= kLeft;
    }
    if (rc.mult_pos != rc.mult_neg || rc.shift_pos != rc.shift_neg) kind |= kLeaky;
  }
  return kind;
}

// round(a * M) of one pair (pack_requant's arrays: mult m, left shift l, SRSHL amount r).
template <bool kHasLeft>
__attribute__((always_inline)) inline int32x4_t requant_pair(int32x4_t a, int32x4_t m, int32x4_t l,
                                                             int32x4_t r) {
  if (kHasLeft) a = vqshlq_s32(a, l);
  return vrshlq_s32(vqdmulhq_s32(a, m), r);
}

// Requantizes the tile's kNq live 4-channel groups in place to int32 q (before zp_out and the
// clamp), one group at a time so that its constants are loaded once for the kMr pixels. q points
// at the block's first mult; the other arrays follow at strides of n.
template <int32_t kKind, int kNq>
__attribute__((always_inline)) inline void requant_tile(int32x4_t acc[kMr][4], const int32_t* q,
                                                        int32_t n) {
  constexpr bool kHasLeft = (kKind & kLeft) != 0;
  for (int j = 0; j < kNq; ++j) {
    const int32_t* c = q + 4 * j;
    const int32x4_t mp = vld1q_s32(c), rp = vld1q_s32(c + 2 * n);
    const int32x4_t lp = kHasLeft ? vld1q_s32(c + n) : vdupq_n_s32(0);
    if (!(kKind & kLeaky)) {
      for (int m = 0; m < kMr; ++m) acc[m][j] = requant_pair<kHasLeft>(acc[m][j], mp, lp, rp);
      continue;
    }
    const int32x4_t mn = vld1q_s32(c + 3 * n), rn = vld1q_s32(c + 5 * n);
    const int32x4_t ln = kHasLeft ? vld1q_s32(c + 4 * n) : lp;
    for (int m = 0; m < kMr; ++m) {
      const int32x4_t a = acc[m][j];
      const uint32x4_t neg = vcltzq_s32(a);
      acc[m][j] = requant_pair<kHasLeft>(a, vbslq_s32(neg, mn, mp), vbslq_s32(neg, ln, lp),
                                         vbslq_s32(neg, rn, rp));
    }
  }
}

// Adds zp_out, clamps to [qmin, 127] and stores nc (<= 4 * kNq) channels of one pixel. Saturating
// to int16 and int8 on the way is exact: zp_out is in [-128, 127] and the clamp within int8.
template <int kNq>
__attribute__((always_inline)) inline void store_pixel(const int32x4_t* r, int16x8_t zp,
                                                       int8x16_t qmin, int8_t* dst, int32_t nc) {
  const int32x4_t r1 = kNq > 1 ? r[1] : r[0], r2 = kNq > 2 ? r[2] : r[0], r3 = kNq > 3 ? r[3] : r2;
  const int16x8_t h0 = vqaddq_s16(vqmovn_high_s32(vqmovn_s32(r[0]), r1), zp);
  const int16x8_t h1 = kNq > 2 ? vqaddq_s16(vqmovn_high_s32(vqmovn_s32(r2), r3), zp) : h0;
  const int8x16_t v = vmaxq_s8(vqmovn_high_s16(vqmovn_s16(h0), h1), qmin);
  if (nc == kNr) {
    vst1q_s8(dst, v);
  } else {
    int8_t tmp[kNr];
    vst1q_s8(tmp, v);
    std::memcpy(dst, tmp, size_t(nc));
  }
}

// One input pixel into the row buffer as s8 (u8 flipped by -128, which leaves x - zp unchanged).
template <typename T>
__attribute__((always_inline)) inline void copy_pixel(const T* px, size_t cin, int8_t* dst) {
  if (std::is_signed<T>::value) {
    std::memcpy(dst, px, cin);
  } else {
    const uint8_t* src = reinterpret_cast<const uint8_t*>(px);
    size_t c = 0;
    for (; c + 16 <= cin; c += 16) {
      vst1q_s8(dst + c, vreinterpretq_s8_u8(veorq_u8(vld1q_u8(src + c), vdupq_n_u8(0x80))));
    }
    for (; c < cin; ++c) dst[c] = static_cast<int8_t>(src[c] ^ 0x80u);
  }
}

// One tile: kMr pixels (x pointers into the row buffer for kernel row 0) x 4 * kNq channels of
// a block. A block's packed weights hold 4 * kNq channels per group of 4 K (16 * kNq bytes): the
// last block of a layer whose Cout is not a multiple of 16 computes only its live groups.
template <int kNq>
__attribute__((always_inline)) inline void tile(const int8_t* const* xp0, size_t row_step,
                                                const int8_t* wblock, int32_t kh, int32_t kpad,
                                                const int32_t* bias, int32x4_t acc[kMr][4]) {
  constexpr int32_t kGroup = 16 * kNq;  // bytes per 4 K of the block
  for (int m = 0; m < kMr; ++m) {
    for (int j = 0; j < kNq; ++j) acc[m][j] = vld1q_s32(bias + 4 * j);
  }
  const int8_t* wp = wblock;
  for (int32_t u = 0; u < kh; ++u) {
    const int8_t* xp[kMr];
    for (int m = 0; m < kMr; ++m) xp[m] = xp0[m] + size_t(u) * row_step;
    int32_t k = 0;
    for (; k + 16 <= kpad; k += 16, wp += 4 * kGroup) {
      int8x16_t xv[kMr];
      for (int m = 0; m < kMr; ++m) xv[m] = vld1q_s8(xp[m] + k);
        // SDOT by lane: lane L of each pixel's 16 bytes is its K group k + 4 L.
#define DEEPTAM_DOT_LANE(L)                                                    \
  do {                                                                         \
    int8x16_t w[size_t{kNq}];                                                  \
    for (int j = 0; j < kNq; ++j) w[j] = vld1q_s8(wp + kGroup * (L) + 16 * j); \
    for (int m = 0; m < kMr; ++m) {                                            \
      for (int j = 0; j < kNq; ++j) {                                          \
        acc[m][j] = vdotq_laneq_s32(acc[m][j], w[j], xv[m], L);                \
      }                                                                        \
    }                                                                          \
  } while (0)
      DEEPTAM_DOT_LANE(0);
      DEEPTAM_DOT_LANE(1);
      DEEPTAM_DOT_LANE(2);
      DEEPTAM_DOT_LANE(3);
#undef DEEPTAM_DOT_LANE
    }
    for (; k < kpad; k += 4, wp += kGroup) {
      int8x16_t xv[kMr];
      for (int m = 0; m < kMr; ++m) {
        int32_t t;
        std::memcpy(&t, xp[m] + k, sizeof t);
        xv[m] = vreinterpretq_s8_s32(vdupq_n_s32(t));
      }
      int8x16_t w[size_t{kNq}];
      for (int j = 0; j < kNq; ++j) w[j] = vld1q_s8(wp + 16 * j);
      for (int m = 0; m < kMr; ++m) {
        for (int j = 0; j < kNq; ++j) acc[m][j] = vdotq_s32(acc[m][j], w[j], xv[m]);
      }
    }
  }
}

// What the tiles of one output-channel block share.
struct Block {
  const int8_t* weights;  // the block's packed weights
  const int32_t* bias;    // the block's (packed) biases
  const int32_t* q;       // the block's first mult of pack_requant's arrays, at strides of n
  int32_t n, kind;        // requant array stride, RequantKind
  int32_t kh, kpad;       // kernel rows, padded K per row
  size_t row_step;        // bytes between the row buffer's kernel rows
  int32_t nc;             // live channels (<= kNr)
  int16x8_t zp;           // zp_out
  int8x16_t qmin;         // lower clamp (the activation's)
};

template <int kNq>
__attribute__((always_inline)) inline void compute_tile_nq(const Block& b, const int8_t* const* xp0,
                                                           int8_t* const* dst, int32_t mr) {
  int32x4_t acc[kMr][4];
  tile<kNq>(xp0, b.row_step, b.weights, b.kh, b.kpad, b.bias, acc);
  switch (b.kind) {
    case kPlain:
      requant_tile<kPlain, kNq>(acc, b.q, b.n);
      break;
    case kLeft:
      requant_tile<kLeft, kNq>(acc, b.q, b.n);
      break;
    case kLeaky:
      requant_tile<kLeaky, kNq>(acc, b.q, b.n);
      break;
    default:
      requant_tile<kLeaky | kLeft, kNq>(acc, b.q, b.n);
      break;
  }
  for (int m = 0; m < mr; ++m) store_pixel<kNq>(acc[m], b.zp, b.qmin, dst[m], b.nc);
}

// One tile of mr (<= kMr) pixels: xp0 as for tile(), dst[m] the pixels' first channel of the
// block. Computes only the block's live 4-channel groups.
inline void compute_tile(const Block& b, const int8_t* const* xp0, int8_t* const* dst, int32_t mr) {
  switch ((b.nc + 3) / 4) {
    case 1:
      compute_tile_nq<1>(b, xp0, dst, mr);
      break;
    case 2:
      compute_tile_nq<2>(b, xp0, dst, mr);
      break;
    case 3:
      compute_tile_nq<3>(b, xp0, dst, mr);
      break;
    default:
      compute_tile_nq<4>(b, xp0, dst, mr);
      break;
  }
}

}  // namespace
}  // namespace neon_dot
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_DOT_H_
