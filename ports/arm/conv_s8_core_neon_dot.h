// Shared core of conv2d_s8_neon_dot and tconv2d_s8_neon_dot: tile sizes, the s8 row-buffer copy
// of one input pixel (u8 flipped by -128), the SDOT-by-lane register tile, and the epilogue
// (ports/arm/requant_neon.h in 32-bit lanes, then zp_out, the clamp and the store).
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

#include "ports/arm/requant_neon.h"

namespace deeptam {
namespace ports {
namespace neon_dot {
namespace {

using arm_requant::kRequantArrays;
using arm_requant::pack_requant;
using arm_requant::requant_tile_of_kind;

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
// Channels per group of 4 K over all blocks of the packed weights (every block but the last full).
inline size_t packed_channels(int32_t out_c) { return size_t((out_c + 3) & ~3); }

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
  requant_tile_of_kind<kNq>(b.kind, acc, b.q, b.n);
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
