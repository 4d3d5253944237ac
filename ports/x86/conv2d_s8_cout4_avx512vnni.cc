// conv2d_s8_cout4_avx512vnni: 2-D convolution with 1-4 output channels, int8 in/out, AVX-512
// VNNI (DeepTAM's prediction heads: refine1/conv2 24 -> 1, predict_flow3/conv2 24 -> 4). The
// generic kernel puts 16 output channels in the lanes, so with Cout <= 4 it fills 1-4 of 16;
// here the reduction runs along the lanes instead, as in conv2d_s8_cout4_avx2.
// Same contract as conv2d_s8_reference. Layouts: x NHWC s8 or u8 (pixel_stride >= Cin), per-tensor
// or per-channel zero points; weights OHWI s8; bias s32 [Cout]; requant s32 [Cout, 4]; y NHWC s8
// (pixel_stride >= Cout).
//
// Method: the u8 row cache of conv_s8_core_avx512vnni.h (x + 128 or x, cin4 bytes per pixel,
// pads hold the u8 zero point) holds, for output pixel ox and kernel row u, the kw * cin4 bytes
// it reads as one contiguous run from pixel ox * sw. Weights are packed per kernel row in run
// order ([kh][nv][Cout][64] s8, zero beyond kw * cin4 and for channels >= Cin, nv =
// ceil(kw * cin4 / 64)), so one vpdpbusd of a run vector and a weight vector adds 64 exact
// products into 16 int32 lanes (bytes past the run meet zero weights). MR = 16 / pow2ceil(Cout)
// pixels x Cout accumulators are summed across their lanes into one vector whose lane
// i * Cout + o is pixel i, channel o; the accumulators start at 0 and the lane bias is
// bias - sum w * zpu (wrap-around int32), so, as in the generic kernel, padded taps add 0 and
// the sum is the reference's wrap-around int32. Requantization: the generic kernel's epilogue
// (requant16_narrow / requant16_wide, finish16) with per-lane constants of channel lane % Cout.
//
// supports(): everything conv2d_s8_reference accepts with Cout <= 4, kh <= 16 and weights below
// 2^31 bytes. Packed constants (pack hook): weights align64(kh * nv * Cout * 64) | lane bias 64 |
// RequantBlock | zpu align64(cin4). Workspace: the packed bytes (the no-pack case) plus
// (kh + 1) rows of align64((Wp + MR * sw) * cin4 + 64) bytes (the slack after a row is read by
// the tail pixel group and the run's last vector; zero-filled once per call) and 64.
#include "ports/x86/conv_s8_core_avx512vnni.h"

namespace deeptam {
namespace ports {
namespace avx512vnni {
namespace {

constexpr int pow2_ceil4(int c) { return c <= 1 ? 1 : (c <= 2 ? 2 : 4); }

struct Cout4Layout {
  InputCoding ic;
  int32_t wp = 0, nv = 0, mr = 0;
  size_t weights = 0, bias = 0, rq = 0, zpu = 0, pack_total = 0, rows = 0, row_bytes = 0;
  size_t total = 0;
};

Cout4Layout cout4_layout(const ConvGeometry& g, const TensorView& x) {
  Cout4Layout l;
  l.ic.flip = x.dtype == DType::kS8;
  l.ic.cin = g.in_c;
  l.ic.k4 = (g.in_c + 3) / 4;
  l.ic.cin4 = 4 * l.ic.k4;
  l.wp = g.in_w + g.pad_left + g.pad_right;
  l.nv = (g.kernel_w * l.ic.cin4 + kBlockBytes - 1) / kBlockBytes;
  l.mr = kLanes / pow2_ceil4(g.out_c);
  l.weights = 0;
  l.bias = align_up(static_cast<size_t>(int64_t{g.kernel_h} * l.nv * g.out_c * kBlockBytes));
  l.rq = l.bias + align_up(kLanes * 4);
  l.zpu = l.rq + sizeof(RequantBlock);
  l.pack_total = l.zpu + align_up(static_cast<size_t>(l.ic.cin4));
  l.row_bytes =
      align_up(static_cast<size_t>(int64_t{l.wp + l.mr * g.stride_w} * l.ic.cin4 + kBlockBytes));
  l.rows = l.pack_total;
  l.total = l.rows + static_cast<size_t>(g.kernel_h + 1) * l.row_bytes + kAlign;
  return l;
}

bool cout4_geometry_ok(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/false, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  if (!input_zero_points_ok(call.inputs[0])) return false;
  if (g->out_c < 1 || g->out_c > 4 || g->kernel_h > 16 || g->out_h < 1 || g->out_w < 1) {
    return false;
  }
  return call.inputs[1].elements() < (int64_t{1} << 31) - 64;
}

void cout4_pack(const KernelCall& call, const ConvGeometry& g, const Cout4Layout& l, uint8_t* dst) {
  const TensorView& x = call.inputs[0];
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t cout = g.out_c, kh = g.kernel_h, kw = g.kernel_w, cin = g.in_c;
  const int32_t cin4 = l.ic.cin4;
  uint8_t* zpu = dst + l.zpu;
  pack_zero_points(x, l.ic, zpu);
  int8_t* wd = reinterpret_cast<int8_t*>(dst + l.weights);
  for (int32_t u = 0; u < kh; ++u) {
    for (int32_t t = 0; t < l.nv; ++t) {
      for (int32_t o = 0; o < cout; ++o) {
        for (int32_t e = 0; e < kBlockBytes; ++e) {
          const int32_t j = t * kBlockBytes + e;  // index in the run: tap v = j / cin4, channel c
          const int32_t v = j / cin4, c = j % cin4;
          *wd++ = v < kw && c < cin ? w[((int64_t{o} * kh + u) * kw + v) * cin + c] : int8_t{0};
        }
      }
    }
  }
  // Lane j: pixel j / Cout, channel j % Cout; lanes beyond MR * Cout take channel 0 (unused).
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  int32_t* bd = reinterpret_cast<int32_t*>(dst + l.bias);
  uint32_t corrected[4];  // bias − sum of w * zpu over every tap, modulo 2^32, per channel
  const int64_t taps_cin = int64_t{kh} * kw * cin;
  for (int32_t o = 0; o < cout; ++o) {
    uint32_t corr = 0;
    for (int64_t i = 0; i < taps_cin; ++i) {
      corr += static_cast<uint32_t>(w[o * taps_cin + i] * zpu[i % cin]);
    }
    corrected[o] = static_cast<uint32_t>(bias[o]) - corr;
  }
  int32_t lane_table[4 * kLanes];
  for (int32_t j = 0; j < kLanes; ++j) {
    const bool live = j < l.mr * cout;
    const int32_t o = live ? j % cout : 0;
    bd[j] = live ? static_cast<int32_t>(corrected[o]) : 0;
    for (int32_t k = 0; k < 4; ++k) lane_table[4 * j + k] = table[4 * o + k];
  }
  pack_requant(lane_table, kLanes, reinterpret_cast<RequantBlock*>(dst + l.rq));
}

/// Lane k of the result = sum of the 16 lanes of v[k] (integer adds, so any order gives the
/// same wrap-around sum).
__attribute__((always_inline)) inline __m512i reduce16(const __m512i* v) {
  __m512i a[8], b[4];
#pragma GCC unroll 8
  for (int k = 0; k < 8; ++k) {  // per 128-bit lane: v[2k] at 0 and 2, v[2k+1] at 1 and 3
    a[k] = _mm512_add_epi32(_mm512_unpacklo_epi32(v[2 * k], v[2 * k + 1]),
                            _mm512_unpackhi_epi32(v[2 * k], v[2 * k + 1]));
  }
#pragma GCC unroll 4
  for (int m = 0; m < 4; ++m) {  // per 128-bit lane j: the lane-j sums of v[4m .. 4m + 3]
    b[m] = _mm512_add_epi32(_mm512_unpacklo_epi64(a[2 * m], a[2 * m + 1]),
                            _mm512_unpackhi_epi64(a[2 * m], a[2 * m + 1]));
  }
  const auto fold = [](__m512i p, __m512i q) {  // 128-bit lanes 0+1, 2+3 of p, then of q
    return _mm512_add_epi32(_mm512_shuffle_i32x4(p, q, _MM_SHUFFLE(2, 0, 2, 0)),
                            _mm512_shuffle_i32x4(p, q, _MM_SHUFFLE(3, 1, 3, 1)));
  };
  return fold(fold(b[0], b[1]), fold(b[2], b[3]));
}

struct Cout4Args {
  const uint8_t* rows[16];
  int32_t kh = 0, nv = 0;
  int64_t pix_step = 0;  // bytes between the runs of consecutive output pixels
  const int8_t* weights = nullptr;
  const int32_t* bias = nullptr;
  const RequantBlock* rq = nullptr;
  int8_t* out = nullptr;
  int64_t out_step = 0;
  int32_t zp2p1 = 1, qmin = -128;
};

// Sums, reduces, requantizes and stores one group (acc: MR * C vectors, the rest zero). Not
// inlined: its registers stay out of the vpdpbusd loop's allocation (see the core header).
template <int C, bool kMax>
__attribute__((noinline)) void cout4_epilogue(const __m512i* acc, const Cout4Args& a, int32_t ox0,
                                              int32_t n) {
  const __m512i s = _mm512_add_epi32(reduce16(acc), _mm512_load_si512(a.bias));
  const __m512i zp2p1 = _mm512_set1_epi32(a.zp2p1), qmin = _mm512_set1_epi32(a.qmin);
  const __m128i y = requant_store16<kMax>(s, *a.rq, a.rq->narrow[0] != 0, zp2p1, qmin);
  if (a.out_step == C) {
    _mm_mask_storeu_epi8(a.out + int64_t{ox0} * C, static_cast<__mmask16>(byte_mask(n * C)), y);
    return;
  }
  alignas(16) int8_t tmp[kLanes];
  _mm_store_si128(reinterpret_cast<__m128i*>(tmp), y);
  for (int32_t i = 0; i < n; ++i) {
    for (int o = 0; o < C; ++o) a.out[(ox0 + i) * a.out_step + o] = tmp[i * C + o];
  }
}

// MR pixels from pixel ox0, n of them stored.
template <int C, bool kMax>
void cout4_group(const Cout4Args& a, int32_t ox0, int32_t n) {
  constexpr int kMr = kLanes / pow2_ceil4(C);
  constexpr int kAcc = kMr * C;
  __m512i acc[static_cast<size_t>(kAcc)];
#pragma GCC unroll 16
  for (int j = 0; j < kAcc; ++j) acc[j] = _mm512_setzero_si512();
  const int8_t* wp = a.weights;
  const int64_t ps = a.pix_step;
  for (int32_t u = 0; u < a.kh; ++u) {
    const uint8_t* p = a.rows[u] + ox0 * ps;
    for (int32_t t = 0; t < a.nv; ++t, p += kBlockBytes, wp += C * kBlockBytes) {
      __m512i w[static_cast<size_t>(C)];
#pragma GCC unroll 4
      for (int o = 0; o < C; ++o) w[o] = _mm512_load_si512(wp + o * kBlockBytes);
      // One pointer stepped by the pixel stride (not MR offsets held in registers).
      const uint8_t* q = p;
#pragma GCC unroll 16
      for (int i = 0; i < kMr; ++i, q += ps) {
        const __m512i x = _mm512_loadu_si512(q);
#pragma GCC unroll 4
        for (int o = 0; o < C; ++o) acc[i * C + o] = _mm512_dpbusd_epi32(acc[i * C + o], x, w[o]);
      }
    }
  }
  __m512i out[kLanes];
#pragma GCC unroll 16
  for (int j = 0; j < kAcc; ++j) _mm512_store_si512(&out[j], acc[j]);
#pragma GCC unroll 16
  for (int j = kAcc; j < kLanes; ++j) _mm512_store_si512(&out[j], _mm512_setzero_si512());
  cout4_epilogue<C, kMax>(out, a, ox0, n);
}

template <int C, bool kMax>
void cout4_row(const Cout4Args& a, int32_t out_w) {
  constexpr int kMr = kLanes / pow2_ceil4(C);
  for (int32_t ox = 0; ox < out_w; ox += kMr) {
    cout4_group<C, kMax>(a, ox, out_w - ox < kMr ? out_w - ox : kMr);
  }
}

template <bool kMax>
void cout4_row_any(const Cout4Args& a, int32_t cout, int32_t out_w) {
  switch (cout) {
    case 1:
      cout4_row<1, kMax>(a, out_w);
      break;
    case 2:
      cout4_row<2, kMax>(a, out_w);
      break;
    case 3:
      cout4_row<3, kMax>(a, out_w);
      break;
    default:
      cout4_row<4, kMax>(a, out_w);
      break;
  }
}

}  // namespace

bool conv2d_s8_cout4_avx512vnni_supports(const KernelCall& call) {
  ConvGeometry g;
  return cout4_geometry_ok(call, &g);
}

size_t conv2d_s8_cout4_avx512vnni_workspace(const KernelCall& call) {
  ConvGeometry g;
  if (!cout4_geometry_ok(call, &g)) return 0;
  return cout4_layout(g, call.inputs[0]).total;
}

size_t conv2d_s8_cout4_avx512vnni_pack_bytes(const KernelCall& call) {
  ConvGeometry g;
  if (!cout4_geometry_ok(call, &g)) return 0;
  return cout4_layout(g, call.inputs[0]).pack_total;
}

Status conv2d_s8_cout4_avx512vnni_pack(const KernelCall& call, void* packed) {
  ConvGeometry g;
  if (!cout4_geometry_ok(call, &g) || packed == nullptr) return Status::kInvalidArgument;
  cout4_pack(call, g, cout4_layout(g, call.inputs[0]), static_cast<uint8_t*>(packed));
  return Status::kOk;
}

Status conv2d_s8_cout4_avx512vnni(const KernelCall& call) {
  ConvGeometry g;
  if (!cout4_geometry_ok(call, &g)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const Cout4Layout l = cout4_layout(g, x);
  if (call.workspace == nullptr || call.workspace_bytes < l.total) return Status::kInvalidArgument;
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  if (pk == nullptr) {  // direct call (no engine pack step): pack into the workspace
    cout4_pack(call, g, l, ws);
    pk = ws;
  }
  RowCache rc = make_row_cache(ws + l.rows, l.row_bytes, g.kernel_h, x, g.in_h, g.in_w, g.pad_left,
                               l.ic, pk + l.zpu, l.wp);
  // The slack after each row's Wp pixels is read (by pixels that are not stored, and by the
  // run tail against zero weights): zero it so that every byte read is defined.
  const size_t pixels = static_cast<size_t>(int64_t{l.wp} * l.ic.cin4);
  for (int32_t s = 0; s <= g.kernel_h; ++s) {
    std::memset(rc.base + s * rc.row_bytes + pixels, 0, l.row_bytes - pixels);
  }

  Cout4Args a;
  a.kh = g.kernel_h;
  a.nv = l.nv;
  a.pix_step = int64_t{g.stride_w} * l.ic.cin4;
  a.weights = reinterpret_cast<const int8_t*>(pk + l.weights);
  a.bias = reinterpret_cast<const int32_t*>(pk + l.bias);
  a.rq = reinterpret_cast<const RequantBlock*>(pk + l.rq);
  a.out_step = y.pixel_stride;
  const int32_t zp_out = y.zero_point();
  a.zp2p1 = 2 * zp_out + 1;
  a.qmin = activation_qmin(g.activation, zp_out);
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    rc.reset(x.pixel<const uint8_t>(b, 0, 0));
    for (int32_t oy = y0; oy < y1; ++oy) {
      for (int32_t u = 0; u < g.kernel_h; ++u) a.rows[u] = rc.row(oy * g.stride_h + u - g.pad_top);
      a.out = y.pixel<int8_t>(b, oy, 0);
      if (a.qmin > -128) {
        cout4_row_any<true>(a, g.out_c, g.out_w);
      } else {
        cout4_row_any<false>(a, g.out_c, g.out_w);
      }
    }
  }
  return Status::kOk;
}

}  // namespace avx512vnni
}  // namespace ports
}  // namespace deeptam
