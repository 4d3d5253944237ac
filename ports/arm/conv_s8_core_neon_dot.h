// Shared core of conv2d_s8_neon_dot and tconv2d_s8_neon_dot: tile sizes, the s8 row-buffer copy
// of one input pixel (u8 flipped by -128), the SDOT-by-lane register tile, and the SRSHL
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

namespace deeptam {
namespace ports {
namespace neon_dot {
namespace {

constexpr int32_t kNr = 16;  // output channels per block
constexpr int32_t kMr = 4;   // output pixels per tile

// Requantizes 4 accumulators; sp/sn hold shift - 31 (a right shift by 31 -
// shift in SRSHL).
__attribute__((always_inline)) inline int32x4_t requant4(int32x4_t acc, const int32_t* mp,
                                                         const int32_t* sp, const int32_t* mn,
                                                         const int32_t* sn, int32x4_t zp,
                                                         int32x4_t qmin, int32x4_t qmax) {
  const uint32x4_t neg = vcltzq_s32(acc);
  const int32x4_t m = vbslq_s32(neg, vld1q_s32(mn), vld1q_s32(mp));
  const int32x4_t s = vbslq_s32(neg, vld1q_s32(sn), vld1q_s32(sp));
  const int64x2_t lo =
      vrshlq_s64(vmull_s32(vget_low_s32(acc), vget_low_s32(m)), vmovl_s32(vget_low_s32(s)));
  const int64x2_t hi = vrshlq_s64(vmull_high_s32(acc, m), vmovl_high_s32(s));
  // Saturating to int32 first is exact: zp is in [-128, 127] and the clamp is
  // within int8.
  const int32x4_t q = vqaddq_s32(vcombine_s32(vqmovn_s64(lo), vqmovn_s64(hi)), zp);
  return vminq_s32(vmaxq_s32(q, qmin), qmax);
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

// Requantizes the kNr accumulators of one pixel and stores its nc (<= kNr) channels. rq points
// at the block's mult_pos; shift_pos, mult_neg and shift_neg follow at strides of n.
__attribute__((always_inline)) inline void store_pixel(const int32x4_t* acc, const int32_t* rq,
                                                       int32_t n, int32x4_t vzp, int32x4_t vqmin,
                                                       int32x4_t vqmax, int8_t* dst, int32_t nc) {
  int32x4_t r[4];
  for (int j = 0; j < 4; ++j) {
    const int32_t o = 4 * j;
    r[j] = requant4(acc[j], rq + o, rq + n + o, rq + 2 * n + o, rq + 3 * n + o, vzp, vqmin, vqmax);
  }
  const int16x8_t h0 = vcombine_s16(vmovn_s32(r[0]), vmovn_s32(r[1]));
  const int16x8_t h1 = vcombine_s16(vmovn_s32(r[2]), vmovn_s32(r[3]));
  const int8x16_t v = vcombine_s8(vmovn_s16(h0), vmovn_s16(h1));
  if (nc == kNr) {
    vst1q_s8(dst, v);
  } else {
    int8_t tmp[kNr];
    vst1q_s8(tmp, v);
    std::memcpy(dst, tmp, size_t(nc));
  }
}

#define DEEPTAM_DOT_LANE(L)                                 \
  do {                                                      \
    const int8x16_t w0 = vld1q_s8(wp + 64 * (L));           \
    const int8x16_t w1 = vld1q_s8(wp + 64 * (L) + 16);      \
    const int8x16_t w2 = vld1q_s8(wp + 64 * (L) + 32);      \
    const int8x16_t w3 = vld1q_s8(wp + 64 * (L) + 48);      \
    for (int m = 0; m < kMr; ++m) {                         \
      acc[m][0] = vdotq_laneq_s32(acc[m][0], w0, xv[m], L); \
      acc[m][1] = vdotq_laneq_s32(acc[m][1], w1, xv[m], L); \
      acc[m][2] = vdotq_laneq_s32(acc[m][2], w2, xv[m], L); \
      acc[m][3] = vdotq_laneq_s32(acc[m][3], w3, xv[m], L); \
    }                                                       \
  } while (0)

// One tile: kMr pixels (x pointers into the row buffer for kernel row 0) x 16
// channels.
__attribute__((always_inline)) inline void tile(const int8_t* const* xp0, size_t row_step,
                                                const int8_t* wblock, int32_t kh, int32_t kpad,
                                                const int32_t* bias, int32x4_t acc[kMr][4]) {
  for (int m = 0; m < kMr; ++m) {
    for (int j = 0; j < 4; ++j) acc[m][j] = vld1q_s32(bias + 4 * j);
  }
  const int8_t* wp = wblock;
  for (int32_t u = 0; u < kh; ++u) {
    const int8_t* xp[kMr];
    for (int m = 0; m < kMr; ++m) xp[m] = xp0[m] + size_t(u) * row_step;
    int32_t k = 0;
    for (; k + 16 <= kpad; k += 16, wp += 256) {
      int8x16_t xv[kMr];
      for (int m = 0; m < kMr; ++m) xv[m] = vld1q_s8(xp[m] + k);
      DEEPTAM_DOT_LANE(0);
      DEEPTAM_DOT_LANE(1);
      DEEPTAM_DOT_LANE(2);
      DEEPTAM_DOT_LANE(3);
    }
    for (; k < kpad; k += 4, wp += 64) {
      int8x16_t xv[kMr];
      for (int m = 0; m < kMr; ++m) {
        int32_t t;
        std::memcpy(&t, xp[m] + k, sizeof t);
        xv[m] = vreinterpretq_s8_s32(vdupq_n_s32(t));
      }
      const int8x16_t w0 = vld1q_s8(wp), w1 = vld1q_s8(wp + 16), w2 = vld1q_s8(wp + 32),
                      w3 = vld1q_s8(wp + 48);
      for (int m = 0; m < kMr; ++m) {
        acc[m][0] = vdotq_s32(acc[m][0], w0, xv[m]);
        acc[m][1] = vdotq_s32(acc[m][1], w1, xv[m]);
        acc[m][2] = vdotq_s32(acc[m][2], w2, xv[m]);
        acc[m][3] = vdotq_s32(acc[m][3], w3, xv[m]);
      }
    }
  }
}

#undef DEEPTAM_DOT_LANE

}  // namespace
}  // namespace neon_dot
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_ARM_CONV_S8_CORE_NEON_DOT_H_
