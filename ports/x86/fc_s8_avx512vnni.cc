// fc_s8_avx512vnni: fully connected layer, int8 in/out, exact int32 accumulation with vpdpbusd.
// Same contract as fc_s8_reference. Memory-bound: every weight byte is read once per run,
// straight from the model (no packing); 4 output rows share each 64-byte input chunk.
// Layouts: x NHWC s8 or u8 (pixel_stride >= C), per-tensor zero point; weights [Nout, 1, 1, Nin]
// s8; bias s32; requant s32 [Nout, 4]; y [N, 1, 1, Nout] s8. Both flatten orders.
//   xu = x + 128 (s8) or x (u8), flattened once into the workspace (zero tail);
//   acc[o] = bias[o] + sum_k w[o,k] * xu[k] - sum_k w[o,k] * zpu   (both sums by vpdpbusd)
// supports(): as fc_s8_reference with a per-tensor input zero point.
// Workspace: align64(Nin) + 64 bytes. Requantization: requant_s8_act of lib/kernels/requant.h
// per output (scalar; Nout is small).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/params/fc.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace ports {
namespace avx512vnni {
namespace {

constexpr size_t kAlign = 64;

size_t flat_bytes(const FcGeometry& g) {
  return (static_cast<size_t>(g.in_features) + kAlign - 1) & ~(kAlign - 1);
}

bool geometry_ok(const KernelCall& call, FcGeometry* g) {
  if (!fc_geometry(call, /*s8=*/true, g) || !conv_s8_types_ok(call)) return false;
  return call.inputs[0].quant.count == 1;
}

int32_t hsum(__m512i v) { return _mm512_reduce_add_epi32(v); }

template <int R>
void rows(const int8_t* w, int64_t nin, const uint8_t* xu, __m512i zpu, uint32_t* dot,
          uint32_t* wsum) {
  __m512i acc[static_cast<size_t>(R)], sum[static_cast<size_t>(R)];
  for (int r = 0; r < R; ++r) acc[r] = sum[r] = _mm512_setzero_si512();
  int64_t k = 0;
  for (; k + 64 <= nin; k += 64) {
    const __m512i xv = _mm512_load_si512(xu + k);
    for (int r = 0; r < R; ++r) {
      const __m512i wv = _mm512_loadu_si512(w + r * nin + k);
      acc[r] = _mm512_dpbusd_epi32(acc[r], xv, wv);
      sum[r] = _mm512_dpbusd_epi32(sum[r], zpu, wv);
    }
  }
  if (k < nin) {
    const __mmask64 m = (__mmask64{1} << (nin - k)) - 1;
    const __m512i xv = _mm512_load_si512(xu + k);
    for (int r = 0; r < R; ++r) {
      const __m512i wv = _mm512_maskz_loadu_epi8(m, w + r * nin + k);
      acc[r] = _mm512_dpbusd_epi32(acc[r], xv, wv);
      sum[r] = _mm512_dpbusd_epi32(sum[r], zpu, wv);
    }
  }
  for (int r = 0; r < R; ++r) {
    dot[r] = static_cast<uint32_t>(hsum(acc[r]));
    wsum[r] = static_cast<uint32_t>(hsum(sum[r]));
  }
}

}  // namespace

bool fc_s8_avx512vnni_supports(const KernelCall& call) {
  FcGeometry g;
  return geometry_ok(call, &g);
}

size_t fc_s8_avx512vnni_workspace(const KernelCall& call) {
  FcGeometry g;
  if (!geometry_ok(call, &g)) return 0;
  return flat_bytes(g) + kAlign;
}

Status fc_s8_avx512vnni(const KernelCall& call) {
  FcGeometry g;
  if (!geometry_ok(call, &g)) return Status::kInvalidArgument;
  const size_t fb = flat_bytes(g);
  if (call.workspace == nullptr || call.workspace_bytes < fb + kAlign) {
    return Status::kInvalidArgument;
  }
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int8_t* weights = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const bool s8 = x.dtype == DType::kS8;
  const uint8_t flip = s8 ? 0x80 : 0x00;
  const int32_t zpu = x.zero_point() + (s8 ? 128 : 0);
  const __m512i zpu_v = _mm512_set1_epi8(static_cast<char>(zpu));
  const int32_t zp_out = y.zero_point();
  const int32_t qmin = activation_qmin(g.activation, zp_out);
  uint8_t* xu = static_cast<uint8_t*>(call.workspace);
  const int64_t nin = g.in_features;
  int32_t c0 = 0, c1 = 0;
  tile_channels(call, g.out_features, &c0, &c1);
  for (int32_t b = 0; b < g.batch; ++b) {
    std::memset(xu + nin, 0, fb - static_cast<size_t>(nin));
    if (g.order == FlattenOrder::kNhwc) {
      const __m512i fv = _mm512_set1_epi8(static_cast<char>(flip));
      for (int32_t iy = 0; iy < g.in_h; ++iy) {
        for (int32_t ix = 0; ix < g.in_w; ++ix) {
          const uint8_t* px = x.pixel<const uint8_t>(b, iy, ix);
          uint8_t* d = xu + (int64_t{iy} * g.in_w + ix) * g.in_c;
          for (int32_t c = 0; c < g.in_c; c += 64) {
            const int32_t n = g.in_c - c < 64 ? g.in_c - c : 64;
            const __mmask64 m = n == 64 ? ~__mmask64{0} : (__mmask64{1} << n) - 1;
            _mm512_mask_storeu_epi8(d + c, m,
                                    _mm512_xor_si512(_mm512_maskz_loadu_epi8(m, px + c), fv));
          }
        }
      }
    } else {
      const int64_t plane = int64_t{g.in_h} * g.in_w;
      for (int32_t iy = 0; iy < g.in_h; ++iy) {
        for (int32_t ix = 0; ix < g.in_w; ++ix) {
          const uint8_t* px = x.pixel<const uint8_t>(b, iy, ix);
          uint8_t* d = xu + int64_t{iy} * g.in_w + ix;
          for (int32_t c = 0; c < g.in_c; ++c) d[c * plane] = static_cast<uint8_t>(px[c] ^ flip);
        }
      }
    }
    int8_t* out = y.pixel<int8_t>(b, 0, 0);
    int32_t o = c0;
    uint32_t dot[4], wsum[4];
    auto finish = [&](int32_t o0, int r) {
      for (int i = 0; i < r; ++i) {
        const uint32_t acc = static_cast<uint32_t>(bias[o0 + i]) + dot[i] - wsum[i];
        out[o0 + i] = requant_s8_act(static_cast<int32_t>(acc), requant_channel(table, o0 + i),
                                     zp_out, qmin, 127);
      }
    };
    for (; o + 4 <= c1; o += 4) {
      rows<4>(weights + o * nin, nin, xu, zpu_v, dot, wsum);
      finish(o, 4);
    }
    for (; o < c1; ++o) {
      rows<1>(weights + o * nin, nin, xu, zpu_v, dot, wsum);
      finish(o, 1);
    }
  }
  return Status::kOk;
}

}  // namespace avx512vnni
}  // namespace ports
}  // namespace deeptam
