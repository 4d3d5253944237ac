// conv2d_s8_6x64c4_avx512vnni: 2-D convolution, int8 in/out, exact int32 accumulation with
// vpdpbusd (AVX-512 VNNI). Same contract as conv2d_s8_reference.
// Layouts: x NHWC s8 or u8 (pixel_stride >= C), per-tensor or per-channel zero points; weights
// OHWI s8, bias s32 [Cout], requant s32 [Cout, 4]; y NHWC s8 (pixel_stride >= Cout).
// Tile: up to 6 output pixels x 64 output channels (4 blocks of 16 lanes; 8 x 48, 12 x 32 and
// 12 x 16 for narrower groups), c4: each int32 lane takes 4 consecutive input channels.
// Packed constants (pack hook, once at Engine::init into the persistent arena; when run() gets
// call.packed == null, e.g. a direct call in a test, it packs them into its workspace first):
//   weights [Cout/16][kh][kw][Cin/4][16][4], corrected bias, requant constants, padded-tap u8 zp.
// Per run: input rows converted to u8 (+128) with zp-filled pads in a row cache of kh rows, so
// borders are exact and the microkernel has no branches. A 1x1 stride-1 unpadded conv on an
// image narrower than 64 pixels (and at most 256 KiB of converted input) runs as one row of
// h * w pixels (in_w := h * w, in_h := 1 in the formulas below).
// supports(): everything conv2d_s8_reference accepts with kh <= 16 and weights < 2^31 bytes.
// pack_bytes: P = align64(nocb*kh*kw*k4*64) + align64(nocb*64) + nocb*320 + align64(k4*4).
// Workspace: P + (kh + 1) * align64(Wp * k4 * 4) + 64, Wp = in_w + pad_left + pad_right. It
//   always includes P (the no-pack case): the ABI gives workspace() no way to know that the
//   engine will pack, so under the engine P bytes of scratch stay unused.
// Requantization matches lib/kernels/requant.h (bit-exact, see conv_s8_core_avx512vnni.h).
#include "ports/x86/conv_s8_core_avx512vnni.h"

namespace deeptam {
namespace ports {
namespace avx512vnni {
namespace {

struct ConvLayout {
  InputCoding ic;
  int32_t nocb = 0, wp = 0, slots = 0;
  // Packed region [0, pack_total): weights, bias, rq, zpu; then the per-run row cache.
  size_t weights = 0, bias = 0, rq = 0, zpu = 0, pack_total = 0, rows = 0, row_bytes = 0, total = 0;
};

ConvLayout conv_layout(const ConvGeometry& g, const TensorView& x) {
  ConvLayout l;
  l.ic.flip = x.dtype == DType::kS8;
  l.ic.cin = g.in_c;
  l.ic.k4 = (g.in_c + 3) / 4;
  l.ic.cin4 = 4 * l.ic.k4;
  l.nocb = (g.out_c + kLanes - 1) / kLanes;
  l.wp = g.in_w + g.pad_left + g.pad_right;
  l.slots = g.kernel_h;
  const size_t packed =
      static_cast<size_t>(int64_t{l.nocb} * g.kernel_h * g.kernel_w * l.ic.k4 * kBlockBytes);
  l.row_bytes = align_up(static_cast<size_t>(int64_t{l.wp} * l.ic.cin4));
  l.weights = 0;
  l.bias = l.weights + align_up(packed);
  l.rq = l.bias + align_up(static_cast<size_t>(l.nocb * kLanes * 4));
  l.zpu = l.rq + static_cast<size_t>(l.nocb) * sizeof(RequantBlock);
  l.pack_total = l.zpu + align_up(static_cast<size_t>(l.ic.cin4));
  l.rows = l.pack_total;
  l.total = l.rows + static_cast<size_t>(l.slots + 1) * l.row_bytes + kAlign;
  return l;
}

bool geometry_ok(const KernelCall& call, ConvGeometry* g) {
  if (!conv_geometry(call, /*transposed=*/false, /*s8=*/true, g) || !conv_s8_types_ok(call)) {
    return false;
  }
  if (!input_zero_points_ok(call.inputs[0])) return false;
  if (g->kernel_h > 16 || g->out_h < 1 || g->out_w < 1) return false;
  if (call.inputs[1].elements() >= (int64_t{1} << 31) - 64) return false;
  // A 1x1, stride-1, unpadded conv maps pixel p to pixel p, and NHWC pixels of an image are
  // uniformly spaced (tensor.h), so narrow images run as one row of h * w pixels: full tiles
  // instead of one short row per tile (bounded, since the row cache then holds the image).
  const int64_t image_bytes = int64_t{g->in_h} * g->in_w * 4 * ((g->in_c + 3) / 4);
  if (g->kernel_h == 1 && g->kernel_w == 1 && g->stride_h == 1 && g->stride_w == 1 &&
      g->pad_top == 0 && g->pad_bottom == 0 && g->pad_left == 0 && g->pad_right == 0 &&
      g->in_h > 1 && g->in_w < 64 && image_bytes <= (int64_t{1} << 18)) {
    g->in_w *= g->in_h;
    g->out_w = g->in_w;
    g->in_h = g->out_h = 1;
  }
  return true;
}

}  // namespace

bool conv2d_s8_6x64c4_avx512vnni_supports(const KernelCall& call) {
  ConvGeometry g;
  return geometry_ok(call, &g);
}

size_t conv2d_s8_6x64c4_avx512vnni_workspace(const KernelCall& call) {
  ConvGeometry g;
  if (!geometry_ok(call, &g)) return 0;
  return conv_layout(g, call.inputs[0]).total;
}

size_t conv2d_s8_6x64c4_avx512vnni_pack_bytes(const KernelCall& call) {
  ConvGeometry g;
  if (!geometry_ok(call, &g)) return 0;
  return conv_layout(g, call.inputs[0]).pack_total;
}

namespace {

void pack_conv(const KernelCall& call, const ConvGeometry& g, const ConvLayout& l, uint8_t* dst) {
  const TensorView& x = call.inputs[0];
  uint8_t* zpu = dst + l.zpu;
  pack_zero_points(x, l.ic, zpu);
  const int32_t taps = g.kernel_h * g.kernel_w;
  PackSpec ps;
  ps.w = call.inputs[1].as<const int8_t>();
  ps.cout = g.out_c;
  ps.cin = g.in_c;
  ps.taps = taps;
  ps.sub_taps = taps;
  pack_weights(ps, l.ic, zpu, call.inputs[2].as<const int32_t>(),
               reinterpret_cast<int8_t*>(dst + l.weights),
               reinterpret_cast<int32_t*>(dst + l.bias));
  pack_requant(call.inputs[3].as<const int32_t>(), g.out_c,
               reinterpret_cast<RequantBlock*>(dst + l.rq));
}

}  // namespace

Status conv2d_s8_6x64c4_avx512vnni_pack(const KernelCall& call, void* packed) {
  ConvGeometry g;
  if (!geometry_ok(call, &g) || packed == nullptr) return Status::kInvalidArgument;
  pack_conv(call, g, conv_layout(g, call.inputs[0]), static_cast<uint8_t*>(packed));
  return Status::kOk;
}

Status conv2d_s8_6x64c4_avx512vnni(const KernelCall& call) {
  ConvGeometry g;
  if (!geometry_ok(call, &g)) return Status::kInvalidArgument;
  const TensorView& x = call.inputs[0];
  const TensorView& y = call.outputs[0];
  const ConvLayout l = conv_layout(g, x);
  if (call.workspace == nullptr || call.workspace_bytes < l.total) return Status::kInvalidArgument;
  uint8_t* ws = static_cast<uint8_t*>(call.workspace);
  const uint8_t* pk = static_cast<const uint8_t*>(call.packed);
  if (pk == nullptr) {
    pack_conv(call, g, l, ws);
    pk = ws;
  }
  const int8_t* packed = reinterpret_cast<const int8_t*>(pk + l.weights);
  const int32_t* bias = reinterpret_cast<const int32_t*>(pk + l.bias);
  const RequantBlock* rq = reinterpret_cast<const RequantBlock*>(pk + l.rq);
  const uint8_t* zpu = pk + l.zpu;
  const int32_t taps = g.kernel_h * g.kernel_w;

  RowCache rc = make_row_cache(ws + l.rows, l.row_bytes, l.slots, x, g.in_h, g.in_w, g.pad_left,
                               l.ic, zpu, l.wp);

  TileArgs t;
  t.th = g.kernel_h;
  t.tw = g.kernel_w;
  t.k4 = l.ic.k4;
  t.pix_step = int64_t{g.stride_w} * l.ic.cin4;
  t.weights = packed;
  t.block_stride = int64_t{taps} * l.ic.k4 * kBlockBytes;
  t.bias = bias;
  t.rq = rq;
  t.out_step = y.pixel_stride;
  const int32_t zp_out = y.zero_point();
  t.zp2p1 = 2 * zp_out + 1;
  t.qmin = activation_qmin(g.activation, zp_out);
  const int64_t taps_rows = g.kernel_h;
  // The tile is a range of the output view's rows; a flattened image (one row of h * w pixels,
  // see geometry_ok) computes the pixels of those rows.
  const bool flattened = g.out_h != y.h;
  for (int32_t b = 0; b < g.batch; ++b) {
    int32_t y0 = 0, y1 = 0;
    if (!tile_rows(call, b, y.h, &y0, &y1)) continue;
    rc.reset(x.pixel<const uint8_t>(b, 0, 0));
    if (flattened) {
      t.rows[0] = rc.row(0) + int64_t{y0} * y.w * t.pix_step;
      t.out = y.pixel<int8_t>(b, y0, 0);
      run_all_blocks(t, g.out_c, (y1 - y0) * y.w);
      continue;
    }
    for (int32_t oy = y0; oy < y1; ++oy) {
      for (int64_t u = 0; u < taps_rows; ++u) {
        t.rows[u] = rc.row(oy * g.stride_h + static_cast<int32_t>(u) - g.pad_top);
      }
      t.out = y.pixel<int8_t>(b, oy, 0);
      run_all_blocks(t, g.out_c, g.out_w);
    }
  }
  return Status::kOk;
}

}  // namespace avx512vnni
}  // namespace ports
}  // namespace deeptam
