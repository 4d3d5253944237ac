// tconv2d_s8_avx512vnni: transposed 2-D convolution (scatter form of deeptam/ops.h), int8 in/out,
// per-channel weights, exact int32 accumulation with vpdpbusd. Same contract as
// tconv2d_s8_reference.
// Layouts: x NHWC s8 or u8 (pixel_stride >= Cin), per-tensor or per-channel zero points; weights
// OHWI s8 [Cout, kh, kw, Cin] (quant axis 0), bias s32, requant s32 [Cout, 4]; y NHWC s8
// (pixel_stride >= Cout), size from the output view.
// Method: the output splits into sh*sw phase classes (ry, rx) = ((Y + pt) mod sh, (X + pl) mod sw);
// each class is a stride-1 VALID correlation of the padded input with a JH x JW sub-kernel
// (JH = ceil(kh/sh), JW = ceil(kw/sw); tap (a, b) is w[ry + (JH-1-a) sh, rx + (JW-1-b) sw], zero
// past the kernel). Out-of-range input rows/columns hold zp_in, so they contribute nothing.
// The 6x64c4 microkernel of conv2d_s8_6x64c4_avx512vnni runs every class (output pixel step sw).
// Packed constants (pack hook, once at Engine::init; packed into the workspace by run() when
// call.packed is null): the sh*sw sub-kernels, their corrected biases, requant constants, zpu.
// supports(): everything tconv2d_s8_reference accepts with JH <= 16 and weights < 2^31 bytes.
// pack_bytes: P = align64(sh*sw*nocb*JH*JW*k4*64) + align64(sh*sw*nocb*64) + nocb*320
//            + align64(4*k4).
// Workspace: P + (JH + 1) * align64(Wp * 4 * k4) + 64, Wp = JW - 1 + max(in_w, mmax + 1),
//            mmax = (out_w - 1 + pl) / sw. P is always included (the no-pack case; see
//            conv2d_s8_6x64c4_avx512vnni.cc).
// Requantization matches lib/kernels/requant.h (bit-exact, see conv_s8_core_avx512vnni.h).
#include "ports/x86/conv_s8_core_avx512vnni.h"

namespace deeptam {
namespace ports {
namespace avx512vnni {
namespace {

struct TconvLayout {
  InputCoding ic;
  int32_t nocb = 0, jh = 0, jw = 0, classes = 0, left = 0, wp = 0;
  size_t class_weights = 0;  // bytes of one class's packed sub-kernel
  size_t weights = 0, bias = 0, rq = 0, zpu = 0, pack_total = 0, rows = 0, row_bytes = 0, total = 0;
};

TconvLayout tconv_layout(const ConvGeometry& g, const TensorView& x) {
  TconvLayout l;
  l.ic.flip = x.dtype == DType::kS8;
  l.ic.cin = g.in_c;
  l.ic.k4 = (g.in_c + 3) / 4;
  l.ic.cin4 = 4 * l.ic.k4;
  l.nocb = (g.out_c + kLanes - 1) / kLanes;
  l.jh = (g.kernel_h + g.stride_h - 1) / g.stride_h;
  l.jw = (g.kernel_w + g.stride_w - 1) / g.stride_w;
  l.classes = g.stride_h * g.stride_w;
  l.left = l.jw - 1;
  const int32_t mmax = (g.out_w - 1 + g.pad_left) / g.stride_w;
  l.wp = l.left + (g.in_w > mmax + 1 ? g.in_w : mmax + 1);
  l.class_weights = static_cast<size_t>(int64_t{l.nocb} * l.jh * l.jw * l.ic.k4 * kBlockBytes);
  l.row_bytes = align_up(static_cast<size_t>(int64_t{l.wp} * l.ic.cin4));
  l.weights = 0;
  l.bias = align_up(l.class_weights * static_cast<size_t>(l.classes));
  l.rq = l.bias + align_up(static_cast<size_t>(int64_t{l.classes} * l.nocb * kLanes * 4));
  l.zpu = l.rq + static_cast<size_t>(l.nocb) * sizeof(RequantBlock);
  l.pack_total = l.zpu + align_up(static_cast<size_t>(l.ic.cin4));
  l.rows = l.pack_total;
  l.total = l.rows + static_cast<size_t>(l.jh + 1) * l.row_bytes + kAlign;
  return l;
}

bool geometry_ok(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/true, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  if (!input_zero_points_ok(call.inputs[0])) return false;
  if ((g->kernel_h + g->stride_h - 1) / g->stride_h > 16) return false;
  if (g->kernel_w * g->kernel_h > 4096) return false;
  return call.inputs[1].elements() < (int64_t{1} << 31) - 64;
}

}  // namespace

bool tconv2d_s8_avx512vnni_supports(const KernelCall& call) {
  ConvGeometry g;
  return geometry_ok(call, &g);
}

size_t tconv2d_s8_avx512vnni_workspace(const KernelCall& call) {
  ConvGeometry g;
  if (!geometry_ok(call, &g)) return 0;
  return tconv_layout(g, call.inputs[0]).total;
}

size_t tconv2d_s8_avx512vnni_pack_bytes(const KernelCall& call) {
  ConvGeometry g;
  if (!geometry_ok(call, &g)) return 0;
  return tconv_layout(g, call.inputs[0]).pack_total;
}

namespace {

void pack_tconv(const KernelCall& call, const ConvGeometry& g, const TconvLayout& l, uint8_t* dst) {
  const TensorView& x = call.inputs[0];
  int8_t* packed = reinterpret_cast<int8_t*>(dst + l.weights);
  int32_t* bias = reinterpret_cast<int32_t*>(dst + l.bias);
  uint8_t* zpu = dst + l.zpu;
  pack_zero_points(x, l.ic, zpu);
  // One sub-kernel per phase class.
  int32_t src_tap[4096];
  PackSpec ps;
  ps.w = call.inputs[1].as<const int8_t>();
  ps.cout = g.out_c;
  ps.cin = g.in_c;
  ps.taps = g.kernel_h * g.kernel_w;
  ps.sub_taps = l.jh * l.jw;
  ps.src_tap = src_tap;
  for (int32_t ry = 0; ry < g.stride_h; ++ry) {
    for (int32_t rx = 0; rx < g.stride_w; ++rx) {
      for (int32_t a = 0; a < l.jh; ++a) {
        for (int32_t bb = 0; bb < l.jw; ++bb) {
          const int32_t u = ry + (l.jh - 1 - a) * g.stride_h;
          const int32_t v = rx + (l.jw - 1 - bb) * g.stride_w;
          src_tap[a * l.jw + bb] = (u < g.kernel_h && v < g.kernel_w) ? u * g.kernel_w + v : -1;
        }
      }
      const int32_t cls = ry * g.stride_w + rx;
      pack_weights(ps, l.ic, zpu, call.inputs[2].as<const int32_t>(),
                   packed + l.class_weights * static_cast<size_t>(cls),
                   bias + int64_t{cls} * l.nocb * kLanes);
    }
  }
  pack_requant(call.inputs[3].as<const int32_t>(), g.out_c,
               reinterpret_cast<RequantBlock*>(dst + l.rq));
}

}  // namespace

Status tconv2d_s8_avx512vnni_pack(const KernelCall& call, void* packed) {
  ConvGeometry g;
  if (!geometry_ok(call, &g) || packed == nullptr) return Status::kInvalidArgument;
  pack_tconv(call, g, tconv_layout(g, call.inputs[0]), static_cast<uint8_t*>(packed));
  return Status::kOk;
}

Status tconv2d_s8_avx512vnni(const KernelCall& call) {
  ConvGeometry g;
  if (!geometry_ok(call, &g)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const TconvLayout l = tconv_layout(g, x);
  if (call.workspace == nullptr || call.workspace_bytes < l.total) return Status::kInvalidArgument;
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  if (pk == nullptr) {
    pack_tconv(call, g, l, ws);
    pk = ws;
  }
  const int8_t* packed = reinterpret_cast<const int8_t*>(pk + l.weights);
  const int32_t* bias = reinterpret_cast<const int32_t*>(pk + l.bias);
  const RequantBlock* rq = reinterpret_cast<const RequantBlock*>(pk + l.rq);
  const uint8_t* zpu = pk + l.zpu;

  RowCache rc =
      make_row_cache(ws + l.rows, l.row_bytes, l.jh, x, g.in_h, g.in_w, l.left, l.ic, zpu, l.wp);

  TileArgs t;
  t.th = l.jh;
  t.tw = l.jw;
  t.k4 = l.ic.k4;
  t.pix_step = l.ic.cin4;
  t.block_stride = int64_t{l.jh} * l.jw * l.ic.k4 * kBlockBytes;
  t.rq = rq;
  t.out_step = int64_t{g.stride_w} * y.pixel_stride;
  const int32_t zp_out = y.zero_point();
  t.zp2p1 = 2 * zp_out + 1;
  t.qmin = activation_qmin(g.activation, zp_out);
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, g.out_h, &y0, &y1)) continue;
    rc.reset(x.pixel<const uint8_t>(b, 0, 0));
    for (int32_t oy = y0; oy < y1; ++oy) {
      const int32_t ry = (oy + g.pad_top) % g.stride_h;
      const int32_t my = (oy + g.pad_top) / g.stride_h;
      const uint8_t* rows[16];
      for (int32_t a = 0; a < l.jh; ++a) rows[a] = rc.row(my - (l.jh - 1) + a);
      for (int32_t rx = 0; rx < g.stride_w; ++rx) {
        const int32_t x0 = ((rx - g.pad_left) % g.stride_w + g.stride_w) % g.stride_w;
        if (x0 >= g.out_w) continue;
        const int32_t m0 = (x0 + g.pad_left) / g.stride_w;
        const int32_t count = (g.out_w - 1 - x0) / g.stride_w + 1;
        for (int32_t a = 0; a < l.jh; ++a) t.rows[a] = rows[a] + int64_t{m0} * l.ic.cin4;
        const int32_t cls = ry * g.stride_w + rx;
        t.weights = packed + l.class_weights * static_cast<size_t>(cls);
        t.bias = bias + int64_t{cls} * l.nocb * kLanes;
        t.out = y.pixel<int8_t>(b, oy, x0);
        run_all_blocks(t, g.out_c, count);
      }
    }
  }
  return Status::kOk;
}

}  // namespace avx512vnni
}  // namespace ports
}  // namespace deeptam
