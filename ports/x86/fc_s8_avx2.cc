// fc_s8_avx2: fully connected layer, int8 in/out, exact int32 accumulation, AVX2. Same contract
// as fc_s8_reference.
// Layouts: x NHWC s8 or u8 of any shape (pixel_stride >= C; zero points per tensor or per
// channel), flattened per attrs[kFlattenOrder]; weights [Nout, 1, 1, Nin] s8, used in place (a
// GEMV streams them once, so packing buys nothing); bias s32 [Nout]; requant s32 [Nout, 4];
// y [N, 1, 1, Nout] s8.
// Method: x is flattened once per sample into the workspace as int16 x - zp (in [-255, 255]);
// 4 weight rows at a time are widened to int16 (vpmovsxbw) and multiplied into int32 lanes with
// vpmaddwd (|pair sum| <= 2 * 128 * 255, exact; never a saturating int16 sum), summed with int32
// wrap-around like wrap_s32; the < 16 tail is scalar. The epilogue is requant_s8_act itself (Nout
// scalars per sample).
// supports(): fc_s8_reference's contract with zero points in the input dtype's range.
// Workspace: align64(2 * Nin) bytes. Requantization matches lib/kernels/requant.h.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/params/fc.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace ports {
namespace avx2 {
namespace {

size_t flat_bytes(const FcGeometry& g) {
  return (2 * static_cast<size_t>(g.in_features) + 63) & ~size_t{63};
}

bool accepts(const KernelCall& call, FcGeometry* g) {
  if (!fc_geometry(call, /*s8=*/true, g) || !conv_s8_types_ok(call)) return false;
  const TensorView& x = call.inputs[0];
  if (x.quant.zero_point == nullptr || x.quant.count < 1) return false;
  const int32_t lo = x.dtype == DType::kU8 ? 0 : -128;
  for (int32_t c = 0; c < x.quant.count; ++c) {
    const int32_t zp = quant_zero_point(x.quant, c);
    if (zp < lo || zp > lo + 255) return false;
  }
  return true;
}

template <typename T>
void flatten(const TensorView& x, const FcGeometry& g, int32_t b, int16_t* xf) {
  for (int32_t iy = 0; iy < g.in_h; ++iy) {
    for (int32_t ix = 0; ix < g.in_w; ++ix) {
      const T* px = x.pixel<const T>(b, iy, ix);
      for (int32_t c = 0; c < g.in_c; ++c) {
        xf[fc_flat_index(g, iy, ix, c)] =
            static_cast<int16_t>(int32_t{px[c]} - quant_zero_point(x.quant, c));
      }
    }
  }
}

int32_t hsum(__m256i v) {
  __m128i s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, _MM_SHUFFLE(1, 0, 3, 2)));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(s);
}

// R weight rows against the flattened input: dot[r] = sum_k w[r][k] * xf[k] (int32 wrap-around).
template <int R>
void rows(const int8_t* w, int32_t nin, const int16_t* xf, uint32_t* dot) {
  __m256i acc[static_cast<size_t>(R)];
  for (int r = 0; r < R; ++r) acc[r] = _mm256_setzero_si256();
  const int32_t nmain = nin & ~15;
  for (int32_t k = 0; k < nmain; k += 16) {
    const __m256i xv = _mm256_load_si256(reinterpret_cast<const __m256i*>(xf + k));
    for (int r = 0; r < R; ++r) {
      const __m128i wb =
          _mm_loadu_si128(reinterpret_cast<const __m128i*>(w + int64_t{r} * nin + k));
      acc[r] = _mm256_add_epi32(acc[r], _mm256_madd_epi16(_mm256_cvtepi8_epi16(wb), xv));
    }
  }
  for (int r = 0; r < R; ++r) {
    uint32_t s = static_cast<uint32_t>(hsum(acc[r]));
    const int8_t* wr = w + int64_t{r} * nin;
    for (int32_t k = nmain; k < nin; ++k) s += static_cast<uint32_t>(int32_t{wr[k]} * xf[k]);
    dot[r] = s;
  }
}

template <typename T>
void run_typed(const KernelCall& call, const FcGeometry& g, int16_t* xf) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t zp_out = y.zero_point();
  const int32_t qmin = activation_qmin(g.activation, zp_out);
  const int32_t nin = g.in_features;
  int32_t c0 = 0, c1 = 0;
  tile_channels(call, g.out_features, &c0, &c1);
  for (int32_t b = 0; b < g.batch; ++b) {
    flatten<T>(x, g, b, xf);
    int8_t* out = y.pixel<int8_t>(b, 0, 0);
    uint32_t dot[4];
    auto finish = [&](int32_t o0, int r) {
      for (int i = 0; i < r; ++i) {
        const uint32_t acc = static_cast<uint32_t>(bias[o0 + i]) + dot[i];
        out[o0 + i] = requant_s8_act(static_cast<int32_t>(acc), requant_channel(table, o0 + i),
                                     zp_out, qmin, 127);
      }
    };
    int32_t o = c0;
    for (; o + 4 <= c1; o += 4) {
      rows<4>(w + int64_t{o} * nin, nin, xf, dot);
      finish(o, 4);
    }
    for (; o < c1; ++o) {
      rows<1>(w + int64_t{o} * nin, nin, xf, dot);
      finish(o, 1);
    }
  }
}

}  // namespace

bool fc_s8_avx2_supports(const KernelCall& call) {
  FcGeometry g;
  return accepts(call, &g);
}

size_t fc_s8_avx2_workspace(const KernelCall& call) {
  FcGeometry g;
  if (!accepts(call, &g)) return 0;
  return flat_bytes(g);
}

Status fc_s8_avx2(const KernelCall& call) {
  FcGeometry g;
  if (!accepts(call, &g)) return Status::kInvalidArgument;
  if (call.workspace == nullptr || call.workspace_bytes < flat_bytes(g)) {
    return Status::kInvalidArgument;
  }
  if ((reinterpret_cast<uintptr_t>(call.workspace) & 31u) != 0) return Status::kMisaligned;
  int16_t* xf = static_cast<int16_t*>(call.workspace);
  if (call.inputs[0].dtype == DType::kU8) {
    run_typed<uint8_t>(call, g, xf);
  } else {
    run_typed<int8_t>(call, g, xf);
  }
  return Status::kOk;
}

}  // namespace avx2
}  // namespace ports
}  // namespace deeptam
