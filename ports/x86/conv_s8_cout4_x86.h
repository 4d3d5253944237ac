// Shared core of conv2d_s8_cout4_avx2 / conv2d_s8_cout4_sse41: 2-D convolutions with 1-4 output
// channels (DeepTAM's prediction heads: refine1/conv2 24 -> 1, predict_flow3/conv2 24 -> 4,
// predict_depth0/conv2 24 -> 1). The madd kernels put output channels in the lanes, so with
// Cout <= 4 they fill 1-4 of 8 lanes; here the reduction runs along the lanes instead.
//
// Method: the int16 row cache of conv_s8_core_madd_x86.h ((x - zp_in), NHWC, cin2 values per
// pixel, pads 0) holds, for output pixel ox and kernel row u, the kw * cin2 inputs it reads as
// one contiguous run starting at pixel ox * sw. Weights are packed per kernel row in the same
// order ([kh][nv][Cout][2L] int16, zero beyond kw * cin2, nv = ceil(kw * cin2 / 2L)), so a
// (v)pmaddwd of one run vector and one weight vector adds 2L exact products into L int32 lanes
// (the padded tail multiplies whatever the cache holds there by 0). MR pixels x Cout
// accumulators (MR * pow2ceil(Cout) = L) are summed across lanes into one vector whose lane
// i * Cout + o is pixel i, channel o (int32 wrap-around like wrap_s32), plus the bias, then
// requantized by the madd epilogue with per-lane constants of channel lane % Cout and stored
// as MR * Cout bytes (one store when y's pixel stride is Cout).
//
// Included only by conv2d_s8_cout4_avx2.cc and conv2d_s8_cout4_sse41.cc, each after defining
// DEEPTAM_MADD_NS; internal linkage only (docs/style.md 2.1).
#ifndef DEEPTAM_PORTS_X86_CONV_S8_COUT4_X86_H_
#define DEEPTAM_PORTS_X86_CONV_S8_COUT4_X86_H_

#include "ports/x86/conv_s8_core_madd_x86.h"

namespace deeptam {
namespace ports {
namespace DEEPTAM_MADD_NS {
namespace {

#if defined(__AVX2__)
static inline __m256i c4_loadu(const uint8_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}
static inline __m256i c4_add(__m256i a, __m256i b) { return _mm256_add_epi32(a, b); }
// Lane j of the result = sum of the 8 lanes of v[j] (v[j] for j >= n taken as 0).
static inline __m256i c4_reduce(const __m256i* v, int n) {
  __m256i t[8];
  for (int j = 0; j < 8; ++j) t[j] = j < n ? v[j] : _mm256_setzero_si256();
  const __m256i ab = _mm256_hadd_epi32(t[0], t[1]), cd = _mm256_hadd_epi32(t[2], t[3]);
  const __m256i ef = _mm256_hadd_epi32(t[4], t[5]), gh = _mm256_hadd_epi32(t[6], t[7]);
  const __m256i abcd = _mm256_hadd_epi32(ab, cd), efgh = _mm256_hadd_epi32(ef, gh);
  return _mm256_add_epi32(_mm256_permute2x128_si256(abcd, efgh, 0x20),
                          _mm256_permute2x128_si256(abcd, efgh, 0x31));
}
#else
static inline __m128i c4_loadu(const uint8_t* p) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
}
static inline __m128i c4_add(__m128i a, __m128i b) { return _mm_add_epi32(a, b); }
static inline __m128i c4_reduce(const __m128i* v, int n) {
  __m128i t[4];
  for (int j = 0; j < 4; ++j) t[j] = j < n ? v[j] : _mm_setzero_si128();
  return _mm_hadd_epi32(_mm_hadd_epi32(t[0], t[1]), _mm_hadd_epi32(t[2], t[3]));
}
#endif

constexpr int c4_pow2(int c) { return c <= 1 ? 1 : (c <= 2 ? 2 : 4); }

/// Packed region: weights align64(kh*nv*Cout*4L) | bias align64(4L) | requant
/// sizeof(MaddRequant<L>) | zp16 align64(2*cin2). Workspace: P + (kh + 1) * row + 64, row =
/// align64((Wp + MR * sw) * 2 * cin2 + 4L): slack for the padded run tail and the tail group.
struct Cout4Layout {
  int32_t k2 = 0, cin2 = 0, wp = 0, nv = 0, mr = 0;
  size_t weights = 0, bias = 0, rq = 0, zp = 0, pack_total = 0, rows = 0, row_bytes = 0, total = 0;
};

template <int L>
static inline Cout4Layout c4_layout(const ConvGeometry& g) {
  Cout4Layout l;
  l.k2 = (g.in_c + 1) / 2;
  l.cin2 = 2 * l.k2;
  l.wp = g.in_w + g.pad_left + g.pad_right;
  l.nv = (g.kernel_w * l.cin2 + 2 * L - 1) / (2 * L);
  l.mr = L / c4_pow2(g.out_c);
  l.weights = 0;
  l.bias = align_up(static_cast<size_t>(int64_t{g.kernel_h} * l.nv * g.out_c * 4 * L));
  l.rq = l.bias + align_up(static_cast<size_t>(4 * L));
  l.zp = l.rq + sizeof(MaddRequant<L>);
  l.pack_total = align_up(l.zp + align_up(static_cast<size_t>(2 * l.cin2)));
  l.row_bytes =
      align_up(static_cast<size_t>(int64_t{l.wp + l.mr * g.stride_w} * 2 * l.cin2 + 4 * L));
  l.rows = l.pack_total;
  l.total = l.rows + static_cast<size_t>(g.kernel_h + 1) * l.row_bytes + kAlign;
  return l;
}

static inline bool c4_geometry_ok(const KernelCall& call, ConvGeometry* g) {
  return madd_geometry_ok(call, /*transposed=*/false, g) && g->out_c <= 4;
}

template <int L>
static inline void c4_pack(const KernelCall& call, const ConvGeometry& g, const Cout4Layout& l,
                           uint8_t* dst) {
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t cout = g.out_c, kw = g.kernel_w, cin = g.in_c;
  int16_t* wd = reinterpret_cast<int16_t*>(dst + l.weights);
  for (int32_t u = 0; u < g.kernel_h; ++u) {
    for (int32_t t = 0; t < l.nv; ++t) {
      for (int32_t o = 0; o < cout; ++o) {
        for (int32_t e = 0; e < 2 * L; ++e) {
          const int32_t j = t * 2 * L + e;  // index in the run: pixel v = j / cin2, channel c
          const int32_t v = j / l.cin2, c = j % l.cin2;
          int16_t val = 0;
          if (v < kw && c < cin) val = w[((int64_t{o} * g.kernel_h + u) * kw + v) * cin + c];
          *wd++ = val;
        }
      }
    }
  }
  // Lane j holds pixel j / Cout, channel j % Cout (lanes beyond MR * Cout: channel 0, unused).
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  int32_t* bd = reinterpret_cast<int32_t*>(dst + l.bias);
  int32_t lane_table[static_cast<size_t>(4 * L)];
  const int32_t* table = call.inputs[3].as<const int32_t>();
  for (int32_t j = 0; j < L; ++j) {
    const int32_t o = j < l.mr * cout ? j % cout : 0;
    bd[j] = j < l.mr * cout ? bias[o] : 0;
    for (int32_t k = 0; k < 4; ++k) lane_table[4 * j + k] = table[4 * o + k];
  }
  madd_pack_requant<L>(lane_table, L, reinterpret_cast<MaddRequant<L>*>(dst + l.rq));
  madd_pack_zero_points(call.inputs[0], l.cin2, reinterpret_cast<int16_t*>(dst + l.zp));
}

struct Cout4Args {
  const uint8_t* rows[16];
  int32_t kh = 0, nv = 0;
  int64_t pix_step = 0;  // bytes between the runs of consecutive output pixels
  const uint8_t* weights = nullptr;
  const int32_t* bias = nullptr;
  const void* rq = nullptr;
  int8_t* out = nullptr;
  int64_t out_step = 0;
  int32_t zp2p1 = 1, qmin = -128;
};

// MR pixels (n of them stored) from pixel ox0.
template <class A, int C>
static inline void c4_group(const Cout4Args& a, int32_t ox0, int32_t n) {
  using V = typename A::V;
  constexpr int L = A::kLanes;
  constexpr int kMr = L / c4_pow2(C);
  constexpr int64_t kVecBytes = 4 * L;
  V acc[static_cast<size_t>(kMr * C)];
  for (int j = 0; j < kMr * C; ++j) acc[j] = A::zero();
  const uint8_t* wp = a.weights;
  for (int32_t u = 0; u < a.kh; ++u) {
    const uint8_t* p = a.rows[u] + ox0 * a.pix_step;
    for (int32_t t = 0; t < a.nv; ++t) {
      V w[static_cast<size_t>(C)];
      for (int o = 0; o < C; ++o) w[o] = A::load(wp + o * kVecBytes);
      for (int i = 0; i < kMr; ++i) {
        const V x = c4_loadu(p + i * a.pix_step + t * kVecBytes);
        for (int o = 0; o < C; ++o) acc[i * C + o] = A::madd_acc(acc[i * C + o], x, w[o]);
      }
      wp += C * kVecBytes;
    }
  }
  const V s = c4_add(c4_reduce(acc, kMr * C), A::load(a.bias));
  const auto& rq = *static_cast<const MaddRequant<L>*>(a.rq);
  if (a.out_step == C) {
    A::requant(s, rq, a.zp2p1, a.qmin, a.out + ox0 * C, n * C);
    return;
  }
  int8_t tmp[static_cast<size_t>(L)];
  A::requant(s, rq, a.zp2p1, a.qmin, tmp, L);
  for (int32_t i = 0; i < n; ++i) {
    for (int o = 0; o < C; ++o) a.out[(ox0 + i) * a.out_step + o] = tmp[i * C + o];
  }
}

template <class A, int C>
static inline void c4_row(const Cout4Args& a, int32_t out_w) {
  constexpr int kMr = A::kLanes / c4_pow2(C);
  for (int32_t ox = 0; ox < out_w; ox += kMr) {
    c4_group<A, C>(a, ox, out_w - ox < kMr ? out_w - ox : kMr);
  }
}

template <class A>
static inline size_t c4_pack_bytes(const KernelCall& call) {
  ConvGeometry g;
  if (!c4_geometry_ok(call, &g)) return 0;
  return c4_layout<A::kLanes>(g).pack_total;
}

template <class A>
static inline size_t c4_workspace(const KernelCall& call) {
  ConvGeometry g;
  if (!c4_geometry_ok(call, &g)) return 0;
  return c4_layout<A::kLanes>(g).total;
}

template <class A>
static inline Status c4_pack_entry(const KernelCall& call, void* packed) {
  ConvGeometry g;
  if (!c4_geometry_ok(call, &g) || packed == nullptr) return Status::kInvalidArgument;
  c4_pack<A::kLanes>(call, g, c4_layout<A::kLanes>(g), static_cast<uint8_t*>(packed));
  return Status::kOk;
}

template <class A>
static inline Status c4_run(const KernelCall& call) {
  constexpr int L = A::kLanes;
  ConvGeometry g;
  if (!c4_geometry_ok(call, &g)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const Cout4Layout l = c4_layout<L>(g);
  if (call.workspace == nullptr || call.workspace_bytes < l.total) return Status::kInvalidArgument;
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  if (pk == nullptr) {  // direct call (no engine pack step): pack into the workspace
    c4_pack<L>(call, g, l, ws);
    pk = ws;
  }
  MaddRowCache rc;
  rc.base = ws + l.rows;
  rc.row_bytes = static_cast<int64_t>(l.row_bytes);
  rc.slots = g.kernel_h;
  rc.src_pix_stride = x.pixel_stride;
  rc.src_row_stride = int64_t{x.w} * x.pixel_stride;
  rc.in_h = g.in_h;
  rc.in_w = g.in_w;
  rc.left = g.pad_left;
  rc.cin = g.in_c;
  rc.cin2 = l.cin2;
  rc.wp = l.wp;
  rc.s8 = x.dtype == DType::kS8;
  rc.zp16 = reinterpret_cast<const int16_t*>(pk + l.zp);
  rc.init(x.quant.count == 1);

  Cout4Args a;
  a.kh = g.kernel_h;
  a.nv = l.nv;
  a.pix_step = int64_t{g.stride_w} * 2 * l.cin2;
  a.weights = pk + l.weights;
  a.bias = reinterpret_cast<const int32_t*>(pk + l.bias);
  a.rq = pk + l.rq;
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
      switch (g.out_c) {
        case 1:
          c4_row<A, 1>(a, g.out_w);
          break;
        case 2:
          c4_row<A, 2>(a, g.out_w);
          break;
        case 3:
          c4_row<A, 3>(a, g.out_w);
          break;
        default:
          c4_row<A, 4>(a, g.out_w);
          break;
      }
    }
  }
  return Status::kOk;
}

}  // namespace
}  // namespace DEEPTAM_MADD_NS
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_X86_CONV_S8_COUT4_X86_H_
