// Shared core of conv2d_s8_neon and tconv2d_s8_neon: tile sizes, the int16 row-buffer widening
// of one input pixel, the VMLAL-by-lane register tile, and the epilogue (ports/arm/requant_neon.h
// in 32-bit lanes, then zp_out, the clamp and the store).
//
// Included only by the *_neon.cc TUs (plain NEON: aarch64 ASIMD, or armv7 with -mfpu=neon on
// those objects only). Everything here has internal linkage (anonymous namespace), so no copy
// can be picked by the linker for another TU (docs/style.md 2.1).
#ifndef DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_H_
#define DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_H_

#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "ports/arm/requant_neon.h"

namespace deeptam {
namespace ports {
namespace neon {
namespace {

using arm_requant::kRequantArrays;
using arm_requant::pack_requant;
using arm_requant::requant_tile_of_kind;

constexpr int32_t kNr = 8;  // output channels per block
#if defined(__aarch64__)
constexpr int32_t kMr = 8;  // output pixels per tile (32 vector registers)
#else
constexpr int32_t kMr = 4;  // 16 quad registers on armv7
#endif
constexpr int32_t kSlack = 16;  // int16 elements after the row buffer (Kp over-read is <= 3)

// One input pixel into the row buffer as int16 x - zp (zp per channel).
template <typename T>
__attribute__((always_inline)) inline void widen_pixel(const T* src, const int16_t* zp, size_t cin,
                                                       int16_t* dst) {
  size_t c = 0;
  for (; c + 8 <= cin; c += 8) {
    int16x8_t v;
    if (std::is_signed<T>::value) {
      v = vmovl_s8(vld1_s8(reinterpret_cast<const int8_t*>(src + c)));
    } else {
      v = vreinterpretq_s16_u16(vmovl_u8(vld1_u8(reinterpret_cast<const uint8_t*>(src + c))));
    }
    vst1q_s16(dst + c, vsubq_s16(v, vld1q_s16(zp + c)));
  }
  for (; c < cin; ++c) dst[c] = static_cast<int16_t>(int32_t{src[c]} - int32_t{zp[c]});
}

// Adds zp_out, clamps to [qmin, 127] and stores nc (<= kNr) channels of one pixel of int32 q.
// Saturating to int16 and int8 on the way is exact: zp_out is in [-128, 127] and the clamp
// within int8.
__attribute__((always_inline)) inline void store_pixel(const int32x4_t* r, int16x8_t zp,
                                                       int8x8_t qmin, int8_t* dst, int32_t nc) {
  const int16x8_t h = vqaddq_s16(vcombine_s16(vqmovn_s32(r[0]), vqmovn_s32(r[1])), zp);
  const int8x8_t v = vmax_s8(vqmovn_s16(h), qmin);
  if (nc == kNr) {
    vst1_s8(dst, v);
  } else {
    int8_t tmp[kNr];
    vst1_s8(tmp, v);
    std::memcpy(dst, tmp, size_t(nc));
  }
}

// Requantizes one tile (kind: arm_requant::pack_requant's; q: the block's first mult, the other
// arrays at strides of n) and stores its mr pixels' nc channels at dst[m].
__attribute__((always_inline)) inline void store_tile(int32x4_t (&acc)[kMr][2], const int32_t* q,
                                                      int32_t n, int32_t kind, int16x8_t zp,
                                                      int8x8_t qmin, int8_t* const* dst, int32_t mr,
                                                      int32_t nc) {
  if (nc <= 4) {
    requant_tile_of_kind<1>(kind, acc, q, n);
  } else {
    requant_tile_of_kind<2>(kind, acc, q, n);
  }
  for (int m = 0; m < mr; ++m) store_pixel(acc[m], zp, qmin, dst[m], nc);
}

#define DEEPTAM_MLAL_LANE(L)                                       \
  do {                                                             \
    const int16x8_t wv = vld1q_s16(wp + 8 * (L));                  \
    const int16x4_t wl = vget_low_s16(wv), wh = vget_high_s16(wv); \
    for (int m = 0; m < kMr; ++m) {                                \
      acc[m][0] = vmlal_lane_s16(acc[m][0], wl, xv[m], L);         \
      acc[m][1] = vmlal_lane_s16(acc[m][1], wh, xv[m], L);         \
    }                                                              \
  } while (0)

// One tile: kMr pixels (x pointers into the row buffer for kernel row 0) x 8
// channels.
__attribute__((always_inline)) inline void tile(const int16_t* const* xp0, size_t row_step,
                                                const int16_t* wblock, int32_t kh, int32_t kpad,
                                                const int32_t* bias, int32x4_t acc[kMr][2]) {
  for (int m = 0; m < kMr; ++m) {
    acc[m][0] = vld1q_s32(bias);
    acc[m][1] = vld1q_s32(bias + 4);
  }
  const int16_t* wp = wblock;
  for (int32_t u = 0; u < kh; ++u) {
    const int16_t* xp[kMr];
    for (int m = 0; m < kMr; ++m) xp[m] = xp0[m] + size_t(u) * row_step;
    for (int32_t k = 0; k < kpad; k += 4, wp += 32) {
      int16x4_t xv[kMr];
      for (int m = 0; m < kMr; ++m) xv[m] = vld1_s16(xp[m] + k);
      DEEPTAM_MLAL_LANE(0);
      DEEPTAM_MLAL_LANE(1);
      DEEPTAM_MLAL_LANE(2);
      DEEPTAM_MLAL_LANE(3);
    }
  }
}

#undef DEEPTAM_MLAL_LANE

}  // namespace
}  // namespace neon
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_H_
