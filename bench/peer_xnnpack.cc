// XNNPACK peer of `deeptam bench --layers --peers` (Debian libxnnpack-dev, Feb 2022 snapshot):
// conv2d as xnn_create_convolution2d_nhwc_qc8 (per-channel weight scales), tconv2d as
// xnn_create_deconvolution2d_nhwc_qs8 (per-tensor: XNNPACK has no per-channel deconvolution),
// fc as fully_connected_nc_qs8. No fused leaky ReLU (XNNPACK qs8 convs clamp only), no
// threadpool (single thread). Built only when CMake finds XNNPACK (DEEPTAM_BENCH_HAVE_XNNPACK).
#include <xnnpack.h>

#include <string>
#include <vector>

#include "bench/layer_bench.h"

namespace deeptam {
namespace bench {

bool xnnpack_available() { return xnn_initialize(nullptr) == xnn_status_success; }

double xnnpack_ms(const Layer& l, int min_iters, double min_ms, std::string* note) {
  if (xnn_initialize(nullptr) != xnn_status_success) {
    *note = "xnn_initialize failed";
    return -1.0;
  }
  const auto* x = static_cast<const int8_t*>(l.x.data);
  auto* y = static_cast<int8_t*>(l.y.data);
  const auto* w = static_cast<const int8_t*>(l.w.data);
  const auto* b = static_cast<const int32_t*>(l.b.data);
  const auto u = [](int v) { return static_cast<uint32_t>(v); };
  const int8_t zx = static_cast<int8_t>(l.x_zp), zy = static_cast<int8_t>(l.y_zp);
  xnn_operator_t op = nullptr;
  xnn_status st = xnn_status_success;
  if (l.op == OpType::kConv2d) {
    st = xnn_create_convolution2d_nhwc_qc8(
        u(l.attrs[attr::kPadTop]), u(l.attrs[attr::kPadRight]), u(l.attrs[attr::kPadBottom]),
        u(l.attrs[attr::kPadLeft]), u(l.w.h), u(l.w.w), u(l.stride_h()), u(l.stride_w()), 1, 1, 1,
        static_cast<size_t>(l.x.c), static_cast<size_t>(l.cout()), static_cast<size_t>(l.x.c),
        static_cast<size_t>(l.y.c), zx, l.x_scale, l.w_scales.data(), w, b, zy, l.y_scale, -128,
        127, 0, &op);
    if (st == xnn_status_success) {
      st = xnn_setup_convolution2d_nhwc_qc8(op, static_cast<size_t>(l.x.n),
                                            static_cast<size_t>(l.x.h), static_cast<size_t>(l.x.w),
                                            x, y, nullptr);
    }
    *note = "per-channel";
  } else if (l.op == OpType::kTConv2d) {
    // out = s*(in-1) + adj + k - pt - pb, adj in [0, s)
    const int pt = l.attrs[attr::kPadTop], pl = l.attrs[attr::kPadLeft];
    int pb = (l.x.h - 1) * l.stride_h() + l.w.h - pt - l.y.h;
    int pr = (l.x.w - 1) * l.stride_w() + l.w.w - pl - l.y.w;
    const int ah = pb < 0 ? -pb : 0, aw = pr < 0 ? -pr : 0;
    pb = pb < 0 ? 0 : pb;
    pr = pr < 0 ? 0 : pr;
    if (ah >= l.stride_h() || aw >= l.stride_w()) {
      *note = "unsupported output size";
      return -1.0;
    }
    st = xnn_create_deconvolution2d_nhwc_qs8(
        u(pt), u(pr), u(pb), u(pl), u(l.w.h), u(l.w.w), u(l.stride_h()), u(l.stride_w()), 1, 1, 1,
        static_cast<size_t>(l.x.c), static_cast<size_t>(l.cout()), static_cast<size_t>(l.x.c),
        static_cast<size_t>(l.y.c), zx, l.x_scale, l.w_scales[0], w, b, zy, l.y_scale, -128, 127, 0,
        &op);
    if (st == xnn_status_success) {
      st = xnn_setup_deconvolution2d_nhwc_qs8(
          op, static_cast<size_t>(l.x.n), static_cast<size_t>(l.x.h), static_cast<size_t>(l.x.w),
          u(ah), u(aw), x, y, nullptr);
    }
    *note = "per-tensor";
  } else {
    const size_t nin =
        static_cast<size_t>(l.x.h) * static_cast<size_t>(l.x.w) * static_cast<size_t>(l.x.c);
    st = xnn_create_fully_connected_nc_qs8(nin, static_cast<size_t>(l.cout()), nin,
                                           static_cast<size_t>(l.y.c), zx, l.x_scale, l.w_scales[0],
                                           w, b, zy, l.y_scale, -128, 127, 0, &op);
    if (st == xnn_status_success) {
      st = xnn_setup_fully_connected_nc_qs8(op, static_cast<size_t>(l.x.n), x, y, nullptr);
    }
    *note = "per-tensor";
  }
  if (st != xnn_status_success) {
    if (op != nullptr) xnn_delete_operator(op);
    *note = "XNNPACK rejected the shape (status " + std::to_string(static_cast<int>(st)) + ")";
    return -1.0;
  }
  const double ms = median_ms([&]() { xnn_run_operator(op, nullptr); }, min_iters, min_ms);
  xnn_delete_operator(op);
  return ms;
}

}  // namespace bench
}  // namespace deeptam
