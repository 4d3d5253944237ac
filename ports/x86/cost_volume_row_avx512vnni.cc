// cost_volume_row_avx512vnni: the mapper's cost-volume sampling row
// (lib/kernels/params/cost_volume_row.h) for AVX-512 hosts, 16 pixels of one label per step,
// then the row's box / confidence / aggregation (cost_volume_accumulate_row, compiled here with
// the AVX-512 flags). Same layouts, float expressions and integer arithmetic as
// cost_volume_row_avx2 (ports/x86/cost_volume_row_core_avx2.h), so the bytes are the reference's.
//
// Window path (needs AVX-512 VBMI, checked at run time): when every tap of a label's 16 pixels
// lies inside the frame (the AVX2 inside path's rule), their floor columns span at most 20
// pixels and their floor rows at most two, the taps are not loaded lane by lane: the 64 bytes
// (21 RGB pixels) from the leftmost floor column of rows iy0, iy0 + 1 (and iy0 + 2 when the rows
// differ) are loaded once, and one vpermt2b per channel and tap row picks each lane's two taps
// u_ff | u_cf << 16 (byte 3·(ix − ix0) + c + 64·(iy − iy0) of the register pair; odd bytes
// zeroed), which is the dword the AVX2 inside path builds with its 64-bit loads and shuffles.
// The horizontal and vertical passes are then that path's pmaddwd arithmetic on 16 lanes. Every
// other label vector (border taps, wide spans) and every row on a CPU without VBMI runs the
// AVX2 paths, 8 lanes at a time, on the same positions. Workspace: none (stack only).
#define DEEPTAM_CV_NS avx512vnni
#include "ports/cpu/port_kernels.h"
#include "ports/x86/cost_volume_row_core_avx2.h"

namespace deeptam {
namespace ports {
namespace avx512vnni {
namespace {

#define DEEPTAM_VBMI __attribute__((target("avx512vbmi")))

constexpr int kLanes16 = 16;

// Q15 sample positions of one label's 16 pixels (positions() of the AVX2 path on 16 lanes).
struct Positions16 {
  __m512i px, py;
  __mmask16 inb, valid;
};

struct Warp16 {
  __m512 eu3, ev3, ed3, vru, vrv, vrd, fW, fH;
  __m512i hi_x, hi_y, inside_y;
};

// make_warp()'s vector constants in 16 lanes (each 8-lane vector holds one value).
Warp16 widen(const Warp& w8) {
  const auto f = [](__m256 v) {
    return _mm512_castsi512_ps(_mm512_broadcast_i64x4(_mm256_castps_si256(v)));
  };
  Warp16 w;
  w.eu3 = f(w8.eu3);
  w.ev3 = f(w8.ev3);
  w.ed3 = f(w8.ed3);
  w.vru = f(w8.vru);
  w.vrv = f(w8.vrv);
  w.vrd = f(w8.vrd);
  w.fW = f(w8.fW);
  w.fH = f(w8.fH);
  w.hi_x = _mm512_broadcast_i64x4(w8.hi_x);
  w.hi_y = _mm512_broadcast_i64x4(w8.hi_y);
  w.inside_y = _mm512_broadcast_i64x4(w8.inside_y);
  return w;
}

inline Positions16 positions16(const CostVolumeRowArgs& g, const Warp& w8, const Warp16& wp,
                               int32_t l, __m512 b, __mmask16 active, __m512 xu, __m512 xv,
                               __m512 xd) {
  const __m512 zero = _mm512_setzero_ps(), minus_one = _mm512_set1_ps(-1.0f);
  __m512 cu, cv, cd;
  __mmask16 ok;
  if (g.base_row != nullptr) {
    const __m512 q = _mm512_mul_ps(b, _mm512_set1_ps(g.lambda[l]));
    ok = _mm512_cmp_ps_mask(q, zero, _CMP_GT_OQ) &
         _mm512_cmp_ps_mask(q, _mm512_set1_ps(FLT_MAX), _CMP_LE_OQ) & active;
    cu = _mm512_add_ps(wp.vru, _mm512_mul_ps(q, wp.eu3));
    cv = _mm512_add_ps(wp.vrv, _mm512_mul_ps(q, wp.ev3));
    cd = _mm512_add_ps(wp.vrd, _mm512_mul_ps(q, wp.ed3));
  } else {
    const float q = g.lambda[l];
    ok = q > 0.0f && q <= FLT_MAX ? active : __mmask16{0};
    cu = _mm512_set1_ps(w8.ru + q * g.eu[3]);
    cv = _mm512_set1_ps(w8.rv + q * g.ev[3]);
    cd = _mm512_set1_ps(w8.rd + q * g.ed[3]);
  }
  const __m512 r = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_add_ps(cd, xd));
  const __m512 sx = _mm512_mul_ps(_mm512_add_ps(cu, xu), r);
  const __m512 sy = _mm512_mul_ps(_mm512_add_ps(cv, xv), r);
  const __mmask16 inside = _mm512_cmp_ps_mask(sx, minus_one, _CMP_GT_OQ) &
                           _mm512_cmp_ps_mask(sy, minus_one, _CMP_GT_OQ) &
                           _mm512_cmp_ps_mask(sx, wp.fW, _CMP_LT_OQ) &
                           _mm512_cmp_ps_mask(sy, wp.fH, _CMP_LT_OQ);
  Positions16 p;
  p.inb = ok & inside;
  const __m512 q15 = _mm512_set1_ps(32768.0f), half = _mm512_set1_ps(0.5f);
  constexpr int kFloor = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;
  p.px = _mm512_maskz_cvttps_epi32(
      p.inb, _mm512_roundscale_ps(_mm512_add_ps(_mm512_mul_ps(sx, q15), half), kFloor));
  p.py = _mm512_maskz_cvttps_epi32(
      p.inb, _mm512_roundscale_ps(_mm512_add_ps(_mm512_mul_ps(sy, q15), half), kFloor));
  const __m512i one_q15 = _mm512_set1_epi32(1 << 15);
  p.valid = p.inb & _mm512_cmpgt_epi32_mask(p.px, one_q15) &
            _mm512_cmpgt_epi32_mask(wp.hi_x, p.px) & _mm512_cmpgt_epi32_mask(p.py, one_q15) &
            _mm512_cmpgt_epi32_mask(wp.hi_y, p.py);
  return p;
}

// Lanes 8h .. 8h + 7 as the AVX2 path's Positions (masks as all-ones lanes).
Positions half_of(const Positions16& p, int h) {
  const __m256i ones = _mm256_set1_epi32(-1);
  const auto m = [h](__mmask16 k) { return static_cast<__mmask8>(h == 0 ? k : k >> 8); };
  Positions q;
  q.px = h == 0 ? _mm512_castsi512_si256(p.px) : _mm512_extracti64x4_epi64(p.px, 1);
  q.py = h == 0 ? _mm512_castsi512_si256(p.py) : _mm512_extracti64x4_epi64(p.py, 1);
  q.inb = _mm256_maskz_mov_epi32(m(p.inb), ones);
  q.valid = _mm256_maskz_mov_epi32(m(p.valid), ones);
  return q;
}

// The 64 frame bytes from byte `off` (fewer at the end of the frame: the rest read as 0, and
// nothing past the frame is touched).
DEEPTAM_VBMI inline __m512i window(const Frame& f, int64_t off, int64_t total) {
  const int64_t n = total - off;
  if (n >= 64) return _mm512_loadu_si512(f.data + off);  // a plain load: masked ones are slower
  if (n <= 0) return _mm512_setzero_si512();
  return _mm512_maskz_loadu_epi8((__mmask64{1} << n) - 1, f.data + off);
}

inline __m512i times3(__m512i v) { return _mm512_add_epi32(_mm512_add_epi32(v, v), v); }

// (top + 128) >> 8 of one row, 16 lanes (horizontal_q7 of the AVX2 path).
DEEPTAM_VBMI inline __m512i horizontal_q7_16(__m512i x, __m512i wh) {
  const __m512i m = _mm512_madd_epi16(x, wh);
  const __m512i top = _mm512_add_epi32(_mm512_add_epi32(m, m), _mm512_slli_epi32(x, 16));
  return _mm512_srai_epi32(_mm512_add_epi32(top, _mm512_set1_epi32(128 - 255 * (1 << 15))), 8);
}

// The window path of one label's 16 pixels; false (nothing written) when it does not apply.
DEEPTAM_VBMI inline bool window_difference(const Positions16& p, const Warp16& wp, const Frame& f,
                                           int32_t w, int32_t h, const __m512i k[3], __m512i* out) {
  const __m512i minus_one = _mm512_set1_epi32(-1);
  const __mmask16 in =
      _mm512_cmpgt_epi32_mask(p.px, minus_one) & _mm512_cmpgt_epi32_mask(p.py, minus_one) &
      _mm512_cmpgt_epi32_mask(wp.hi_x, p.px) & _mm512_cmpgt_epi32_mask(wp.inside_y, p.py);
  if (in != 0xFFFF) return false;
  const __m512i ix = _mm512_srai_epi32(p.px, 15), iy = _mm512_srai_epi32(p.py, 15);
  // The window starts at the first sampling lane's floor column and at the lower floor row of
  // the first and the last sampling lane (sample positions move monotonically along a row in
  // all but extreme warps; any lane outside the window sends the vector to the AVX2 paths).
  int32_t ix0 = 0, iy0 = 0, iy1 = 0;
  if (p.inb != 0) {
    const unsigned first = static_cast<unsigned>(__builtin_ctz(p.inb));
    const unsigned last = 31u - static_cast<unsigned>(__builtin_clz(p.inb));
    const auto lane = [](__m512i v, unsigned i) {
      return _mm_cvtsi128_si32(_mm512_castsi512_si128(
          _mm512_permutexvar_epi32(_mm512_set1_epi32(static_cast<int32_t>(i)), v)));
    };
    ix0 = lane(ix, first);
    const int32_t iy_first = lane(iy, first), iy_last = lane(iy, last);
    iy0 = iy_first < iy_last ? iy_first : iy_last;
    const __mmask16 cols = _mm512_mask_cmple_epu32_mask(
        p.inb, _mm512_sub_epi32(ix, _mm512_set1_epi32(ix0)), _mm512_set1_epi32(19));
    const __mmask16 rows = _mm512_mask_cmple_epu32_mask(
        p.inb, _mm512_sub_epi32(iy, _mm512_set1_epi32(iy0)), _mm512_set1_epi32(1));
    if ((cols & rows) != p.inb) return false;
    iy1 = _mm512_mask_cmpgt_epi32_mask(p.inb, iy, _mm512_set1_epi32(iy0)) != 0 ? iy0 + 1 : iy0;
  }
  const int64_t row = 3 * int64_t{w}, total = row * h;
  const int64_t off = (int64_t{iy0} * w + ix0) * 3;
  const __m512i w0 = window(f, off, total), w1 = window(f, off + row, total);
  const __m512i w2 = iy1 > iy0 ? window(f, off + 2 * row, total) : _mm512_setzero_si512();
  // Byte of each lane's floor tap in the register pair (lanes without inb: 0, masked below).
  const __m512i j =
      _mm512_maskz_add_epi32(p.inb, times3(_mm512_sub_epi32(ix, _mm512_set1_epi32(ix0))),
                             _mm512_slli_epi32(_mm512_sub_epi32(iy, _mm512_set1_epi32(iy0)), 6));
  const __m512i idx0 =
      _mm512_or_si512(j, _mm512_slli_epi32(_mm512_add_epi32(j, _mm512_set1_epi32(3)), 16));
  const __mmask64 even = 0x5555555555555555ull;
  const __m512i frac = _mm512_set1_epi32((1 << 15) - 1), low16 = _mm512_set1_epi32(0xffff);
  const __m512i ux = _mm512_and_si512(p.px, frac), uy = _mm512_and_si512(p.py, frac);
  const __m512i zero = _mm512_setzero_si512();
  const __m512i wh = _mm512_or_si512(_mm512_slli_epi32(ux, 16),
                                     _mm512_and_si512(_mm512_sub_epi32(zero, ux), low16));
  const __m512i wv = _mm512_or_si512(uy, _mm512_slli_epi32(_mm512_sub_epi32(zero, uy), 16));
  __m512i d[3];
  for (int c = 0; c < 3; ++c) {
    const __m512i idx = _mm512_add_epi32(idx0, _mm512_set1_epi32(c * 0x10001));
    const __m512i top7 = horizontal_q7_16(_mm512_maskz_permutex2var_epi8(even, w0, idx, w1), wh);
    const __m512i bot7 = horizontal_q7_16(_mm512_maskz_permutex2var_epi8(even, w1, idx, w2), wh);
    const __m512i pair = _mm512_mask_blend_epi16(0xAAAAAAAAu, bot7, _mm512_slli_epi32(top7, 16));
    const __m512i v = _mm512_add_epi32(_mm512_madd_epi16(pair, wv), _mm512_slli_epi32(top7, 15));
    const __m512i i =
        _mm512_maskz_srai_epi32(p.inb, _mm512_add_epi32(v, _mm512_set1_epi32(2048)), 12);
    d[c] = _mm512_abs_epi32(_mm512_sub_epi32(k[c], i));
  }
  // 5·d0 + 16·d1 + 11·d2 by shifts and adds (exact: d < 2^19).
  const __m512i d0x5 = _mm512_add_epi32(_mm512_slli_epi32(d[0], 2), d[0]);
  const __m512i d2x11 = _mm512_add_epi32(_mm512_slli_epi32(d[2], 3), times3(d[2]));
  *out = _mm512_add_epi32(_mm512_add_epi32(d0x5, _mm512_slli_epi32(d[1], 4)), d2x11);
  return true;
}

// Per block of 16 pixels: the warp of every label, then each label's window path or the AVX2
// paths on its two halves.
DEEPTAM_VBMI void sample_row16(const CostVolumeRowArgs& g) {
  const int32_t w = g.width, h = g.height, n = g.labels, y = g.y;
  const size_t W = static_cast<size_t>(w);
  alignas(16) uint8_t tiny[16] = {};
  const Frame f = make_frame(g, tiny);
  const Warp w8 = make_warp(g);
  const Warp16 wp = widen(w8);
  const __m512 eu1 = _mm512_set1_ps(g.eu[1]), ev1 = _mm512_set1_ps(g.ev[1]),
               ed1 = _mm512_set1_ps(g.ed[1]);
  const bool row_interior = y >= 2 && y <= h - 3;
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  Positions16 pos[kMaxLabels];

  for (int32_t x0 = 0; x0 < w; x0 += kLanes16) {
    const int32_t rem = w - x0 < kLanes16 ? w - x0 : kLanes16;
    const __m512i xs = _mm512_add_epi32(_mm512_set1_epi32(x0), lane);
    const __mmask16 active = _mm512_cmpgt_epi32_mask(_mm512_set1_epi32(w), xs);
    alignas(64) int32_t kq[3][kLanes16];
    alignas(64) float bq[kLanes16];
    key_block(g, x0, rem, kq, bq);
    __m512i k[3];
    __m256i k8[2][3];
    for (int c = 0; c < 3; ++c) {
      k[c] = _mm512_load_si512(kq[c]);
      k8[0][c] = _mm512_castsi512_si256(k[c]);
      k8[1][c] = _mm512_extracti64x4_epi64(k[c], 1);
    }
    const __m512 b = _mm512_load_ps(bq);
    const __m512 fx0 = _mm512_cvtepi32_ps(xs);
    const __m512 xu = _mm512_mul_ps(fx0, eu1), xv = _mm512_mul_ps(fx0, ev1),
                 xd = _mm512_mul_ps(fx0, ed1);
    __mmask16 all_valid = 0;
    if (row_interior) {
      all_valid = active & _mm512_cmpgt_epi32_mask(xs, _mm512_set1_epi32(1)) &
                  _mm512_cmpgt_epi32_mask(_mm512_set1_epi32(w - 2), xs);
    }
    for (int32_t l = 0; l < n; ++l) {
      pos[l] = positions16(g, w8, wp, l, b, active, xu, xv, xd);
      all_valid &= pos[l].valid;
    }
    const __mmask16 store = static_cast<__mmask16>((1u << rem) - 1u);
    for (int32_t l = 0; l < n; ++l) {
      __m512i a;
      if (!window_difference(pos[l], wp, f, w, h, k, &a)) {
        const __m256i lo = label_difference(half_of(pos[l], 0), w8, f, k8[0]);
        const __m256i hi = label_difference(half_of(pos[l], 1), w8, f, k8[1]);
        a = _mm512_inserti64x4(_mm512_castsi256_si512(lo), hi, 1);
      }
      _mm512_mask_storeu_epi32(g.a + static_cast<size_t>(l) * W + static_cast<size_t>(x0), store,
                               a);
    }
    for (int j = 0; j < rem; ++j) g.mask[x0 + j] = (all_valid >> j) & 1u ? 1 : 0;
  }
}

}  // namespace

Status cost_volume_row_avx512vnni(const KernelCall& call) {
  const CostVolumeRowArgs& g = cost_volume_row_args(call);
  if (g.a != nullptr) {
    if (host_has_avx512vbmi()) {
      sample_row16(g);
    } else {
      sample_row(g);
    }
  }
  if (g.num != nullptr) cost_volume_accumulate_row(g);
  return Status::kOk;
}

}  // namespace avx512vnni
}  // namespace ports
}  // namespace deeptam
