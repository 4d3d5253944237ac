// cost_volume_row_neon: the mapper's cost-volume sampling row
// (lib/kernels/params/cost_volume_row.h), aarch64 NEON (Advanced SIMD), 4 pixels of one label per
// step (x outer, labels inner), then the row's box / confidence / aggregation
// (cost_volume_accumulate_row, compiled here with NEON). Layouts: key row and frame u8 RGB
// interleaved; a label-major uint32 [labels][w]; mask u8 [w]. supports(): every row the reference
// takes. Workspace: none (stack only). Float32: the reference's warp expression in every lane
// (FMUL, FADD, one FDIV, FRINTM, FCVTZS), compiled without FMA contraction (ports/CMakeLists.txt),
// so sample positions are bit-identical. The 4 taps are 32-bit scalar loads per lane (no gather
// in NEON; the last pixel is read from one byte earlier). Integer sampling uses wx·a + (2^15 −
// wx)·b = wx·(a − b) + 2^15·b (exact). Matches cost_volume_row_reference bit for bit.
// armv7 NEON lacks vector FDIV / FRINTM: there this file is empty and the reference runs.
#if defined(__aarch64__)
#include <arm_neon.h>

#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace ports {
namespace neon {
namespace {

constexpr int kLanes = 4;

inline uint32x4_t in_range(int32x4_t v, int32_t lo, int32_t hi) {  // lo <= v <= hi
  return vandq_u32(vcgeq_s32(v, vdupq_n_s32(lo)), vcleq_s32(v, vdupq_n_s32(hi)));
}

inline bool any(uint32x4_t m) { return vmaxvq_u32(m) != 0; }

// Q10 of one channel: ((wy·(top7 − bot7) + 2^15·bot7) + 2048) >> 12 with top7, bot7 the
// rounded Q7 horizontal passes, of the taps v = 2·u8 − 255 (kBytes false) or, with all four taps
// inside the image, of the bytes u8 themselves (kBytes true): with T = (u_cf << 15) + wx·(u_ff −
// u_cf), the Q7 pass (2T − 255·2^15 + 128) >> 8 is ((T + 64) >> 7) − 32640 exactly (255·2^15 is
// a multiple of 256), and the vertical pass carries the constant through as −32640·2^15, i.e.
// −261120 after the final >> 12. No intermediate leaves int32: the byte form peaks at
// 65280·2^15 + 2048 < 2^31.
template <bool kBytes>
inline int32x4_t lerp_q10(int32x4_t wx, int32x4_t wy, int32x4_t ff, int32x4_t cf, int32x4_t fc,
                          int32x4_t cc) {
  constexpr int kQ7 = kBytes ? 7 : 8;
  const int32x4_t round = vdupq_n_s32(1 << (kQ7 - 1));
  const int32x4_t top = vmlaq_s32(vshlq_n_s32(cf, 15), wx, vsubq_s32(ff, cf));
  const int32x4_t bot = vmlaq_s32(vshlq_n_s32(cc, 15), wx, vsubq_s32(fc, cc));
  const int32x4_t top7 = vshrq_n_s32(vaddq_s32(top, round), kQ7);
  const int32x4_t bot7 = vshrq_n_s32(vaddq_s32(bot, round), kQ7);
  const int32x4_t v = vmlaq_s32(vshlq_n_s32(bot7, 15), wy, vsubq_s32(top7, bot7));
  const int32x4_t q10 = vshrq_n_s32(vaddq_s32(v, vdupq_n_s32(2048)), 12);
  return kBytes ? vsubq_s32(q10, vdupq_n_s32(261120)) : q10;
}

// 32 bits at byte 3·idx of the frame for the lanes of `in` (byte 0 elsewhere, masked by the
// caller); the last pixel is read from one byte earlier and shifted, so nothing past the image
// is touched.
inline uint32x4_t load_px(const uint8_t* frame, int32x4_t idx, uint32x4_t in, int32x4_t last) {
  const uint32x4_t is_last = vceqq_s32(idx, last);
  int32x4_t off = vaddq_s32(vmulq_n_s32(idx, 3), vreinterpretq_s32_u32(is_last));
  off = vreinterpretq_s32_u32(vandq_u32(vreinterpretq_u32_s32(off), in));
  int32_t o[kLanes];
  vst1q_s32(o, off);
  uint32_t px[kLanes];
  for (int j = 0; j < kLanes; ++j) std::memcpy(&px[j], frame + o[j], sizeof(uint32_t));
  const int32x4_t sh = vreinterpretq_s32_u32(vandq_u32(is_last, vdupq_n_u32(8)));
  return vshlq_u32(vld1q_u32(px), vnegq_s32(sh));
}

// v = 2·u8 − 255 of byte `c` of each lane, 0 where the tap is outside the image.
inline int32x4_t tap(uint32x4_t px, int c, uint32x4_t in) {
  const uint32x4_t u = vandq_u32(vshlq_u32(px, vdupq_n_s32(-8 * c)), vdupq_n_u32(0xff));
  const int32x4_t v = vsubq_s32(vreinterpretq_s32_u32(vaddq_u32(u, u)), vdupq_n_s32(255));
  return vreinterpretq_s32_u32(vandq_u32(vreinterpretq_u32_s32(v), in));
}

// The window path of a label vector: every lane inside (inb), all four taps of every lane inside
// the image, one floor row iy for all lanes and floor columns within 8 pixels, so that each
// channel of each tap is one TBL from two 32-byte windows (rows iy and iy + 1, from the leftmost
// floor column) instead of four 32-bit loads per tap and the byte extraction. Returns false (and
// changes nothing) where the vector does not qualify; the general path then samples it.
inline bool sample_window(const uint8_t* frame, int32_t w, int32_t h, int32x4_t ix, int32x4_t iy,
                          uint32x4_t inb, int32x4_t wx, int32x4_t wy, int32x4_t* i0, int32x4_t* i1,
                          int32x4_t* i2) {
  if (vminvq_u32(inb) == 0) return false;
  const int32_t x_lo = vminvq_s32(ix), x_hi = vmaxvq_s32(ix), y_row = vminvq_s32(iy);
  if (y_row != vmaxvq_s32(iy) || x_hi - x_lo > 8 || x_lo < 0 || x_hi + 1 >= w || y_row < 0 ||
      y_row + 1 >= h) {
    return false;
  }
  const size_t top = (static_cast<size_t>(y_row) * size_t(w) + size_t(x_lo)) * 3;
  const size_t bottom = top + size_t(w) * 3;
  if (bottom + 32 > static_cast<size_t>(w) * size_t(h) * 3) return false;  // stay in the image
  const uint8x16x2_t rt = {{vld1q_u8(frame + top), vld1q_u8(frame + top + 16)}};
  const uint8x16x2_t rb = {{vld1q_u8(frame + bottom), vld1q_u8(frame + bottom + 16)}};
  // Byte 0 of each lane indexes the window (<= 8 * 3 + 5 < 32), bytes 1-3 are out of range, so
  // TBL zero-extends the picked byte into the 32-bit lane.
  const uint32x4_t base =
      vorrq_u32(vreinterpretq_u32_s32(vmulq_n_s32(vsubq_s32(ix, vdupq_n_s32(x_lo)), 3)),
                vdupq_n_u32(0xffffff00u));
  int32x4_t out[3];
  for (int c = 0; c < 3; ++c) {
    const uint8x16_t at_f = vreinterpretq_u8_u32(vaddq_u32(base, vdupq_n_u32(uint32_t(c))));
    const uint8x16_t at_c = vreinterpretq_u8_u32(vaddq_u32(base, vdupq_n_u32(uint32_t(c + 3))));
    out[c] = lerp_q10<true>(wx, wy, vreinterpretq_s32_u8(vqtbl2q_u8(rt, at_f)),
                            vreinterpretq_s32_u8(vqtbl2q_u8(rt, at_c)),
                            vreinterpretq_s32_u8(vqtbl2q_u8(rb, at_f)),
                            vreinterpretq_s32_u8(vqtbl2q_u8(rb, at_c)));
  }
  *i0 = out[0];
  *i1 = out[1];
  *i2 = out[2];
  return true;
}

void sample_row(const CostVolumeRowArgs& g) {
  const int32_t w = g.width, h = g.height, n = g.labels, y = g.y;
  const bool narrow = g.base_row != nullptr;
  const size_t W = static_cast<size_t>(w);
  // A 1-pixel image has fewer than 4 bytes: load from a padded copy of it (then no lane takes
  // the last-pixel path).
  uint8_t tiny[8] = {};
  const uint8_t* frame = g.frame;
  if (static_cast<int64_t>(w) * h < 2) {
    std::memcpy(tiny, g.frame, 3);
    frame = tiny;
  }
  const int32x4_t last = vdupq_n_s32(frame == tiny ? -1 : w * h - 1);
  const int32x4_t vw = vdupq_n_s32(w);
  const float32x4_t one = vdupq_n_f32(1.0f), half = vdupq_n_f32(0.5f);
  const float32x4_t zero = vdupq_n_f32(0.0f), minus_one = vdupq_n_f32(-1.0f);
  const float32x4_t fmax = vdupq_n_f32(FLT_MAX);
  const float32x4_t fW = vdupq_n_f32(static_cast<float>(w)),
                    fH = vdupq_n_f32(static_cast<float>(h));
  const float32x4_t q15 = vdupq_n_f32(32768.0f);
  const int32x4_t one_q15 = vdupq_n_s32(1 << 15), frac_mask = vdupq_n_s32((1 << 15) - 1);
  const int32x4_t hi_x = vdupq_n_s32((w - 2) * (1 << 15)), hi_y = vdupq_n_s32((h - 2) * (1 << 15));
  const auto fy0 = static_cast<float>(y);
  const float ru = g.eu[0] + fy0 * g.eu[2], rv = g.ev[0] + fy0 * g.ev[2],
              rd = g.ed[0] + fy0 * g.ed[2];
  const float32x4_t eu1 = vdupq_n_f32(g.eu[1]), ev1 = vdupq_n_f32(g.ev[1]),
                    ed1 = vdupq_n_f32(g.ed[1]);
  const float32x4_t eu3 = vdupq_n_f32(g.eu[3]), ev3 = vdupq_n_f32(g.ev[3]),
                    ed3 = vdupq_n_f32(g.ed[3]);
  const float32x4_t vru = vdupq_n_f32(ru), vrv = vdupq_n_f32(rv), vrd = vdupq_n_f32(rd);
  const bool row_interior = y >= 2 && y <= h - 3;
  const int32_t lane_init[kLanes] = {0, 1, 2, 3};
  const int32x4_t lane = vld1q_s32(lane_init);

  for (int32_t x0 = 0; x0 < w; x0 += kLanes) {
    const int32_t rem = w - x0 < kLanes ? w - x0 : kLanes;
    const int32x4_t xs = vaddq_s32(vdupq_n_s32(x0), lane);
    const uint32x4_t active = vcltq_s32(xs, vw);
    // Key row in Q10 of v, per channel (scalar deinterleave; reused by every label).
    int32_t kq[3][kLanes] = {};
    float bq[kLanes];
    for (int j = 0; j < kLanes; ++j) {
      bq[j] = 1.0f;
      if (j >= rem) continue;
      const uint8_t* kp = g.key_row + 3 * (static_cast<size_t>(x0) + static_cast<size_t>(j));
      for (int c = 0; c < 3; ++c) kq[c][j] = (2 * int32_t{kp[c]} - 255) * 1024;
      if (narrow) bq[j] = g.base_row[x0 + j];
    }
    const int32x4_t k0 = vld1q_s32(kq[0]), k1 = vld1q_s32(kq[1]), k2 = vld1q_s32(kq[2]);
    const float32x4_t b = vld1q_f32(bq);
    const float32x4_t fx0 = vcvtq_f32_s32(xs);
    const float32x4_t xu = vmulq_f32(fx0, eu1), xv = vmulq_f32(fx0, ev1), xd = vmulq_f32(fx0, ed1);
    uint32x4_t all_valid =
        row_interior ? vandq_u32(in_range(xs, 2, w - 3), active) : vdupq_n_u32(0);
    for (int32_t l = 0; l < n; ++l) {
      float32x4_t cu, cv, cd;
      uint32x4_t ok;
      if (narrow) {
        const float32x4_t q = vmulq_f32(b, vdupq_n_f32(g.lambda[l]));
        ok = vandq_u32(vandq_u32(vcgtq_f32(q, zero), vcleq_f32(q, fmax)), active);
        cu = vaddq_f32(vru, vmulq_f32(q, eu3));
        cv = vaddq_f32(vrv, vmulq_f32(q, ev3));
        cd = vaddq_f32(vrd, vmulq_f32(q, ed3));
      } else {
        const float q = g.lambda[l];
        ok = q > 0.0f && q <= FLT_MAX ? active : vdupq_n_u32(0);
        cu = vdupq_n_f32(ru + q * g.eu[3]);
        cv = vdupq_n_f32(rv + q * g.ev[3]);
        cd = vdupq_n_f32(rd + q * g.ed[3]);
      }
      int32x4_t i0 = vdupq_n_s32(0), i1 = i0, i2 = i0;
      uint32x4_t valid = vdupq_n_u32(0);
      if (any(ok)) {
        const float32x4_t r = vdivq_f32(one, vaddq_f32(cd, xd));
        const float32x4_t sx = vmulq_f32(vaddq_f32(cu, xu), r);
        const float32x4_t sy = vmulq_f32(vaddq_f32(cv, xv), r);
        const uint32x4_t inside =
            vandq_u32(vandq_u32(vcgtq_f32(sx, minus_one), vcgtq_f32(sy, minus_one)),
                      vandq_u32(vcltq_f32(sx, fW), vcltq_f32(sy, fH)));
        const uint32x4_t inb = vandq_u32(ok, inside);
        if (any(inb)) {
          // Lanes outside `inb` may hold any value here; every use below is masked by inb.
          const int32x4_t px = vcvtq_s32_f32(vrndmq_f32(vaddq_f32(vmulq_f32(sx, q15), half)));
          const int32x4_t py = vcvtq_s32_f32(vrndmq_f32(vaddq_f32(vmulq_f32(sy, q15), half)));
          const int32x4_t ix = vshrq_n_s32(px, 15), iy = vshrq_n_s32(py, 15);
          const int32x4_t ixc = vaddq_s32(ix, vdupq_n_s32(1)), iyc = vaddq_s32(iy, vdupq_n_s32(1));
          // Both bounds: a position just below w (h) rounds onto index w (h).
          const uint32x4_t fx_in = vandq_u32(vcgeq_s32(ix, vdupq_n_s32(0)), vcltq_s32(ix, vw));
          const uint32x4_t fy_in =
              vandq_u32(vcgeq_s32(iy, vdupq_n_s32(0)), vcltq_s32(iy, vdupq_n_s32(h)));
          const uint32x4_t cx_in = vcltq_s32(ixc, vw);
          const uint32x4_t cy_in = vcltq_s32(iyc, vdupq_n_s32(h));
          const uint32x4_t in_x = vandq_u32(vcgtq_s32(px, one_q15), vcltq_s32(px, hi_x));
          const uint32x4_t in_y = vandq_u32(vcgtq_s32(py, one_q15), vcltq_s32(py, hi_y));
          valid = vandq_u32(inb, vandq_u32(in_x, in_y));
          const int32x4_t wx = vsubq_s32(one_q15, vandq_s32(px, frac_mask));
          const int32x4_t wy = vsubq_s32(one_q15, vandq_s32(py, frac_mask));
          if (!sample_window(frame, w, h, ix, iy, inb, wx, wy, &i0, &i1, &i2)) {
            const uint32x4_t in_ff = vandq_u32(inb, vandq_u32(fx_in, fy_in));
            const uint32x4_t in_cf = vandq_u32(inb, vandq_u32(cx_in, fy_in));
            const uint32x4_t in_fc = vandq_u32(inb, vandq_u32(fx_in, cy_in));
            const uint32x4_t in_cc = vandq_u32(inb, vandq_u32(cx_in, cy_in));
            const int32x4_t rf = vmulq_s32(iy, vw), rc = vaddq_s32(rf, vw);
            const uint32x4_t p_ff = load_px(frame, vaddq_s32(rf, ix), in_ff, last);
            const uint32x4_t p_cf = load_px(frame, vaddq_s32(rf, ixc), in_cf, last);
            const uint32x4_t p_fc = load_px(frame, vaddq_s32(rc, ix), in_fc, last);
            const uint32x4_t p_cc = load_px(frame, vaddq_s32(rc, ixc), in_cc, last);
            i0 = lerp_q10<false>(wx, wy, tap(p_ff, 0, in_ff), tap(p_cf, 0, in_cf),
                                 tap(p_fc, 0, in_fc), tap(p_cc, 0, in_cc));
            i1 = lerp_q10<false>(wx, wy, tap(p_ff, 1, in_ff), tap(p_cf, 1, in_cf),
                                 tap(p_fc, 1, in_fc), tap(p_cc, 1, in_cc));
            i2 = lerp_q10<false>(wx, wy, tap(p_ff, 2, in_ff), tap(p_cf, 2, in_cf),
                                 tap(p_fc, 2, in_fc), tap(p_cc, 2, in_cc));
            // Lanes without inb sampled nothing: their Ĩ is 0, as in the reference.
            i0 = vreinterpretq_s32_u32(vandq_u32(vreinterpretq_u32_s32(i0), inb));
            i1 = vreinterpretq_s32_u32(vandq_u32(vreinterpretq_u32_s32(i1), inb));
            i2 = vreinterpretq_s32_u32(vandq_u32(vreinterpretq_u32_s32(i2), inb));
          }
        }
      }
      all_valid = vandq_u32(all_valid, valid);
      const uint32x4_t d0 = vreinterpretq_u32_s32(vabsq_s32(vsubq_s32(k0, i0)));
      const uint32x4_t d1 = vreinterpretq_u32_s32(vabsq_s32(vsubq_s32(k1, i1)));
      const uint32x4_t d2 = vreinterpretq_u32_s32(vabsq_s32(vsubq_s32(k2, i2)));
      const uint32x4_t a = vmlaq_n_u32(vmlaq_n_u32(vmulq_n_u32(d0, 5u), d1, 16u), d2, 11u);
      uint32_t* dst = g.a + static_cast<size_t>(l) * W + static_cast<size_t>(x0);
      if (rem == kLanes) {
        vst1q_u32(dst, a);
      } else {
        uint32_t tmp[kLanes];
        vst1q_u32(tmp, a);
        std::memcpy(dst, tmp, static_cast<size_t>(rem) * sizeof(uint32_t));
      }
    }
    uint32_t mv[kLanes];
    vst1q_u32(mv, all_valid);
    for (int j = 0; j < rem; ++j) g.mask[x0 + j] = mv[j] != 0 ? 1 : 0;
  }
}

}  // namespace

Status cost_volume_row_neon(const KernelCall& call) {
  const CostVolumeRowArgs& g = cost_volume_row_args(call);
  if (g.a != nullptr) sample_row(g);
  if (g.num != nullptr) cost_volume_accumulate_row(g);
  return Status::kOk;
}

}  // namespace neon
}  // namespace ports
}  // namespace deeptam
#endif  // __aarch64__
