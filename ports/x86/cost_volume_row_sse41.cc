// cost_volume_row_sse41: the mapper's cost-volume sampling row
// (lib/kernels/params/cost_volume_row.h), SSE4.1, 4 pixels of one label per step, the taps as
// 32-bit scalar loads per lane, then the row's box / confidence / aggregation
// (cost_volume_accumulate_row, compiled here with SSE4.1). Layouts: key row and frame u8 RGB
// interleaved; a label-major uint32 [labels][w]; mask u8 [w]. supports(): every row the
// reference takes. Workspace: none (stack only). Float32: the reference's warp expression in every
// lane (mul, add, one divps), compiled without FMA contraction (ports/CMakeLists.txt). Integer
// sampling uses wx·a + (2^15 − wx)·b = wx·(a − b) + 2^15·b (exact). Matches
// cost_volume_row_reference bit for bit.
#include <smmintrin.h>

#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace ports {
namespace sse41 {
namespace {

constexpr int kLanes = 4;

inline __m128i in_range(__m128i v, int32_t lo, int32_t hi) {  // lo <= v <= hi
  return _mm_and_si128(_mm_cmpgt_epi32(v, _mm_set1_epi32(lo - 1)),
                       _mm_cmpgt_epi32(_mm_set1_epi32(hi + 1), v));
}

// Q10 of one channel: ((wy·(top7 − bot7) + 2^15·bot7) + 2048) >> 12 with top7, bot7 the
// rounded Q7 horizontal passes.
inline __m128i lerp_q10(__m128i wx, __m128i wy, __m128i ff, __m128i cf, __m128i fc, __m128i cc) {
  const __m128i r128 = _mm_set1_epi32(128);
  const __m128i top =
      _mm_add_epi32(_mm_mullo_epi32(wx, _mm_sub_epi32(ff, cf)), _mm_slli_epi32(cf, 15));
  const __m128i bot =
      _mm_add_epi32(_mm_mullo_epi32(wx, _mm_sub_epi32(fc, cc)), _mm_slli_epi32(cc, 15));
  const __m128i top7 = _mm_srai_epi32(_mm_add_epi32(top, r128), 8);
  const __m128i bot7 = _mm_srai_epi32(_mm_add_epi32(bot, r128), 8);
  const __m128i v =
      _mm_add_epi32(_mm_mullo_epi32(wy, _mm_sub_epi32(top7, bot7)), _mm_slli_epi32(bot7, 15));
  return _mm_srai_epi32(_mm_add_epi32(v, _mm_set1_epi32(2048)), 12);
}

// 32 bits at byte 3·idx of the frame for the lanes of `in` (0 elsewhere); the last pixel is read
// from one byte earlier and shifted, so nothing past the image is touched.
inline __m128i gather_px(const uint8_t* frame, __m128i idx, __m128i in, __m128i last) {
  const __m128i is_last = _mm_cmpeq_epi32(idx, last);
  const __m128i off =
      _mm_and_si128(_mm_add_epi32(_mm_add_epi32(idx, _mm_add_epi32(idx, idx)), is_last), in);
  alignas(16) int32_t o[kLanes], lastv[kLanes];
  alignas(16) uint32_t px[kLanes];
  _mm_store_si128(reinterpret_cast<__m128i*>(o), off);
  _mm_store_si128(reinterpret_cast<__m128i*>(lastv), is_last);
  for (int j = 0; j < kLanes; ++j) {
    uint32_t v;
    std::memcpy(&v, frame + o[j], sizeof v);  // masked-off lanes read byte 0 (always there)
    px[j] = lastv[j] != 0 ? v >> 8 : v;
  }
  return _mm_and_si128(_mm_load_si128(reinterpret_cast<const __m128i*>(px)), in);
}

// v = 2·u8 − 255 of byte `c` of each lane, 0 where the tap is outside the image.
inline __m128i tap(__m128i px, int c, __m128i in) {
  const __m128i u = _mm_and_si128(_mm_srli_epi32(px, 8 * c), _mm_set1_epi32(0xff));
  return _mm_and_si128(_mm_sub_epi32(_mm_add_epi32(u, u), _mm_set1_epi32(255)), in);
}

inline __m128i weighted_abs(__m128i k, __m128i i, int weight) {
  const __m128i d = _mm_abs_epi32(_mm_sub_epi32(k, i));
  return _mm_mullo_epi32(d, _mm_set1_epi32(weight));
}

void sample_row(const CostVolumeRowArgs& g) {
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
  const __m128i last = _mm_set1_epi32(frame == tiny ? -1 : w * h - 1);
  const __m128i vw = _mm_set1_epi32(w);
  const __m128 one = _mm_set1_ps(1.0f), half = _mm_set1_ps(0.5f);
  const __m128 zero = _mm_setzero_ps(), minus_one = _mm_set1_ps(-1.0f);
  const __m128 fmax = _mm_set1_ps(FLT_MAX);
  const __m128 fW = _mm_set1_ps(static_cast<float>(w)), fH = _mm_set1_ps(static_cast<float>(h));
  const __m128 q15 = _mm_set1_ps(32768.0f);
  const __m128i one_q15 = _mm_set1_epi32(1 << 15), frac_mask = _mm_set1_epi32((1 << 15) - 1);
  const __m128i hi_x = _mm_set1_epi32((w - 2) * (1 << 15)),
                hi_y = _mm_set1_epi32((h - 2) * (1 << 15));
  const auto fy0 = static_cast<float>(y);
  const float ru = g.eu[0] + fy0 * g.eu[2], rv = g.ev[0] + fy0 * g.ev[2],
              rd = g.ed[0] + fy0 * g.ed[2];
  const __m128 eu1 = _mm_set1_ps(g.eu[1]), ev1 = _mm_set1_ps(g.ev[1]), ed1 = _mm_set1_ps(g.ed[1]);
  const __m128 eu3 = _mm_set1_ps(g.eu[3]), ev3 = _mm_set1_ps(g.ev[3]), ed3 = _mm_set1_ps(g.ed[3]);
  const __m128 vru = _mm_set1_ps(ru), vrv = _mm_set1_ps(rv), vrd = _mm_set1_ps(rd);
  const bool row_interior = y >= 2 && y <= h - 3;
  const __m128i lane = _mm_setr_epi32(0, 1, 2, 3);

  for (int32_t x0 = 0; x0 < w; x0 += kLanes) {
    const int32_t rem = w - x0 < kLanes ? w - x0 : kLanes;
    const __m128i xs = _mm_add_epi32(_mm_set1_epi32(x0), lane);
    const __m128i active = _mm_cmpgt_epi32(_mm_set1_epi32(w), xs);
    // Key row in Q10 of v, per channel (scalar deinterleave; reused by every label).
    alignas(16) int32_t kq[3][kLanes] = {};
    alignas(16) float bq[kLanes];
    for (int j = 0; j < kLanes; ++j) {
      bq[j] = 1.0f;
      if (j >= rem) continue;
      const uint8_t* kp = g.key_row + 3 * (static_cast<size_t>(x0) + static_cast<size_t>(j));
      for (int c = 0; c < 3; ++c) kq[c][j] = (2 * int32_t{kp[c]} - 255) * 1024;
      if (narrow) bq[j] = g.base_row[x0 + j];
    }
    const __m128i k0 = _mm_load_si128(reinterpret_cast<const __m128i*>(kq[0]));
    const __m128i k1 = _mm_load_si128(reinterpret_cast<const __m128i*>(kq[1]));
    const __m128i k2 = _mm_load_si128(reinterpret_cast<const __m128i*>(kq[2]));
    const __m128 b = _mm_load_ps(bq);
    const __m128 fx0 = _mm_cvtepi32_ps(xs);
    const __m128 xu = _mm_mul_ps(fx0, eu1), xv = _mm_mul_ps(fx0, ev1), xd = _mm_mul_ps(fx0, ed1);
    __m128i all_valid =
        row_interior ? _mm_and_si128(in_range(xs, 2, w - 3), active) : _mm_setzero_si128();
    for (int32_t l = 0; l < n; ++l) {
      __m128 cu, cv, cd;
      __m128i ok;
      if (narrow) {
        const __m128 q = _mm_mul_ps(b, _mm_set1_ps(g.lambda[l]));
        ok = _mm_castps_si128(_mm_and_ps(_mm_cmpgt_ps(q, zero), _mm_cmple_ps(q, fmax)));
        ok = _mm_and_si128(ok, active);
        cu = _mm_add_ps(vru, _mm_mul_ps(q, eu3));
        cv = _mm_add_ps(vrv, _mm_mul_ps(q, ev3));
        cd = _mm_add_ps(vrd, _mm_mul_ps(q, ed3));
      } else {
        const float q = g.lambda[l];
        ok = q > 0.0f && q <= FLT_MAX ? active : _mm_setzero_si128();
        cu = _mm_set1_ps(ru + q * g.eu[3]);
        cv = _mm_set1_ps(rv + q * g.ev[3]);
        cd = _mm_set1_ps(rd + q * g.ed[3]);
      }
      __m128i i0 = _mm_setzero_si128(), i1 = i0, i2 = i0;
      __m128i valid = _mm_setzero_si128();
      if (!_mm_testz_si128(ok, ok)) {
        const __m128 r = _mm_div_ps(one, _mm_add_ps(cd, xd));
        const __m128 sx = _mm_mul_ps(_mm_add_ps(cu, xu), r);
        const __m128 sy = _mm_mul_ps(_mm_add_ps(cv, xv), r);
        const __m128 inside =
            _mm_and_ps(_mm_and_ps(_mm_cmpgt_ps(sx, minus_one), _mm_cmpgt_ps(sy, minus_one)),
                       _mm_and_ps(_mm_cmplt_ps(sx, fW), _mm_cmplt_ps(sy, fH)));
        const __m128i inb = _mm_and_si128(ok, _mm_castps_si128(inside));
        if (!_mm_testz_si128(inb, inb)) {
          // Lanes outside `inb` may hold any value here; every use below is masked by inb.
          const __m128i px = _mm_cvttps_epi32(_mm_floor_ps(_mm_add_ps(_mm_mul_ps(sx, q15), half)));
          const __m128i py = _mm_cvttps_epi32(_mm_floor_ps(_mm_add_ps(_mm_mul_ps(sy, q15), half)));
          const __m128i ix = _mm_srai_epi32(px, 15), iy = _mm_srai_epi32(py, 15);
          const __m128i one_i = _mm_set1_epi32(1);
          const __m128i ixc = _mm_add_epi32(ix, one_i), iyc = _mm_add_epi32(iy, one_i);
          // Both bounds: a position just below w (h) rounds onto index w (h).
          const __m128i fx_in =
              _mm_and_si128(_mm_cmpgt_epi32(ix, _mm_set1_epi32(-1)), _mm_cmpgt_epi32(vw, ix));
          const __m128i fy_in = _mm_and_si128(_mm_cmpgt_epi32(iy, _mm_set1_epi32(-1)),
                                              _mm_cmpgt_epi32(_mm_set1_epi32(h), iy));
          const __m128i cx_in = _mm_cmpgt_epi32(vw, ixc);
          const __m128i cy_in = _mm_cmpgt_epi32(_mm_set1_epi32(h), iyc);
          const __m128i in_x =
              _mm_and_si128(_mm_cmpgt_epi32(px, one_q15), _mm_cmpgt_epi32(hi_x, px));
          const __m128i in_y =
              _mm_and_si128(_mm_cmpgt_epi32(py, one_q15), _mm_cmpgt_epi32(hi_y, py));
          valid = _mm_and_si128(inb, _mm_and_si128(in_x, in_y));
          const __m128i wx = _mm_sub_epi32(one_q15, _mm_and_si128(px, frac_mask));
          const __m128i wy = _mm_sub_epi32(one_q15, _mm_and_si128(py, frac_mask));
          const __m128i in_ff = _mm_and_si128(inb, _mm_and_si128(fx_in, fy_in));
          const __m128i in_cf = _mm_and_si128(inb, _mm_and_si128(cx_in, fy_in));
          const __m128i in_fc = _mm_and_si128(inb, _mm_and_si128(fx_in, cy_in));
          const __m128i in_cc = _mm_and_si128(inb, _mm_and_si128(cx_in, cy_in));
          const __m128i rf = _mm_mullo_epi32(iy, vw), rc = _mm_add_epi32(rf, vw);
          const __m128i p_ff = gather_px(frame, _mm_add_epi32(rf, ix), in_ff, last);
          const __m128i p_cf = gather_px(frame, _mm_add_epi32(rf, ixc), in_cf, last);
          const __m128i p_fc = gather_px(frame, _mm_add_epi32(rc, ix), in_fc, last);
          const __m128i p_cc = gather_px(frame, _mm_add_epi32(rc, ixc), in_cc, last);
          i0 = lerp_q10(wx, wy, tap(p_ff, 0, in_ff), tap(p_cf, 0, in_cf), tap(p_fc, 0, in_fc),
                        tap(p_cc, 0, in_cc));
          i1 = lerp_q10(wx, wy, tap(p_ff, 1, in_ff), tap(p_cf, 1, in_cf), tap(p_fc, 1, in_fc),
                        tap(p_cc, 1, in_cc));
          i2 = lerp_q10(wx, wy, tap(p_ff, 2, in_ff), tap(p_cf, 2, in_cf), tap(p_fc, 2, in_fc),
                        tap(p_cc, 2, in_cc));
          // Lanes without inb sampled nothing: their Ĩ is 0, as in the reference.
          i0 = _mm_and_si128(i0, inb);
          i1 = _mm_and_si128(i1, inb);
          i2 = _mm_and_si128(i2, inb);
        }
      }
      all_valid = _mm_and_si128(all_valid, valid);
      const __m128i a =
          _mm_add_epi32(_mm_add_epi32(weighted_abs(k0, i0, 5),
                                      _mm_slli_epi32(_mm_abs_epi32(_mm_sub_epi32(k1, i1)), 4)),
                        weighted_abs(k2, i2, 11));
      uint32_t* dst = g.a + static_cast<size_t>(l) * W + static_cast<size_t>(x0);
      if (rem == kLanes) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), a);
      } else {
        alignas(16) uint32_t tmp[kLanes];
        _mm_store_si128(reinterpret_cast<__m128i*>(tmp), a);
        std::memcpy(dst, tmp, static_cast<size_t>(rem) * sizeof(uint32_t));
      }
    }
    alignas(16) int32_t mv[kLanes];
    _mm_store_si128(reinterpret_cast<__m128i*>(mv), all_valid);
    for (int j = 0; j < rem; ++j) g.mask[x0 + j] = mv[j] != 0 ? 1 : 0;
  }
}

}  // namespace

Status cost_volume_row_sse41(const KernelCall& call) {
  const CostVolumeRowArgs& g = cost_volume_row_args(call);
  if (g.a != nullptr) sample_row(g);
  if (g.num != nullptr) cost_volume_accumulate_row(g);
  return Status::kOk;
}

}  // namespace sse41
}  // namespace ports
}  // namespace deeptam
