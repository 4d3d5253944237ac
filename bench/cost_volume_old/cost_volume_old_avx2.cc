// The AVX2 cost-volume row as it was before issue #25 (bench/cost_volume_old/cost_volume_old.cc
// says why it is kept), AVX2, 8 pixels of one label per step (x outer, labels
// inner, so the key row and the pixel ray are loaded once per 8 pixels). Layouts: key row and frame
// u8 RGB interleaved; a label-major uint32 [labels][w]; mask u8 [w]. supports(): every row the
// reference takes. Workspace: none (stack only). Float32: the reference's operations in its order,
// compiled without FMA contraction (ports/CMakeLists.txt), so sample positions and mask decisions
// are bit-identical; the 4 taps are masked gathers (masked-off lanes read nothing). Integer
// sampling uses wx·a + (2^15 − wx)·b = wx·(a − b) + 2^15·b (exact). Matches
// cost_volume_row_reference (and so lib/kernels/requant.h downstream) bit for bit.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "bench/cost_volume_old/cost_volume_old.h"

namespace deeptam {
namespace bench_old {
namespace {

constexpr int kLanes = 8;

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

// 32 bits at byte 3·idx of the frame for the lanes of `in` (0 elsewhere); the last pixel is read
// from one byte earlier and shifted, so nothing past the image is touched.
inline __m256i gather_px(const uint8_t* frame, __m256i idx, __m256i in, __m256i last) {
  const __m256i is_last = _mm256_cmpeq_epi32(idx, last);
  const __m256i off = _mm256_add_epi32(_mm256_add_epi32(idx, _mm256_add_epi32(idx, idx)), is_last);
  const __m256i raw = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(),
                                                  reinterpret_cast<const int*>(frame), off, in, 1);
  return _mm256_srlv_epi32(raw, _mm256_and_si256(is_last, _mm256_set1_epi32(8)));
}

// v = 2·u8 − 255 of byte `c` of each lane, 0 where the tap is outside the image.
inline __m256i tap(__m256i px, int c, __m256i in) {
  const __m256i u = _mm256_and_si256(_mm256_srli_epi32(px, 8 * c), _mm256_set1_epi32(0xff));
  return _mm256_and_si256(_mm256_sub_epi32(_mm256_add_epi32(u, u), _mm256_set1_epi32(255)), in);
}

inline __m256i weighted_abs(__m256i k, __m256i i, int weight) {
  const __m256i d = _mm256_abs_epi32(_mm256_sub_epi32(k, i));
  return _mm256_mullo_epi32(d, _mm256_set1_epi32(weight));
}

}  // namespace

Status old_row_avx2(const OldRowArgs& g) {
  const int32_t w = g.width, h = g.height, n = g.labels, y = g.y;
  const bool narrow = g.base_row != nullptr;
  const size_t W = static_cast<size_t>(w);
  // A 1-pixel image has no byte before its last pixel: gather from a padded copy of it (then
  // no lane takes the last-pixel path).
  alignas(16) uint8_t tiny[8] = {};
  const uint8_t* frame = g.frame;
  if (static_cast<int64_t>(w) * h < 2) {
    std::memcpy(tiny, g.frame, 3);
    frame = tiny;
  }
  const __m256i last = _mm256_set1_epi32(frame == tiny ? -1 : w * h - 1);
  const __m256i vw = _mm256_set1_epi32(w);
  const __m256 one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
  const __m256 zero = _mm256_setzero_ps(), minus_one = _mm256_set1_ps(-1.0f);
  const __m256 inf = _mm256_set1_ps(__builtin_inff());
  const __m256 fW = _mm256_set1_ps(static_cast<float>(w)),
               fH = _mm256_set1_ps(static_cast<float>(h));
  const __m256 q15 = _mm256_set1_ps(32768.0f);
  const auto fy0 = static_cast<float>(y);
  const __m256 vfy0 = _mm256_set1_ps(fy0), vcy_px = _mm256_set1_ps(fy0 + 0.5f);
  const __m256 ny = _mm256_set1_ps((fy0 + 0.5f - g.cy) * g.inv_fy);
  const __m256 cx = _mm256_set1_ps(g.cx), cy = _mm256_set1_ps(g.cy);
  const __m256 fx = _mm256_set1_ps(g.fx), fy = _mm256_set1_ps(g.fy),
               inv_fx = _mm256_set1_ps(g.inv_fx);
  __m256 R[9];
  for (int i = 0; i < 9; ++i) R[i] = _mm256_set1_ps(g.r[i]);
  const __m256 t0 = _mm256_set1_ps(g.t[0]), t1 = _mm256_set1_ps(g.t[1]),
               t2 = _mm256_set1_ps(g.t[2]);
  const bool row_interior = y >= 2 && y <= h - 3;
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);

  for (int32_t x0 = 0; x0 < w; x0 += kLanes) {
    const int32_t rem = w - x0 < kLanes ? w - x0 : kLanes;
    const __m256i xs = _mm256_add_epi32(_mm256_set1_epi32(x0), lane);
    const __m256i active = _mm256_cmpgt_epi32(_mm256_set1_epi32(w), xs);
    // Key row in Q10 of v, per channel (scalar deinterleave; reused by every label).
    alignas(32) int32_t kq[3][kLanes] = {};
    alignas(32) float bq[kLanes];
    for (int j = 0; j < kLanes; ++j) {
      bq[j] = 1.0f;
      if (j >= rem) continue;
      const uint8_t* kp = g.key_row + 3 * (static_cast<size_t>(x0) + static_cast<size_t>(j));
      for (int c = 0; c < 3; ++c) kq[c][j] = (2 * int32_t{kp[c]} - 255) * 1024;
      if (narrow) bq[j] = g.base_row[x0 + j];
    }
    const __m256i k0 = _mm256_load_si256(reinterpret_cast<const __m256i*>(kq[0]));
    const __m256i k1 = _mm256_load_si256(reinterpret_cast<const __m256i*>(kq[1]));
    const __m256i k2 = _mm256_load_si256(reinterpret_cast<const __m256i*>(kq[2]));
    const __m256 b = _mm256_load_ps(bq);
    const __m256 fx0 = _mm256_cvtepi32_ps(xs);
    const __m256 nx = _mm256_mul_ps(_mm256_sub_ps(_mm256_add_ps(fx0, half), cx), inv_fx);
    const __m256 vcx_px = _mm256_add_ps(fx0, half);
    __m256i all_valid =
        row_interior ? _mm256_and_si256(in_range(xs, 2, w - 3), active) : _mm256_setzero_si256();
    for (int32_t l = 0; l < n; ++l) {
      __m256 d;
      __m256i ok;
      if (narrow) {
        d = _mm256_div_ps(one, _mm256_mul_ps(b, _mm256_set1_ps(g.lambda[l])));
        ok = _mm256_castps_si256(
            _mm256_and_ps(_mm256_cmp_ps(d, zero, _CMP_GT_OQ), _mm256_cmp_ps(d, inf, _CMP_LT_OQ)));
        ok = _mm256_and_si256(ok, active);
      } else {
        d = _mm256_set1_ps(g.depth[l]);
        ok = g.depth_ok[l] != 0 ? active : _mm256_setzero_si256();
      }
      __m256i i0 = _mm256_setzero_si256(), i1 = i0, i2 = i0;
      __m256i valid = _mm256_setzero_si256();
      if (!_mm256_testz_si256(ok, ok)) {
        // geometry::detail::project_pixel, operation for operation.
        const __m256 X0 = _mm256_mul_ps(d, nx), X1 = _mm256_mul_ps(d, ny), X2 = d;
        const __m256 Y0 = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(R[0], X0),
                          _mm256_add_ps(_mm256_mul_ps(R[1], X1), _mm256_mul_ps(R[2], X2))),
            t0);
        const __m256 Y1 = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(R[3], X0),
                          _mm256_add_ps(_mm256_mul_ps(R[4], X1), _mm256_mul_ps(R[5], X2))),
            t1);
        const __m256 Y2 = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(R[6], X0),
                          _mm256_add_ps(_mm256_mul_ps(R[7], X1), _mm256_mul_ps(R[8], X2))),
            t2);
        const __m256 u = _mm256_add_ps(_mm256_mul_ps(fx, _mm256_div_ps(Y0, Y2)), cx);
        const __m256 v = _mm256_add_ps(_mm256_mul_ps(fy, _mm256_div_ps(Y1, Y2)), cy);
        const __m256 sx = _mm256_add_ps(fx0, _mm256_sub_ps(u, vcx_px));
        const __m256 sy = _mm256_add_ps(vfy0, _mm256_sub_ps(v, vcy_px));
        const __m256 inside = _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps(sx, minus_one, _CMP_GT_OQ),
                          _mm256_cmp_ps(sy, minus_one, _CMP_GT_OQ)),
            _mm256_and_ps(_mm256_cmp_ps(sx, fW, _CMP_LT_OQ), _mm256_cmp_ps(sy, fH, _CMP_LT_OQ)));
        const __m256i inb = _mm256_and_si256(ok, _mm256_castps_si256(inside));
        if (!_mm256_testz_si256(inb, inb)) {
          // Lanes outside `inb` may hold any float here; every use below is masked by inb.
          const __m256i ix = _mm256_cvttps_epi32(_mm256_floor_ps(sx));
          const __m256i iy = _mm256_cvttps_epi32(_mm256_floor_ps(sy));
          const __m256i one_i = _mm256_set1_epi32(1);
          const __m256i ixc = _mm256_add_epi32(ix, one_i), iyc = _mm256_add_epi32(iy, one_i);
          const __m256 dx = _mm256_sub_ps(_mm256_cvtepi32_ps(ixc), sx);
          const __m256 dy = _mm256_sub_ps(_mm256_cvtepi32_ps(iyc), sy);
          const __m256i fx_in = _mm256_cmpgt_epi32(ix, _mm256_set1_epi32(-1));
          const __m256i fy_in = _mm256_cmpgt_epi32(iy, _mm256_set1_epi32(-1));
          const __m256i cx_in = _mm256_cmpgt_epi32(vw, ixc);
          const __m256i cy_in = _mm256_cmpgt_epi32(_mm256_set1_epi32(h), iyc);
          // interior() of each tap (it implies the tap is in the image).
          const __m256i col_f = in_range(ix, 2, w - 3), col_c = in_range(ixc, 2, w - 3);
          const __m256i row_f = in_range(iy, 2, h - 3), row_c = in_range(iyc, 2, h - 3);
          const __m256 m_ff =
              _mm256_and_ps(_mm256_castsi256_ps(_mm256_and_si256(col_f, row_f)), one);
          const __m256 m_cc =
              _mm256_and_ps(_mm256_castsi256_ps(_mm256_and_si256(col_c, row_c)), one);
          const __m256 m_fc =
              _mm256_and_ps(_mm256_castsi256_ps(_mm256_and_si256(col_f, row_c)), one);
          const __m256 m_cf =
              _mm256_and_ps(_mm256_castsi256_ps(_mm256_and_si256(col_c, row_f)), one);
          const __m256 omdx = _mm256_sub_ps(one, dx), omdy = _mm256_sub_ps(one, dy);
          const __m256 m = _mm256_add_ps(
              _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(dx, dy), m_ff),
                                          _mm256_mul_ps(_mm256_mul_ps(omdx, omdy), m_cc)),
                            _mm256_mul_ps(_mm256_mul_ps(dx, omdy), m_fc)),
              _mm256_mul_ps(_mm256_mul_ps(omdx, dy), m_cf));
          valid = _mm256_and_si256(inb, _mm256_castps_si256(_mm256_cmp_ps(m, zero, _CMP_NEQ_UQ)));
          const __m256i wx = _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(dx, q15), half));
          const __m256i wy = _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(dy, q15), half));
          const __m256i in_ff = _mm256_and_si256(inb, _mm256_and_si256(fx_in, fy_in));
          const __m256i in_cf = _mm256_and_si256(inb, _mm256_and_si256(cx_in, fy_in));
          const __m256i in_fc = _mm256_and_si256(inb, _mm256_and_si256(fx_in, cy_in));
          const __m256i in_cc = _mm256_and_si256(inb, _mm256_and_si256(cx_in, cy_in));
          const __m256i rf = _mm256_mullo_epi32(iy, vw), rc = _mm256_add_epi32(rf, vw);
          const __m256i p_ff = gather_px(frame, _mm256_add_epi32(rf, ix), in_ff, last);
          const __m256i p_cf = gather_px(frame, _mm256_add_epi32(rf, ixc), in_cf, last);
          const __m256i p_fc = gather_px(frame, _mm256_add_epi32(rc, ix), in_fc, last);
          const __m256i p_cc = gather_px(frame, _mm256_add_epi32(rc, ixc), in_cc, last);
          i0 = lerp_q10(wx, wy, tap(p_ff, 0, in_ff), tap(p_cf, 0, in_cf), tap(p_fc, 0, in_fc),
                        tap(p_cc, 0, in_cc));
          i1 = lerp_q10(wx, wy, tap(p_ff, 1, in_ff), tap(p_cf, 1, in_cf), tap(p_fc, 1, in_fc),
                        tap(p_cc, 1, in_cc));
          i2 = lerp_q10(wx, wy, tap(p_ff, 2, in_ff), tap(p_cf, 2, in_cf), tap(p_fc, 2, in_fc),
                        tap(p_cc, 2, in_cc));
          // Lanes without inb sampled nothing: their Ĩ is 0, as in the reference.
          i0 = _mm256_and_si256(i0, inb);
          i1 = _mm256_and_si256(i1, inb);
          i2 = _mm256_and_si256(i2, inb);
        }
      }
      all_valid = _mm256_and_si256(all_valid, valid);
      const __m256i a = _mm256_add_epi32(
          _mm256_add_epi32(weighted_abs(k0, i0, 5),
                           _mm256_slli_epi32(_mm256_abs_epi32(_mm256_sub_epi32(k1, i1)), 4)),
          weighted_abs(k2, i2, 11));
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
  return Status::kOk;
}

}  // namespace bench_old
}  // namespace deeptam
