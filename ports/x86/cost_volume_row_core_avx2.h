// The AVX2 sampling row of the cost volume (cost_volume_row_avx2.cc: method, layouts, exactness),
// written once for the TUs that compile it: cost_volume_row_avx2.cc (AVX2 flags) and
// cost_volume_row_avx512vnni.cc (AVX-512 flags: it runs these 8-lane paths for the label vectors
// that its 16-lane window path does not take). Each includes this header after defining
// DEEPTAM_CV_NS; internal linkage only (docs/style.md 2.1).
#ifndef DEEPTAM_PORTS_X86_COST_VOLUME_ROW_CORE_AVX2_H_
#define DEEPTAM_PORTS_X86_COST_VOLUME_ROW_CORE_AVX2_H_

#include <immintrin.h>

#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace ports {
namespace DEEPTAM_CV_NS {
namespace {

constexpr int kLanes = 8;
constexpr int kMaxLabels = 64;  // CostVolumeRowArgs::labels <= 64

inline __m256i in_range(__m256i v, int32_t lo, int32_t hi) {  // lo <= v <= hi
  return _mm256_and_si256(_mm256_cmpgt_epi32(v, _mm256_set1_epi32(lo - 1)),
                          _mm256_cmpgt_epi32(_mm256_set1_epi32(hi + 1), v));
}

// Q10 of one channel: ((wy·(top7 − bot7) + 2^15·bot7) + 2048) >> 12 with top7, bot7 the
// rounded Q7 horizontal passes.
inline __m256i lerp_q10(__m256i wx, __m256i wy, __m256i ff, __m256i cf, __m256i fc, __m256i cc) {
  const __m256i r128 = _mm256_set1_epi32(128);
  const __m256i top =
      _mm256_add_epi32(_mm256_mullo_epi32(wx, _mm256_sub_epi32(ff, cf)), _mm256_slli_epi32(cf, 15));
  const __m256i bot =
      _mm256_add_epi32(_mm256_mullo_epi32(wx, _mm256_sub_epi32(fc, cc)), _mm256_slli_epi32(cc, 15));
  const __m256i top7 = _mm256_srai_epi32(_mm256_add_epi32(top, r128), 8);
  const __m256i bot7 = _mm256_srai_epi32(_mm256_add_epi32(bot, r128), 8);
  const __m256i v = _mm256_add_epi32(_mm256_mullo_epi32(wy, _mm256_sub_epi32(top7, bot7)),
                                     _mm256_slli_epi32(bot7, 15));
  return _mm256_srai_epi32(_mm256_add_epi32(v, _mm256_set1_epi32(2048)), 12);
}

}  // namespace

namespace {

// Q15 sample positions of one label's 8 pixels (lib/kernels/params/cost_volume_row.h); `inb`:
// the lanes inside the image with a usable q, `valid`: those whose taps reach the interior.
struct Positions {
  __m256i px, py, inb, valid;
};

// The two rows of taps of one label's 8 pixels: 64 bits at byte 3·(iy·w + ix) of the frame
// (pixels ix and ix + 1) for the floor row and the row below, 4 lanes per register in the
// lane order 0 1 4 5 | 2 3 6 7 (so that the byte shuffles below give the natural order).
struct Taps {
  __m256i lo[2], hi[2];  // [row]: lanes 0 1 4 5, lanes 2 3 6 7
};

struct Frame {
  const uint8_t* data;
  __m256i vw, vh;
  int32_t limit;      // the last byte offset a 64-bit load may start at
  int32_t row_bytes;  // 3·w
};

// The per-row constants of the warp and the image bounds, as 8 lanes.
struct Warp {
  float ru, rv, rd;  // E_k at x = 0, q = 0 of this row
  __m256 eu3, ev3, ed3, vru, vrv, vrd;
  __m256 fW, fH;
  __m256i hi_x, hi_y;  // (w − 2)·2^15, (h − 2)·2^15: the interior bounds of valid p
  __m256i inside_y;    // (h − 1)·2^15: with hi_x, the inside path's bounds of p
};

inline __m256i tap_in(__m256i ix, __m256i iy, const Frame& f, __m256i inb, int dx, int dy) {
  const __m256i x = _mm256_add_epi32(ix, _mm256_set1_epi32(dx));
  const __m256i y = _mm256_add_epi32(iy, _mm256_set1_epi32(dy));
  const __m256i minus_one = _mm256_set1_epi32(-1);
  // Both bounds for every tap: a position just below w (h) rounds onto index w (h).
  const __m256i in_x =
      _mm256_and_si256(_mm256_cmpgt_epi32(x, minus_one), _mm256_cmpgt_epi32(f.vw, x));
  const __m256i in_y =
      _mm256_and_si256(_mm256_cmpgt_epi32(y, minus_one), _mm256_cmpgt_epi32(f.vh, y));
  return _mm256_and_si256(inb, _mm256_and_si256(in_x, in_y));
}

// The 64 bits at b + o[j] of the 8 lanes, in the lane order 0 1 4 5 (lo) | 2 3 6 7 (hi), by
// plain loads (a fraction of a gather's cost). Every o[j] must be a readable offset.
inline void load_lanes(const uint8_t* b, const int32_t o[kLanes], __m256i* lo, __m256i* hi) {
  const auto two = [&](int j, int k) {
    const __m128i q = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(b + o[j]));
    return _mm_castpd_si128(
        _mm_loadh_pd(_mm_castsi128_pd(q), reinterpret_cast<const double*>(b + o[k])));
  };
  *lo = _mm256_inserti128_si256(_mm256_castsi128_si256(two(0, 1)), two(4, 5), 1);
  *hi = _mm256_inserti128_si256(_mm256_castsi128_si256(two(2, 3)), two(6, 7), 1);
}

// One row of taps on the border path: the 8 bytes at 3·idx, read from a clamped offset and
// shifted back, so that nothing outside the frame is read. Taps outside the image come out as
// whatever bytes lie there; weighted_difference masks each tap by its own test (tap_in).
inline void border_row(const Frame& f, __m256i idx, __m256i* lo, __m256i* hi) {
  const __m256i perm = _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7);
  const __m256i off = _mm256_add_epi32(idx, _mm256_add_epi32(idx, idx));
  const __m256i off_c =
      _mm256_min_epi32(_mm256_max_epi32(off, _mm256_setzero_si256()), _mm256_set1_epi32(f.limit));
  const __m256i sh = _mm256_slli_epi32(_mm256_sub_epi32(off, off_c), 3);  // bits, −24..40
  const __m256i right =
      _mm256_permutevar8x32_epi32(_mm256_max_epi32(sh, _mm256_setzero_si256()), perm);
  const __m256i left = _mm256_permutevar8x32_epi32(
      _mm256_max_epi32(_mm256_sub_epi32(_mm256_setzero_si256(), sh), _mm256_setzero_si256()), perm);
  alignas(32) int32_t o[kLanes];
  _mm256_store_si256(reinterpret_cast<__m256i*>(o), off_c);  // clamped: always readable
  __m256i v[2];
  load_lanes(f.data, o, &v[0], &v[1]);
  for (int half = 0; half < 2; ++half) {
    const __m128i rh =
        half == 0 ? _mm256_castsi256_si128(right) : _mm256_extracti128_si256(right, 1);
    const __m128i lh = half == 0 ? _mm256_castsi256_si128(left) : _mm256_extracti128_si256(left, 1);
    *(half == 0 ? lo : hi) = _mm256_sllv_epi64(
        _mm256_srlv_epi64(v[half], _mm256_cvtepu32_epi64(rh)), _mm256_cvtepu32_epi64(lh));
  }
}

inline Taps border_taps(const Positions& p, const Frame& f) {
  const __m256i ix = _mm256_srai_epi32(p.px, 15), iy = _mm256_srai_epi32(p.py, 15);
  const __m256i rf = _mm256_add_epi32(_mm256_mullo_epi32(iy, f.vw), ix);
  Taps t;
  border_row(f, rf, &t.lo[0], &t.hi[0]);
  border_row(f, _mm256_add_epi32(rf, f.vw), &t.lo[1], &t.hi[1]);
  return t;
}

// Byte `c` (floor tap) and byte c + 3 (ceil tap) of each lane's 64 bits, as int32 lanes in the
// natural order.
inline void split(const __m256i& lo, const __m256i& hi, int c, __m256i* fl, __m256i* ce) {
  const char z = static_cast<char>(0x80);
  const auto b = [](int i) { return static_cast<char>(i); };
  const __m128i ctrl =
      _mm_setr_epi8(b(c), z, z, z, b(8 + c), z, z, z, b(c + 3), z, z, z, b(11 + c), z, z, z);
  const __m256i k = _mm256_broadcastsi128_si256(ctrl);
  const __m256i a = _mm256_shuffle_epi8(lo, k), bb = _mm256_shuffle_epi8(hi, k);
  *fl = _mm256_unpacklo_epi64(a, bb);
  *ce = _mm256_unpackhi_epi64(a, bb);
}

// v = 2·u8 − 255 of a tap, 0 where the tap is outside the image.
inline __m256i value(__m256i u, __m256i in) {
  return _mm256_and_si256(_mm256_sub_epi32(_mm256_add_epi32(u, u), _mm256_set1_epi32(255)), in);
}

// a = 5·|K_R − Ĩ_R| + 16·|K_G − Ĩ_G| + 11·|K_B − Ĩ_B| of one label's 8 pixels.
inline __m256i weighted_difference(const Positions& p, const Taps& t, const Frame& f,
                                   const __m256i k[3]) {
  const __m256i ix = _mm256_srai_epi32(p.px, 15), iy = _mm256_srai_epi32(p.py, 15);
  const __m256i in_ff = tap_in(ix, iy, f, p.inb, 0, 0), in_cf = tap_in(ix, iy, f, p.inb, 1, 0);
  const __m256i in_fc = tap_in(ix, iy, f, p.inb, 0, 1), in_cc = tap_in(ix, iy, f, p.inb, 1, 1);
  const __m256i one_q15 = _mm256_set1_epi32(1 << 15), frac = _mm256_set1_epi32((1 << 15) - 1);
  const __m256i wx = _mm256_sub_epi32(one_q15, _mm256_and_si256(p.px, frac));
  const __m256i wy = _mm256_sub_epi32(one_q15, _mm256_and_si256(p.py, frac));
  __m256i d[3];
  for (int c = 0; c < 3; ++c) {
    __m256i ff, cf, fc, cc;
    split(t.lo[0], t.hi[0], c, &ff, &cf);
    split(t.lo[1], t.hi[1], c, &fc, &cc);
    // Lanes without inb sampled nothing: their Ĩ is 0, as in the reference.
    const __m256i i = _mm256_and_si256(
        lerp_q10(wx, wy, value(ff, in_ff), value(cf, in_cf), value(fc, in_fc), value(cc, in_cc)),
        p.inb);
    d[c] = _mm256_abs_epi32(_mm256_sub_epi32(k[c], i));
  }
  return _mm256_add_epi32(
      _mm256_add_epi32(_mm256_mullo_epi32(d[0], _mm256_set1_epi32(5)), _mm256_slli_epi32(d[1], 4)),
      _mm256_mullo_epi32(d[2], _mm256_set1_epi32(11)));
}

// The fast path of one label's 8 pixels, taken when every lane that samples inside the image
// has all four taps in it (ix in 0..w-3, iy in 0..h-2: nothing to clamp; ix <= w-3 keeps the
// 8-byte loads of the last row inside the frame). Lanes that sample nothing have p = 0
// (positions()), so they load from offset 0 and their Ĩ is masked to 0, as in the reference. The
// two tap rows are loaded as 64 bits per lane (pixels ix and ix + 1, RGB) and each channel's two
// taps are shuffled into one dword X = u_ff | u_cf << 16, so that one pmaddwd gives the
// horizontal pass exactly:
//   top = 2^15·v_ff + ux·(v_cf − v_ff) = (ux·(u_cf − u_ff))·2 + u_ff·2^16 − 255·2^15
// with v = 2u − 255 and ux = p_x mod 2^15 (pmaddwd of X with the pair (−ux, ux)); the vertical
// pass 2^15·top7 + uy·(bot7 − top7) is one pmaddwd of the pair (bot7, top7) with (uy, −uy)
// (|top7|, |bot7| <= 255·2^7 fit int16; the sum stays below 2^31).
inline bool all_taps_inside(const Positions& p, const Warp& wp) {
  const __m256i minus_one = _mm256_set1_epi32(-1);
  const __m256i ok = _mm256_and_si256(
      _mm256_and_si256(_mm256_cmpgt_epi32(p.px, minus_one), _mm256_cmpgt_epi32(p.py, minus_one)),
      _mm256_and_si256(_mm256_cmpgt_epi32(wp.hi_x, p.px), _mm256_cmpgt_epi32(wp.inside_y, p.py)));
  return _mm256_movemask_epi8(ok) == -1;
}

// Both taps of channel c of the 8 lanes of one row, X = u_ff | u_cf << 16, from the loaded
// 64-bit rows in the lane order 0 1 4 5 | 2 3 6 7.
inline __m256i tap_pair(__m256i lo, __m256i hi, int c) {
  const char z = static_cast<char>(0x80);
  const auto b = [](int i) { return static_cast<char>(i); };
  const __m128i ctrl =
      _mm_setr_epi8(b(c), z, b(c + 3), z, b(8 + c), z, b(11 + c), z, z, z, z, z, z, z, z, z);
  const __m256i k = _mm256_broadcastsi128_si256(ctrl);
  return _mm256_unpacklo_epi64(_mm256_shuffle_epi8(lo, k), _mm256_shuffle_epi8(hi, k));
}

// (top + 128) >> 8 of one row: the Q7 horizontal pass.
inline __m256i horizontal_q7(__m256i x, __m256i wh) {
  const __m256i m = _mm256_madd_epi16(x, wh);
  const __m256i top = _mm256_add_epi32(_mm256_add_epi32(m, m), _mm256_slli_epi32(x, 16));
  return _mm256_srai_epi32(_mm256_add_epi32(top, _mm256_set1_epi32(128 - 255 * (1 << 15))), 8);
}

// The two tap rows of the 8 lanes: 64 bits at byte 3·(iy·w + ix) of the frame and of the row
// below, in the lane order 0 1 4 5 | 2 3 6 7 of tap_pair.
inline void load_tap_rows(const Frame& f, __m256i off, __m256i rows[2][2]) {
  alignas(32) int32_t o[kLanes];
  _mm256_store_si256(reinterpret_cast<__m256i*>(o), off);
  load_lanes(f.data, o, &rows[0][0], &rows[0][1]);
  load_lanes(f.data + f.row_bytes, o, &rows[1][0], &rows[1][1]);
}

inline __m256i weighted_difference_inside(const Positions& p, const Frame& f, const __m256i k[3]) {
  const __m256i ix = _mm256_srai_epi32(p.px, 15), iy = _mm256_srai_epi32(p.py, 15);
  const __m256i idx = _mm256_add_epi32(_mm256_mullo_epi32(iy, f.vw), ix);
  __m256i rows[2][2];
  load_tap_rows(f, _mm256_add_epi32(idx, _mm256_add_epi32(idx, idx)), rows);
  const __m256i frac = _mm256_set1_epi32((1 << 15) - 1), low16 = _mm256_set1_epi32(0xffff);
  const __m256i ux = _mm256_and_si256(p.px, frac), uy = _mm256_and_si256(p.py, frac);
  const __m256i zero = _mm256_setzero_si256();
  const __m256i wh = _mm256_or_si256(_mm256_slli_epi32(ux, 16),
                                     _mm256_and_si256(_mm256_sub_epi32(zero, ux), low16));
  const __m256i wv = _mm256_or_si256(uy, _mm256_slli_epi32(_mm256_sub_epi32(zero, uy), 16));
  __m256i d[3];
  for (int c = 0; c < 3; ++c) {
    const __m256i top7 = horizontal_q7(tap_pair(rows[0][0], rows[0][1], c), wh);
    const __m256i bot7 = horizontal_q7(tap_pair(rows[1][0], rows[1][1], c), wh);
    const __m256i pair = _mm256_blend_epi16(bot7, _mm256_slli_epi32(top7, 16), 0xAA);
    const __m256i v = _mm256_add_epi32(_mm256_madd_epi16(pair, wv), _mm256_slli_epi32(top7, 15));
    const __m256i i = _mm256_and_si256(
        _mm256_srai_epi32(_mm256_add_epi32(v, _mm256_set1_epi32(2048)), 12), p.inb);
    d[c] = _mm256_abs_epi32(_mm256_sub_epi32(k[c], i));
  }
  return _mm256_add_epi32(
      _mm256_add_epi32(_mm256_mullo_epi32(d[0], _mm256_set1_epi32(5)), _mm256_slli_epi32(d[1], 4)),
      _mm256_mullo_epi32(d[2], _mm256_set1_epi32(11)));
}

// Pass 1 of one label: the float32 warp, the Q15 positions and the masks.
inline Positions positions(const CostVolumeRowArgs& g, const Warp& wp, int32_t l, __m256 b,
                           __m256i active, __m256 xu, __m256 xv, __m256 xd) {
  const __m256 zero = _mm256_setzero_ps(), minus_one = _mm256_set1_ps(-1.0f);
  __m256 cu, cv, cd;
  __m256i ok;
  if (g.base_row != nullptr) {
    const __m256 q = _mm256_mul_ps(b, _mm256_set1_ps(g.lambda[l]));
    ok = _mm256_castps_si256(_mm256_and_ps(_mm256_cmp_ps(q, zero, _CMP_GT_OQ),
                                           _mm256_cmp_ps(q, _mm256_set1_ps(FLT_MAX), _CMP_LE_OQ)));
    ok = _mm256_and_si256(ok, active);
    cu = _mm256_add_ps(wp.vru, _mm256_mul_ps(q, wp.eu3));
    cv = _mm256_add_ps(wp.vrv, _mm256_mul_ps(q, wp.ev3));
    cd = _mm256_add_ps(wp.vrd, _mm256_mul_ps(q, wp.ed3));
  } else {
    const float q = g.lambda[l];
    ok = q > 0.0f && q <= FLT_MAX ? active : _mm256_setzero_si256();
    cu = _mm256_set1_ps(wp.ru + q * g.eu[3]);
    cv = _mm256_set1_ps(wp.rv + q * g.ev[3]);
    cd = _mm256_set1_ps(wp.rd + q * g.ed[3]);
  }
  const __m256 r = _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_add_ps(cd, xd));
  const __m256 sx = _mm256_mul_ps(_mm256_add_ps(cu, xu), r);
  const __m256 sy = _mm256_mul_ps(_mm256_add_ps(cv, xv), r);
  const __m256 inside = _mm256_and_ps(
      _mm256_and_ps(_mm256_cmp_ps(sx, minus_one, _CMP_GT_OQ),
                    _mm256_cmp_ps(sy, minus_one, _CMP_GT_OQ)),
      _mm256_and_ps(_mm256_cmp_ps(sx, wp.fW, _CMP_LT_OQ), _mm256_cmp_ps(sy, wp.fH, _CMP_LT_OQ)));
  Positions p;
  p.inb = _mm256_and_si256(ok, _mm256_castps_si256(inside));
  // Lanes outside inb may hold any value; every use is masked by inb (zeroed here: the fast
  // path loads their taps from offset 0).
  const __m256 q15 = _mm256_set1_ps(32768.0f), half = _mm256_set1_ps(0.5f);
  p.px = _mm256_and_si256(
      p.inb, _mm256_cvttps_epi32(_mm256_floor_ps(_mm256_add_ps(_mm256_mul_ps(sx, q15), half))));
  p.py = _mm256_and_si256(
      p.inb, _mm256_cvttps_epi32(_mm256_floor_ps(_mm256_add_ps(_mm256_mul_ps(sy, q15), half))));
  const __m256i one_q15 = _mm256_set1_epi32(1 << 15);
  const __m256i in_x =
      _mm256_and_si256(_mm256_cmpgt_epi32(p.px, one_q15), _mm256_cmpgt_epi32(wp.hi_x, p.px));
  const __m256i in_y =
      _mm256_and_si256(_mm256_cmpgt_epi32(p.py, one_q15), _mm256_cmpgt_epi32(wp.hi_y, p.py));
  p.valid = _mm256_and_si256(p.inb, _mm256_and_si256(in_x, in_y));
  return p;
}

// Per block of 8 pixels: the warp of every label, the border path's taps of the labels that
// need it, then each label's interpolation (inside path: its loads and interpolation).
// The frame of a row; an image of fewer than 8 bytes is read from `tiny`, a zero-padded copy.
inline Frame make_frame(const CostVolumeRowArgs& g, uint8_t tiny[16]) {
  const int32_t w = g.width, h = g.height;
  Frame f;
  f.data = g.frame;
  f.limit = 3 * w * h - 8;
  if (f.limit < 0) {
    std::memcpy(tiny, g.frame, 3 * static_cast<size_t>(w) * static_cast<size_t>(h));
    f.data = tiny;
    f.limit = 8;
  }
  f.vw = _mm256_set1_epi32(w);
  f.vh = _mm256_set1_epi32(h);
  f.row_bytes = 3 * w;
  return f;
}

// The warp's constants of row g.y and the image bounds.
inline Warp make_warp(const CostVolumeRowArgs& g) {
  const int32_t w = g.width, h = g.height;
  Warp wp;
  const auto fy0 = static_cast<float>(g.y);
  wp.ru = g.eu[0] + fy0 * g.eu[2];
  wp.rv = g.ev[0] + fy0 * g.ev[2];
  wp.rd = g.ed[0] + fy0 * g.ed[2];
  wp.eu3 = _mm256_set1_ps(g.eu[3]);
  wp.ev3 = _mm256_set1_ps(g.ev[3]);
  wp.ed3 = _mm256_set1_ps(g.ed[3]);
  wp.vru = _mm256_set1_ps(wp.ru);
  wp.vrv = _mm256_set1_ps(wp.rv);
  wp.vrd = _mm256_set1_ps(wp.rd);
  wp.fW = _mm256_set1_ps(static_cast<float>(w));
  wp.fH = _mm256_set1_ps(static_cast<float>(h));
  wp.hi_x = _mm256_set1_epi32((w - 2) * (1 << 15));
  wp.hi_y = _mm256_set1_epi32((h - 2) * (1 << 15));
  wp.inside_y = _mm256_set1_epi32((h - 1) * (1 << 15));
  return wp;
}

// One label's 8 pixels: the inside path when every tap is in the frame, else the border path.
inline __m256i label_difference(const Positions& p, const Warp& wp, const Frame& f,
                                const __m256i k[3]) {
  return all_taps_inside(p, wp) ? weighted_difference_inside(p, f, k)
                                : weighted_difference(p, border_taps(p, f), f, k);
}

// The key row of pixels x0 .. x0 + rem − 1 of an L-pixel block in Q10 of v per channel (0 past
// rem; scalar deinterleave, reused by every label) and the narrow band's base (1 past rem and
// for the fixed band).
template <size_t L>
inline void key_block(const CostVolumeRowArgs& g, int32_t x0, int32_t rem, int32_t (&kq)[3][L],
                      float (&bq)[L]) {
  for (size_t j = 0; j < L; ++j) {
    bq[j] = 1.0f;
    kq[0][j] = kq[1][j] = kq[2][j] = 0;
    if (j >= static_cast<size_t>(rem)) continue;
    const size_t x = static_cast<size_t>(x0) + j;
    const uint8_t* kp = g.key_row + 3 * x;
    for (int c = 0; c < 3; ++c) kq[c][j] = (2 * int32_t{kp[c]} - 255) * 1024;
    if (g.base_row != nullptr) bq[j] = g.base_row[x];
  }
}

void sample_row(const CostVolumeRowArgs& g) {
  const int32_t w = g.width, h = g.height, n = g.labels, y = g.y;
  const size_t W = static_cast<size_t>(w);
  alignas(16) uint8_t tiny[16] = {};
  const Frame f = make_frame(g, tiny);
  const Warp wp = make_warp(g);
  const __m256 eu1 = _mm256_set1_ps(g.eu[1]), ev1 = _mm256_set1_ps(g.ev[1]),
               ed1 = _mm256_set1_ps(g.ed[1]);
  const bool row_interior = y >= 2 && y <= h - 3;
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  Positions pos[kMaxLabels];
  Taps taps[kMaxLabels];

  for (int32_t x0 = 0; x0 < w; x0 += kLanes) {
    const int32_t rem = w - x0 < kLanes ? w - x0 : kLanes;
    const __m256i xs = _mm256_add_epi32(_mm256_set1_epi32(x0), lane);
    const __m256i active = _mm256_cmpgt_epi32(_mm256_set1_epi32(w), xs);
    alignas(32) int32_t kq[3][kLanes];
    alignas(32) float bq[kLanes];
    key_block(g, x0, rem, kq, bq);
    __m256i k[3];
    for (int c = 0; c < 3; ++c) k[c] = _mm256_load_si256(reinterpret_cast<const __m256i*>(kq[c]));
    const __m256 b = _mm256_load_ps(bq);
    const __m256 fx0 = _mm256_cvtepi32_ps(xs);
    const __m256 xu = _mm256_mul_ps(fx0, eu1), xv = _mm256_mul_ps(fx0, ev1),
                 xd = _mm256_mul_ps(fx0, ed1);
    __m256i all_valid =
        row_interior ? _mm256_and_si256(in_range(xs, 2, w - 3), active) : _mm256_setzero_si256();
    for (int32_t l = 0; l < n; ++l) {
      pos[l] = positions(g, wp, l, b, active, xu, xv, xd);
      all_valid = _mm256_and_si256(all_valid, pos[l].valid);
    }
    bool inside[kMaxLabels];
    for (int32_t l = 0; l < n; ++l) {
      inside[l] = all_taps_inside(pos[l], wp);
      if (!inside[l]) taps[l] = border_taps(pos[l], f);
    }
    for (int32_t l = 0; l < n; ++l) {
      const __m256i a = inside[l] ? weighted_difference_inside(pos[l], f, k)
                                  : weighted_difference(pos[l], taps[l], f, k);
      uint32_t* dst = g.a + static_cast<size_t>(l) * W + static_cast<size_t>(x0);
      if (rem == kLanes) {
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), a);
      } else {
        alignas(32) uint32_t tmp[kLanes];
        _mm256_store_si256(reinterpret_cast<__m256i*>(tmp), a);
        std::memcpy(dst, tmp, static_cast<size_t>(rem) * sizeof(uint32_t));
      }
    }
    alignas(32) int32_t mv[kLanes];
    _mm256_store_si256(reinterpret_cast<__m256i*>(mv), all_valid);
    for (int j = 0; j < rem; ++j) g.mask[x0 + j] = mv[j] != 0 ? 1 : 0;
  }
}

}  // namespace
}  // namespace DEEPTAM_CV_NS
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_X86_COST_VOLUME_ROW_CORE_AVX2_H_
