// oneDNN peer of `deeptam bench --layers --peers`: the same layer shape and data through the
// oneDNN C++ API (Debian libdnnl-dev), NHWC, single thread (omp_set_num_threads(1)), weights
// reordered to the primitive's preferred layout once, outside the timing.
//   int8: s8 src, s8 weights, s32 bias, s8 dst, output scales per output channel (mask 1 << 1),
//   falling back to per-tensor when the primitive rejects them (which happens for
//   deconvolution); no zero points by default (see below); leaky ReLU as an eltwise post-op.
//   fp32: the same op in f32.
// Built only when CMake finds oneDNN (DEEPTAM_BENCH_HAVE_ONEDNN).
#include <oneapi/dnnl/dnnl.hpp>

#include <cstdlib>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "bench/layer_bench.h"

extern "C" void omp_set_num_threads(int);

namespace deeptam {
namespace bench {

using dnnl::memory;

bool onednn_available() { return true; }

namespace {

// oneDNN picks AMX int8 tiles (avx512_core_amx, 1024 MACs per cycle) on Sapphire Rapids class
// cores, which made its int8 figures 3x above the vpdpbusd peak that our kernels (and the
// %-of-peak column) are measured against. The peer is therefore capped to the same instruction
// set, avx512_core_vnni, unless DNNL_MAX_CPU_ISA is set (DNNL_MAX_CPU_ISA=ALL: oneDNN's best).
dnnl::engine& eng() {
  static dnnl::engine e = [] {
    omp_set_num_threads(1);
    if (std::getenv("DNNL_MAX_CPU_ISA") == nullptr) {
      dnnl::set_max_cpu_isa(dnnl::cpu_isa::avx512_core_vnni);
    }
    return dnnl::engine(dnnl::engine::kind::cpu, 0);
  }();
  return e;
}

const char* isa_label() {
  switch (dnnl::get_effective_cpu_isa()) {
    case dnnl::cpu_isa::avx512_core_vnni:
      return "avx512_core_vnni";
    case dnnl::cpu_isa::avx512_core_bf16:
      return "avx512_core_bf16";
    case dnnl::cpu_isa::avx512_core_amx:
      return "avx512_core_amx";
    case dnnl::cpu_isa::avx512_core:
      return "avx512_core";
    case dnnl::cpu_isa::avx2_vnni:
      return "avx2_vnni";
    case dnnl::cpu_isa::avx2:
      return "avx2";
    default:
      return "other isa";
  }
}

struct Prim {
  dnnl::primitive prim;
  std::unordered_map<int, memory> args;
};

memory::dims nchw_dims(const TensorView& v) { return {v.n, v.c, v.h, v.w}; }

}  // namespace

double onednn_ms(const Layer& l, bool int8, int min_iters, double min_ms, std::string* note) {
  try {
    dnnl::engine& e = eng();
    dnnl::stream s(e);
    const memory::data_type act = int8 ? memory::data_type::s8 : memory::data_type::f32;
    const memory::data_type wdt = int8 ? memory::data_type::s8 : memory::data_type::f32;
    const memory::data_type bdt = int8 ? memory::data_type::s32 : memory::data_type::f32;
    const bool fc = l.op == OpType::kFullyConnected;
    const bool tconv = l.op == OpType::kTConv2d;
    const memory::desc src_md(nchw_dims(l.x), act, memory::format_tag::nhwc);
    memory::desc dst_md = fc ? memory::desc({l.y.n, l.y.c}, act, memory::format_tag::nc)
                             : memory::desc(nchw_dims(l.y), act, memory::format_tag::nhwc);
    const memory::dims wdims =
        fc ? memory::dims{l.cout(), l.x.c, l.x.h, l.x.w} : memory::dims{l.w.n, l.w.c, l.w.h, l.w.w};
    const memory::desc w_any(wdims, wdt, memory::format_tag::any);
    const memory::desc w_user(wdims, wdt, memory::format_tag::ohwi);
    const memory::desc b_md({l.cout()}, bdt, memory::format_tag::x);
    const memory::dims strides = {l.stride_h(), l.stride_w()};
    const int pt = l.attrs[attr::kPadTop], pl = l.attrs[attr::kPadLeft];
    memory::dims pad_l = {pt, pl}, pad_r = {l.attrs[attr::kPadBottom], l.attrs[attr::kPadRight]};
    if (tconv) {  // dst = (src - 1) * s + k - pad_l - pad_r
      pad_r = {(l.x.h - 1) * l.stride_h() + l.w.h - pt - l.y.h,
               (l.x.w - 1) * l.stride_w() + l.w.w - pl - l.y.w};
      if (pad_r[0] < 0 || pad_r[1] < 0) {
        *note = "unsupported output size";
        return -1.0;
      }
    }
    const bool leaky =
        !fc && l.attrs[attr::kActivation] == static_cast<int32_t>(Activation::kLeakyRelu);
    std::string how;
    for (int attempt = 0; attempt < 4; ++attempt) {
      const bool per_channel = attempt % 2 == 0;
      // Runtime zero points corrupt the heap in Debian's oneDNN 2.6.3 on some shapes (3x1 64->64):
      // off unless DEEPTAM_BENCH_ONEDNN_ZP=1. Without them oneDNN does less work than ours.
      const bool zps = attempt < 2 && std::getenv("DEEPTAM_BENCH_ONEDNN_ZP") != nullptr;
      if (!int8 && attempt > 0) break;
      dnnl::primitive_attr pa;
      dnnl::post_ops po;
      if (leaky) po.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.1f, 0.0f);
      pa.set_post_ops(po);
      if (int8) {
        std::vector<float> scales;
        for (float ws : l.w_scales) scales.push_back(l.x_scale * ws / l.y_scale);
        if (per_channel) {
          pa.set_output_scales(1 << 1, scales);
        } else {
          pa.set_output_scales(0, {scales[0]});
        }
        if (zps) {
          pa.set_zero_points(DNNL_ARG_SRC, 0, {DNNL_RUNTIME_S32_VAL});
          pa.set_zero_points(DNNL_ARG_DST, 0, {DNNL_RUNTIME_S32_VAL});
        }
      }
      Prim p;
      memory::desc wd;
      try {
        if (fc) {
          dnnl::inner_product_forward::desc d(dnnl::prop_kind::forward_inference, src_md, w_any,
                                              b_md, dst_md);
          dnnl::inner_product_forward::primitive_desc pd(d, pa, e);
          p.prim = dnnl::inner_product_forward(pd);
          wd = pd.weights_desc();
        } else if (tconv) {
          dnnl::deconvolution_forward::desc d(dnnl::prop_kind::forward_inference,
                                              dnnl::algorithm::deconvolution_direct, src_md, w_any,
                                              b_md, dst_md, strides, pad_l, pad_r);
          dnnl::deconvolution_forward::primitive_desc pd(d, pa, e);
          p.prim = dnnl::deconvolution_forward(pd);
          wd = pd.weights_desc();
        } else {
          dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_inference,
                                            dnnl::algorithm::convolution_direct, src_md, w_any,
                                            b_md, dst_md, strides, pad_l, pad_r);
          dnnl::convolution_forward::primitive_desc pd(d, pa, e);
          p.prim = dnnl::convolution_forward(pd);
          wd = pd.weights_desc();
        }
      } catch (const dnnl::error&) {
        continue;
      }
      // Data: our random s8 tensors (or their f32 values), weights reordered once.
      memory src(src_md, e), dst(dst_md, e), bias(b_md, e), wu(w_user, e), w(wd, e);
      const size_t nx = static_cast<size_t>(l.x.elements()), nw = l.weight_bytes;
      if (int8) {
        std::memcpy(src.get_data_handle(), l.x.data, nx);
        std::memcpy(wu.get_data_handle(), l.w.data, nw);
        std::memcpy(bias.get_data_handle(), l.b.data, static_cast<size_t>(l.cout()) * 4);
      } else {
        float* xs = static_cast<float*>(src.get_data_handle());
        float* ws = static_cast<float*>(wu.get_data_handle());
        float* bs = static_cast<float*>(bias.get_data_handle());
        for (size_t i = 0; i < nx; ++i) xs[i] = 0.02f * static_cast<const int8_t*>(l.x.data)[i];
        for (size_t i = 0; i < nw; ++i) ws[i] = 0.01f * static_cast<const int8_t*>(l.w.data)[i];
        for (int o = 0; o < l.cout(); ++o) bs[o] = 0.001f * static_cast<float>(o % 7);
      }
      dnnl::reorder(wu, w).execute(s, wu, w);
      s.wait();
      p.args = {
          {DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, w}, {DNNL_ARG_BIAS, bias}, {DNNL_ARG_DST, dst}};
      if (int8 && zps) {
        const memory::desc zmd({1}, memory::data_type::s32, memory::format_tag::x);
        memory zs(zmd, e), zd(zmd, e);
        *static_cast<int32_t*>(zs.get_data_handle()) = l.x_zp;
        *static_cast<int32_t*>(zd.get_data_handle()) = l.y_zp;
        p.args[DNNL_ARG_ATTR_ZERO_POINTS | DNNL_ARG_SRC] = zs;
        p.args[DNNL_ARG_ATTR_ZERO_POINTS | DNNL_ARG_DST] = zd;
      }
      const double ms = median_ms(
          [&]() {
            p.prim.execute(s, p.args);
            s.wait();
          },
          min_iters, min_ms);
      if (int8) {
        *note = std::string(per_channel ? "per-channel" : "per-tensor") + (zps ? "" : ", no zp");
      } else {
        *note = "fp32";
      }
      *note += std::string(", ") + isa_label();
      return ms;
    }
    *note = "no primitive";
    return -1.0;
  } catch (const dnnl::error& err) {
    *note = std::string("oneDNN error: ") + err.what();
    return -1.0;
  }
}

}  // namespace bench
}  // namespace deeptam
