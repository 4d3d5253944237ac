// Requantization of the ARM conv kernels in 32-bit lanes (every ARM conv TU: neon, neon_dot, the
// few-channel kernel), bit for bit lib/kernels/requant.h. Intrinsics common to aarch64 ASIMD and
// armv7 NEON only. Everything here has internal linkage (anonymous namespace, docs/style.md
// 2.1): each TU compiles its own copy under its own ISA flags.
#ifndef DEEPTAM_PORTS_ARM_REQUANT_NEON_H_
#define DEEPTAM_PORTS_ARM_REQUANT_NEON_H_

#include <arm_neon.h>

#include <cstddef>
#include <cstdint>

#include "lib/kernels/params/conv.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace ports {
namespace arm_requant {
namespace {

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

// Requantizes the first kLive 4-channel groups of a tile of kPixels pixels x kCols groups in
// place to int32 q (before zp_out and the clamp), one group at a time so that its constants are
// loaded once for the tile's pixels. q points at the first group's mult; the other arrays follow
// at strides of n.
template <int32_t kKind, size_t kLive, size_t kPixels, size_t kCols>
__attribute__((always_inline)) inline void requant_tile(int32x4_t (&acc)[kPixels][kCols],
                                                        const int32_t* q, int32_t n) {
  static_assert(kLive >= 1 && kLive <= kCols, "live groups");
  constexpr bool kHasLeft = (kKind & kLeft) != 0;
  for (size_t j = 0; j < kLive; ++j) {
    const int32_t* c = q + 4 * j;
    const int32x4_t mp = vld1q_s32(c), rp = vld1q_s32(c + 2 * n);
    const int32x4_t lp = kHasLeft ? vld1q_s32(c + n) : vdupq_n_s32(0);
    if (!(kKind & kLeaky)) {
      for (size_t m = 0; m < kPixels; ++m)
        acc[m][j] = requant_pair<kHasLeft>(acc[m][j], mp, lp, rp);
      continue;
    }
    const int32x4_t mn = vld1q_s32(c + 3 * n), rn = vld1q_s32(c + 5 * n);
    const int32x4_t ln = kHasLeft ? vld1q_s32(c + 4 * n) : lp;
    for (size_t m = 0; m < kPixels; ++m) {
      const int32x4_t a = acc[m][j];
      const uint32x4_t neg = vcltq_s32(a, vdupq_n_s32(0));
      acc[m][j] = requant_pair<kHasLeft>(a, vbslq_s32(neg, mn, mp), vbslq_s32(neg, ln, lp),
                                         vbslq_s32(neg, rn, rp));
    }
  }
}

// requant_tile with the layer's kind (pack_requant's) chosen at run time: one branch per tile.
template <size_t kLive, size_t kPixels, size_t kCols>
__attribute__((always_inline)) inline void requant_tile_of_kind(int32_t kind,
                                                                int32x4_t (&acc)[kPixels][kCols],
                                                                const int32_t* q, int32_t n) {
  switch (kind) {
    case kPlain:
      requant_tile<kPlain, kLive>(acc, q, n);
      break;
    case kLeft:
      requant_tile<kLeft, kLive>(acc, q, n);
      break;
    case kLeaky:
      requant_tile<kLeaky, kLive>(acc, q, n);
      break;
    default:
      requant_tile<kLeaky | kLeft, kLive>(acc, q, n);
      break;
  }
}

// One vector of 4 outputs with their own constants (c: the lanes' mults, arrays at stride n),
// any kind.
__attribute__((always_inline)) inline int32x4_t requant_lanes(int32x4_t a, const int32_t* c,
                                                              int32_t n) {
  int32x4_t t[1][1] = {{a}};
  requant_tile<kLeft | kLeaky, 1>(t, c, n);
  return t[0][0];
}

}  // namespace
}  // namespace arm_requant
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_ARM_REQUANT_NEON_H_
