// tconv2d_s8_neon: transposed 2-D convolution (scatter form of deeptam/ops.h), int8 in/out,
// exact int32 accumulator, plain NEON (aarch64 ASIMD, or armv7 NEON behind the HWCAP_NEON check:
// -mfpu=neon on this object only). Per-channel weights (OHWI, quant axis 0).
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin; zero points per tensor or per channel), weights
// OHWI [Cout, kh, kw, Cin] s8, bias s32 [Cout], requant s32 [Cout, 4], y NHWC s8 (pixel_stride >=
// Cout); the output size is the output view's.
// Method: the gather form splits by output phase (ry, rx) = ((Y + pt) mod sh, (X + pl) mod sw).
// Output row Y reads input rows by - t (by = (Y + pt) / sh) with taps u = ry + sh t; output
// pixels of x-phase rx read the contiguous input pixels bx - nv + 1 .. bx with taps
// v = rx + sw (nv - 1 - j), so weights packed per phase in that order reduce over one contiguous
// vector of K = nv * Cin values, exactly like conv2d_s8_neon. The row buffer holds int16 x - zp
// (0 outside the input, so those taps contribute nothing); products are int16 x int16 -> int32
// (VMLAL by lane), never accumulated in saturating int16 lanes. Register tile: kMr output pixels
// of one phase (8 on aarch64, 4 on armv7) x 8 output channels.
// supports(): tconv2d_s8_reference's contract, with zero points present at plan time and in range.
// Packed (pack_bytes(), filled once by pack() at init): ceil(Cout/8) * 8 * (sum_ry nu(ry)) *
// (sum_rx Kp(rx)) * 2 bytes of int16 weights (nu(r) = ceil((kh - r) / sh), Kp = round_up(nv *
// Cin, 4)), then 5 * ceil(Cout/8) * 32 bytes of bias and requant arrays. Workspace: zero points
// (Cin * 2 bytes) and row buffer ((ceil(kh / sh) * row_w * Cin + 16) * 2 bytes), plus the packed
// size again so that run() can pack itself when call.packed is null.
// Requantization matches lib/kernels/requant.h (VRSHL/SRSHL: exact round half toward +inf).
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/conv.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace ports {
namespace neon {
namespace {

constexpr int32_t kNr = 8;  // output channels per block
#if defined(__aarch64__)
constexpr int32_t kMr = 8;  // output pixels per tile (32 vector registers)
#else
constexpr int32_t kMr = 4;  // 16 quad registers on armv7
#endif
constexpr int32_t kSlack = 16;  // int16 elements after the row buffer (Kp over-read is <= 3)

size_t align64(size_t v) { return (v + 63) & ~size_t{63}; }

// Taps of phase r on one axis: r, r + s, ... < k.
int32_t phase_taps(int32_t r, int32_t k, int32_t s) { return r < k ? (k - r + s - 1) / s : 0; }
int32_t round4(int32_t v) { return (v + 3) & ~3; }

struct Layout {
  int32_t blocks = 0, nu_total = 0, kp_total = 0, nu_max = 0, nv_max = 0, ix0 = 0, row_w = 0;
  size_t weights = 0, params = 0, packed = 0;       // packed region: offsets, size
  size_t zp = 0, rows = 0, scratch = 0, total = 0;  // scratch region; total = scratch + packed
};

Layout layout(const ConvGeometry& g) {
  Layout l;
  l.blocks = (g.out_c + kNr - 1) / kNr;
  for (int32_t r = 0; r < g.stride_h; ++r) l.nu_total += phase_taps(r, g.kernel_h, g.stride_h);
  for (int32_t r = 0; r < g.stride_w; ++r) {
    l.kp_total += round4(phase_taps(r, g.kernel_w, g.stride_w) * g.in_c);
  }
  l.nu_max = phase_taps(0, g.kernel_h, g.stride_h);
  l.nv_max = phase_taps(0, g.kernel_w, g.stride_w);
  l.ix0 = g.pad_left / g.stride_w - l.nv_max + 1;
  l.row_w = (g.out_w - 1 + g.pad_left) / g.stride_w - l.ix0 + 1;
  const size_t w_bytes = size_t(l.blocks) * kNr * size_t(l.nu_total) * size_t(l.kp_total) * 2;
  const size_t p_bytes = size_t{5} * size_t(l.blocks) * kNr * sizeof(int32_t);
  const size_t row_bytes = (size_t(l.nu_max) * size_t(l.row_w) * size_t(g.in_c) + kSlack) * 2;
  l.weights = 0;
  l.params = align64(l.weights + w_bytes);
  l.packed = align64(l.params + p_bytes);
  l.zp = 0;
  l.rows = align64(l.zp + size_t(g.in_c) * 2);
  l.scratch = align64(l.rows + row_bytes);
  l.total = l.scratch + l.packed;
  return l;
}

// Element offset of phase (ry, rx) in the packed weights:
// [ry][rx][block][t][Kp(rx)][16].
size_t phase_offset(const ConvGeometry& g, const Layout& l, int32_t ry, int32_t rx) {
  int32_t nu_before = 0, kp_before = 0;
  for (int32_t r = 0; r < ry; ++r) nu_before += phase_taps(r, g.kernel_h, g.stride_h);
  for (int32_t r = 0; r < rx; ++r)
    kp_before += round4(phase_taps(r, g.kernel_w, g.stride_w) * g.in_c);
  const int32_t nu = phase_taps(ry, g.kernel_h, g.stride_h);
  return size_t(l.blocks) * kNr *
         (size_t(nu_before) * size_t(l.kp_total) + size_t(nu) * size_t(kp_before));
}

bool zero_points_ok(const TensorView& x) {
  const QuantParams& q = x.quant;
  if (q.zero_point == nullptr) return false;
  const int32_t lo = x.dtype == DType::kU8 ? 0 : -128;
  for (int32_t c = 0; c < q.count; ++c) {
    if (q.zero_point[c] < lo || q.zero_point[c] > lo + 255) return false;
  }
  return true;
}

bool accepts(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/true, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  return zero_points_ok(call.inputs[0]);
}

// Requantizes 4 accumulators; sp/sn hold shift - 31 (a right shift by 31 -
// shift in VRSHL).
__attribute__((always_inline)) inline int32x4_t requant4(int32x4_t acc, const int32_t* mp,
                                                         const int32_t* sp, const int32_t* mn,
                                                         const int32_t* sn, int32x4_t zp,
                                                         int32x4_t qmin, int32x4_t qmax) {
  const uint32x4_t neg = vcltq_s32(acc, vdupq_n_s32(0));
  const int32x4_t m = vbslq_s32(neg, vld1q_s32(mn), vld1q_s32(mp));
  const int32x4_t s = vbslq_s32(neg, vld1q_s32(sn), vld1q_s32(sp));
  const int64x2_t lo =
      vrshlq_s64(vmull_s32(vget_low_s32(acc), vget_low_s32(m)), vmovl_s32(vget_low_s32(s)));
  const int64x2_t hi =
      vrshlq_s64(vmull_s32(vget_high_s32(acc), vget_high_s32(m)), vmovl_s32(vget_high_s32(s)));
  // Saturating to int32 first is exact: zp is in [-128, 127] and the clamp is
  // within int8.
  const int32x4_t q = vqaddq_s32(vcombine_s32(vqmovn_s64(lo), vqmovn_s64(hi)), zp);
  return vminq_s32(vmaxq_s32(q, qmin), qmax);
}

void pack(const KernelCall& call, const ConvGeometry& g, const Layout& l, uint8_t* ws) {
  const int8_t* w = call.inputs[1].as<const int8_t>();
  const int32_t* bias = call.inputs[2].as<const int32_t>();
  const int32_t* table = call.inputs[3].as<const int32_t>();
  const int32_t cin = g.in_c;
  auto wat = [&](int32_t o, int32_t u, int32_t v) {
    return w + ((int64_t{o} * g.kernel_h + u) * g.kernel_w + v) * cin;
  };
  int16_t* base = reinterpret_cast<int16_t*>(ws + l.weights);
  for (int32_t ry = 0; ry < g.stride_h; ++ry) {
    const int32_t nu = phase_taps(ry, g.kernel_h, g.stride_h);
    for (int32_t rx = 0; rx < g.stride_w; ++rx) {
      const int32_t nv = phase_taps(rx, g.kernel_w, g.stride_w);
      const int32_t kdim = nv * cin, kp = round4(kdim);
      int16_t* pw = base + phase_offset(g, l, ry, rx);
      for (int32_t ob = 0; ob < l.blocks; ++ob) {
        for (int32_t t = 0; t < nu; ++t) {
          const int32_t u = ry + g.stride_h * t;
          for (int32_t k = 0; k < kp; ++k) {
            for (int32_t j = 0; j < kNr; ++j) {
              const int32_t o = ob * kNr + j;
              if (o >= g.out_c || k >= kdim) {
                *pw++ = 0;
                continue;
              }
              const int32_t v = rx + g.stride_w * (nv - 1 - k / cin);
              *pw++ = int16_t{wat(o, u, v)[k % cin]};
            }
          }
        }
      }
    }
  }
  const int32_t n = l.blocks * kNr;
  int32_t* p = reinterpret_cast<int32_t*>(ws + l.params);
  for (int32_t o = 0; o < n; ++o) {
    const bool live = o < g.out_c;
    const RequantChannel rc = live ? requant_channel(table, o) : RequantChannel{0, 0, 0, 0};
    p[o] = live ? bias[o] : 0;
    p[n + o] = rc.mult_pos;
    p[2 * n + o] = rc.shift_pos - 31;
    p[3 * n + o] = rc.mult_neg;
    p[4 * n + o] = rc.shift_neg - 31;
  }
}

template <typename T>
void fill_rows(const TensorView& x, const ConvGeometry& g, const Layout& l, int32_t b, int32_t by,
               int32_t nu, const int16_t* zp, int16_t* rows) {
  const size_t cin = size_t(g.in_c);
  for (int32_t t = 0; t < nu; ++t) {
    int16_t* dst = rows + size_t(t) * size_t(l.row_w) * cin;
    const int32_t iy = by - t;
    for (int32_t p = 0; p < l.row_w; ++p, dst += cin) {
      const int32_t ix = p + l.ix0;
      if (iy < 0 || iy >= g.in_h || ix < 0 || ix >= g.in_w) {
        std::memset(dst, 0, cin * sizeof(int16_t));
        continue;
      }
      const T* src = x.pixel<const T>(b, iy, ix);
      size_t c = 0;
      for (; c + 8 <= cin; c += 8) {
        int16x8_t v;
        if (std::is_signed<T>::value) {
          v = vmovl_s8(vld1_s8(reinterpret_cast<const int8_t*>(src + c)));
        } else {
          v = vreinterpretq_s16_u16(vmovl_u8(vld1_u8(reinterpret_cast<const uint8_t*>(src + c))));
        }
        vst1q_s16(dst + c, vsubq_s16(v, vld1q_s16(zp + c)));
      }
      for (; c < cin; ++c) dst[c] = static_cast<int16_t>(int32_t{src[c]} - int32_t{zp[c]});
    }
  }
  std::memset(rows + size_t(nu) * size_t(l.row_w) * cin, 0, kSlack * sizeof(int16_t));
}

#define DEEPTAM_MLAL_LANE(L)                                       \
  do {                                                             \
    const int16x8_t wv = vld1q_s16(wp + 8 * (L));                  \
    const int16x4_t wl = vget_low_s16(wv), wh = vget_high_s16(wv); \
    for (int m = 0; m < kMr; ++m) {                                \
      acc[m][0] = vmlal_lane_s16(acc[m][0], wl, xv[m], L);         \
      acc[m][1] = vmlal_lane_s16(acc[m][1], wh, xv[m], L);         \
    }                                                              \
  } while (0)

// One tile: kMr pixels (x pointers into the row buffer for kernel row 0) x 8
// channels.
__attribute__((always_inline)) inline void tile(const int16_t* const* xp0, size_t row_step,
                                                const int16_t* wblock, int32_t kh, int32_t kpad,
                                                const int32_t* bias, int32x4_t acc[kMr][2]) {
  for (int m = 0; m < kMr; ++m) {
    acc[m][0] = vld1q_s32(bias);
    acc[m][1] = vld1q_s32(bias + 4);
  }
  const int16_t* wp = wblock;
  for (int32_t u = 0; u < kh; ++u) {
    const int16_t* xp[kMr];
    for (int m = 0; m < kMr; ++m) xp[m] = xp0[m] + size_t(u) * row_step;
    for (int32_t k = 0; k < kpad; k += 4, wp += 32) {
      int16x4_t xv[kMr];
      for (int m = 0; m < kMr; ++m) xv[m] = vld1_s16(xp[m] + k);
      DEEPTAM_MLAL_LANE(0);
      DEEPTAM_MLAL_LANE(1);
      DEEPTAM_MLAL_LANE(2);
      DEEPTAM_MLAL_LANE(3);
    }
  }
}

#undef DEEPTAM_MLAL_LANE

template <typename T>
void run_typed(const KernelCall& call, const ConvGeometry& g, const Layout& l, const uint8_t* pk,
               uint8_t* ws) {
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  int16_t* zp = reinterpret_cast<int16_t*>(ws + l.zp);
  for (int32_t c = 0; c < g.in_c; ++c) zp[c] = static_cast<int16_t>(quant_zero_point(x.quant, c));
  const int32_t n = l.blocks * kNr;
  const int32_t* p = reinterpret_cast<const int32_t*>(pk + l.params);
  const int16_t* wbase = reinterpret_cast<const int16_t*>(pk + l.weights);
  int16_t* rows = reinterpret_cast<int16_t*>(ws + l.rows);
  const size_t cin = size_t(g.in_c);
  const size_t row_step = size_t(l.row_w) * cin;
  const int32_t zp_out = y.zero_point();
  const int32x4_t vzp = vdupq_n_s32(zp_out);
  const int32x4_t vqmin = vdupq_n_s32(activation_qmin(g.activation, zp_out));
  const int32x4_t vqmax = vdupq_n_s32(127);
  for (int32_t b = 0; b < g.batch; ++b) {
    for (int32_t oy = 0; oy < g.out_h; ++oy) {
      const int32_t ry = (oy + g.pad_top) % g.stride_h, by = (oy + g.pad_top) / g.stride_h;
      const int32_t nu = phase_taps(ry, g.kernel_h, g.stride_h);
      fill_rows<T>(x, g, l, b, by, nu, zp, rows);
      for (int32_t rx = 0; rx < g.stride_w; ++rx) {
        const int32_t x_first = ((rx - g.pad_left) % g.stride_w + g.stride_w) % g.stride_w;
        if (x_first >= g.out_w) continue;
        const int32_t count = (g.out_w - 1 - x_first) / g.stride_w + 1;
        const int32_t nv = phase_taps(rx, g.kernel_w, g.stride_w);
        const int32_t kp = round4(nv * g.in_c);
        const int16_t* pw = wbase + phase_offset(g, l, ry, rx);
        for (int32_t ob = 0; ob < l.blocks; ++ob) {
          const int32_t c0 = ob * kNr;
          const int32_t nc = g.out_c - c0 < kNr ? g.out_c - c0 : kNr;
          for (int32_t i0 = 0; i0 < count; i0 += kMr) {
            const int32_t mr = count - i0 < kMr ? count - i0 : kMr;
            const int16_t* xp0[kMr];
            for (int m = 0; m < kMr; ++m) {
              const int32_t ox = x_first + g.stride_w * (i0 + (m < mr ? m : mr - 1));
              const int32_t start = (ox + g.pad_left) / g.stride_w - nv + 1 - l.ix0;
              xp0[m] = rows + size_t(start) * cin;
            }
            int32x4_t acc[kMr][2];
            tile(xp0, row_step, pw + size_t(ob) * size_t(nu) * size_t(kp) * kNr, nu, kp, p + c0,
                 acc);
            for (int m = 0; m < mr; ++m) {
              const int32x4_t q0 = requant4(acc[m][0], p + n + c0, p + 2 * n + c0, p + 3 * n + c0,
                                            p + 4 * n + c0, vzp, vqmin, vqmax);
              const int32x4_t q1 =
                  requant4(acc[m][1], p + n + c0 + 4, p + 2 * n + c0 + 4, p + 3 * n + c0 + 4,
                           p + 4 * n + c0 + 4, vzp, vqmin, vqmax);
              const int8x8_t v = vmovn_s16(vcombine_s16(vmovn_s32(q0), vmovn_s32(q1)));
              int8_t* dst = y.pixel<int8_t>(b, oy, x_first + g.stride_w * (i0 + m)) + c0;
              if (nc == kNr) {
                vst1_s8(dst, v);
              } else {
                int8_t tmp[kNr];
                vst1_s8(tmp, v);
                std::memcpy(dst, tmp, size_t(nc));
              }
            }
          }
        }
      }
    }
  }
}

}  // namespace

bool tconv2d_s8_neon_supports(const KernelCall& call) {
  ConvGeometry g;
  return accepts(call, &g);
}

// Scratch plus room to pack into when the caller did not run the init-time pack step.
size_t tconv2d_s8_neon_workspace(const KernelCall& call) {
  ConvGeometry g;
  if (!accepts(call, &g)) return 0;
  return layout(g).total;
}

size_t tconv2d_s8_neon_pack_bytes(const KernelCall& call) {
  ConvGeometry g;
  if (!accepts(call, &g)) return 0;
  return layout(g).packed;
}

Status tconv2d_s8_neon_pack(const KernelCall& call, void* packed) {
  ConvGeometry g;
  if (!accepts(call, &g) || packed == nullptr) return Status::kInvalidArgument;
  if (call.inputs[1].data == nullptr || call.inputs[2].data == nullptr ||
      call.inputs[3].data == nullptr) {
    return Status::kInvalidArgument;
  }
  if ((reinterpret_cast<uintptr_t>(packed) & 63u) != 0) return Status::kMisaligned;
  pack(call, g, layout(g), static_cast<uint8_t*>(packed));
  return Status::kOk;
}

Status tconv2d_s8_neon(const KernelCall& call) {
  ConvGeometry g;
  if (!accepts(call, &g)) return Status::kInvalidArgument;
  const Layout l = layout(g);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  const size_t need = pk != nullptr ? l.scratch : l.total;
  if (call.workspace == nullptr || call.workspace_bytes < need) return Status::kInvalidArgument;
  if ((reinterpret_cast<uintptr_t>(call.workspace) & 63u) != 0 ||
      (reinterpret_cast<uintptr_t>(pk) & 63u) != 0) {
    return Status::kMisaligned;
  }
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  if (pk == nullptr) {  // no init-time pack: pack behind the scratch region, every run
    pack(call, g, l, ws + l.scratch);
    pk = ws + l.scratch;
  }
  if (call.inputs[0].dtype == DType::kU8) {
    run_typed<uint8_t>(call, g, l, pk, ws);
  } else {
    run_typed<int8_t>(call, g, l, pk, ws);
  }
  return Status::kOk;
}

}  // namespace neon
}  // namespace ports
}  // namespace deeptam
