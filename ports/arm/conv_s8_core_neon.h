// Shared core of conv2d_s8_neon and tconv2d_s8_neon: tile sizes, the int16 row-buffer widening
// of one input pixel, the VMLAL-by-lane register tile, and the VRSHL requantization epilogue
// (matches lib/kernels/requant.h bit for bit).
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

namespace deeptam {
namespace ports {
namespace neon {
namespace {

constexpr int32_t kNr = 8;  // output channels per block
#if defined(__aarch64__)
constexpr int32_t kMr = 8;  // output pixels per tile (32 vector registers)
#else
constexpr int32_t kMr = 4;  // 16 quad registers on armv7
#endif
constexpr int32_t kSlack = 16;  // int16 elements after the row buffer (Kp over-read is <= 3)

// Requantizes 4 accumulators; sp/sn hold shift - 31 (a right shift by 31 -
// shift in VRSHL).
__attribute__((always_inline)) inline int32x4_t requant4(int32x4_t acc, const int32_t* mp,
                                                         const int32_t* sp, const int32_t* mn,
                                                         const int32_t* sn, int32x4_t zp,
                                                         int32x4_t qmin, int32x4_t qmax) {
  const uint32x4_t neg = vcltq_s32(acc, vdupq_n_s32(0));
  const int32x4_t m = vbslq_s32(neg, vld1q_s32(mn), vld1q_s32(mp));
  const int32x4_t s = vbslq_s32(neg, vld1q_s32(sn), vld1q_s32(sp));
  const int64x2_t lo =
      vrshlq_s64(vmull_s32(vget_low_s32(acc), vget_low_s32(m)), vmovl_s32(vget_low_s32(s)));
  const int64x2_t hi =
      vrshlq_s64(vmull_s32(vget_high_s32(acc), vget_high_s32(m)), vmovl_s32(vget_high_s32(s)));
  // Saturating to int32 first is exact: zp is in [-128, 127] and the clamp is
  // within int8.
  const int32x4_t q = vqaddq_s32(vcombine_s32(vqmovn_s64(lo), vqmovn_s64(hi)), zp);
  return vminq_s32(vmaxq_s32(q, qmin), qmax);
}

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

// Requantizes the kNr accumulators of one pixel and stores its nc (<= kNr) channels. rq points
// at the block's mult_pos; shift_pos, mult_neg and shift_neg follow at strides of n.
__attribute__((always_inline)) inline void store_pixel(const int32x4_t* acc, const int32_t* rq,
                                                       int32_t n, int32x4_t vzp, int32x4_t vqmin,
                                                       int32x4_t vqmax, int8_t* dst, int32_t nc) {
  const int32x4_t q0 = requant4(acc[0], rq, rq + n, rq + 2 * n, rq + 3 * n, vzp, vqmin, vqmax);
  const int32x4_t q1 =
      requant4(acc[1], rq + 4, rq + n + 4, rq + 2 * n + 4, rq + 3 * n + 4, vzp, vqmin, vqmax);
  const int8x8_t v = vmovn_s16(vcombine_s16(vmovn_s32(q0), vmovn_s32(q1)));
  if (nc == kNr) {
    vst1_s8(dst, v);
  } else {
    int8_t tmp[kNr];
    vst1_s8(tmp, v);
    std::memcpy(dst, tmp, size_t(nc));
  }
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
