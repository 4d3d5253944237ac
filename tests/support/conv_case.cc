#include "support/conv_case.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "deeptam/ops.h"
#include "support/quant_helpers.h"

namespace deeptam {
namespace test {

namespace {

int random_kernel(Rng& rng) { return rng.pick(std::vector<int>{1, 1, 2, 3, 3, 3, 4, 5, 7, 9}); }

int random_stride(Rng& rng) { return rng.pick(std::vector<int>{1, 1, 2, 2, 4}); }

int random_channels(Rng& rng, int max_channels) {
  static const std::vector<int> kChannels = {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 32, 33};
  int c = 0;
  do c = rng.pick(kChannels);
  while (c > max_channels);
  return c;
}

// Pads of one axis: SAME, VALID (when k <= in) or explicit up to k - 1.
void random_axis(Rng& rng, int in, int k, int s, int* out, int* before, int* after) {
  const int mode = rng.uniform(0, 2);
  if (mode == 1 && k <= in) {
    *before = *after = 0;
  } else if (mode == 2) {
    *before = rng.uniform(0, k - 1);
    *after = rng.uniform(0, k - 1);
    if (in + *before + *after < k) *after = k - in - *before;
  } else {
    tf_same_padding(in, k, s, out, before, after);
  }
  *out = (in + *before + *after - k) / s + 1;
}

void fill_view_s32(HostTensor* t, const std::vector<int32_t>& v) { t->assign<int32_t>(v); }

}  // namespace

ConvShape random_conv_shape(Rng& rng, int max_channels) {
  ConvShape s;
  s.n = rng.chance(0.15) ? 2 : 1;
  s.in_h = rng.size();
  s.in_w = rng.size();
  s.in_c = random_channels(rng, max_channels);
  s.out_c = random_channels(rng, max_channels);
  const int shape_kind = rng.uniform(0, 3);  // k x 1, 1 x k, k x k, free
  const int k = random_kernel(rng);
  s.k_h = shape_kind == 1 ? 1 : k;
  s.k_w = shape_kind == 0 ? 1 : (shape_kind == 3 ? random_kernel(rng) : k);
  s.s_h = random_stride(rng);
  s.s_w = random_stride(rng);
  random_axis(rng, s.in_h, s.k_h, s.s_h, &s.out_h, &s.pad_top, &s.pad_bottom);
  random_axis(rng, s.in_w, s.k_w, s.s_w, &s.out_w, &s.pad_left, &s.pad_right);
  return s;
}

ConvShape random_tconv_shape(Rng& rng, int max_channels) {
  ConvShape s;
  s.transposed = true;
  s.n = rng.chance(0.15) ? 2 : 1;
  s.in_h = rng.size(9);
  s.in_w = rng.size(9);
  s.in_c = random_channels(rng, max_channels);
  s.out_c = random_channels(rng, max_channels);
  if (rng.chance(0.3)) {  // DeepTAM: k4 s2 SAME (crop 1, 1), out = 2 in
    s.k_h = s.k_w = 4;
    s.s_h = s.s_w = 2;
    s.pad_top = s.pad_left = 1;
    s.out_h = 2 * s.in_h;
    s.out_w = 2 * s.in_w;
    return s;
  }
  s.k_h = rng.uniform(1, 5);
  s.k_w = rng.uniform(1, 5);
  s.s_h = random_stride(rng);
  s.s_w = random_stride(rng);
  s.pad_top = rng.uniform(0, s.k_h - 1);
  s.pad_left = rng.uniform(0, s.k_w - 1);
  s.out_h = std::max(1, s.s_h * s.in_h + rng.uniform(-2, 2));
  s.out_w = std::max(1, s.s_w * s.in_w + rng.uniform(-2, 2));
  return s;
}

std::string ConvS8Case::describe() const {
  std::ostringstream s;
  s << shape.describe() << " x " << dtype_name(x_dtype) << (zp_per_channel ? " zp/ch" : " zp")
    << " " << zp_in[0] << " zp_out " << zp_out << " act " << static_cast<int>(activation) << " ps "
    << x_pixel_stride << "/" << y_pixel_stride;
  return s.str();
}

ConvS8Case random_conv_s8_case(Rng& rng, const ConvShape& shape) {
  ConvS8Case c;
  c.shape = shape;
  const ConvShape& s = shape;
  c.x_dtype = rng.chance(0.25) ? DType::kU8 : DType::kS8;
  const bool u8 = c.x_dtype == DType::kU8;
  const int32_t lo = u8 ? 0 : -128, hi = u8 ? 255 : 127;
  c.zp_per_channel = rng.chance(0.3);
  const int32_t zp0 =
      rng.chance(0.5) ? rng.pick(std::vector<int32_t>{lo, hi}) : rng.uniform(lo, hi);
  c.zp_in.assign(static_cast<size_t>(s.in_c), zp0);
  if (c.zp_per_channel) {
    for (int32_t& z : c.zp_in)
      z = rng.chance(0.3) ? rng.pick(std::vector<int32_t>{lo, hi}) : rng.uniform(lo, hi);
  }
  const size_t nx = static_cast<size_t>(s.n) * s.in_h * s.in_w * s.in_c;
  const int x_mode = rng.uniform(0, 5);  // 0: all min, 1: all max, else random
  c.x.resize(nx);
  for (int32_t& v : c.x) v = x_mode == 0 ? lo : (x_mode == 1 ? hi : rng.uniform(lo, hi));
  const size_t nw = static_cast<size_t>(s.out_c) * s.k_h * s.k_w * s.in_c;
  const int w_mode = rng.uniform(0, 5);  // 0: all -127, 1: all 127, else random
  c.w.resize(nw);
  for (int32_t& v : c.w) v = w_mode == 0 ? -127 : (w_mode == 1 ? 127 : rng.uniform(-127, 127));
  c.activation = static_cast<Activation>(rng.uniform(0, 2));
  c.zp_out = rng.chance(0.4) ? rng.pick(std::vector<int32_t>{-128, 127}) : rng.uniform(-128, 127);

  const int64_t taps = int64_t{s.k_h} * s.k_w * s.in_c;
  const int64_t max_abs_sum = taps * 127 * 255;
  const bool near_limits = rng.chance(0.2) && max_abs_sum < std::numeric_limits<int32_t>::max();
  c.bias.resize(static_cast<size_t>(s.out_c));
  c.requant.resize(static_cast<size_t>(4 * s.out_c));
  for (int o = 0; o < s.out_c; ++o) {
    int64_t& b = c.bias[static_cast<size_t>(o)];
    double typical = std::sqrt(static_cast<double>(taps)) * 127.0 * 90.0;
    if (near_limits) {
      const int64_t limit = std::numeric_limits<int32_t>::max() - max_abs_sum;
      b = rng.chance(0.5) ? limit : -limit;
      typical = static_cast<double>(std::numeric_limits<int32_t>::max());
    } else {
      b = rng.uniform(-(1 << 16), 1 << 16);
    }
    int32_t mp = 0, sp = 0, mn = 0, sn = 0;
    const int mode = rng.uniform(0, 9);
    if (mode == 0) {  // range ends
      mp = rng.pick(std::vector<int32_t>{1 << 30, std::numeric_limits<int32_t>::max()});
      sp = rng.pick(std::vector<int32_t>{-31, 30, -31, rng.uniform(-31, 30)});
      mn = rng.pick(std::vector<int32_t>{1 << 30, std::numeric_limits<int32_t>::max()});
      sn = rng.pick(std::vector<int32_t>{-31, 30, sp});
    } else if (mode == 1) {  // dead channel
      mp = mn = 0;
    } else {
      const double real = 100.0 / typical * std::pow(2.0, rng.real(-2.0, 2.0));
      EXPECT_TRUE(quantize_multiplier(real, &mp, &sp));
      const double alpha = c.activation == Activation::kLeakyRelu ? 0.1 : 1.0;
      EXPECT_TRUE(quantize_multiplier(real * alpha, &mn, &sn));
      if (rng.chance(0.1)) {  // unrelated negative pair: the kernel must pick by sign only
        EXPECT_TRUE(quantize_multiplier(real * rng.real(0.01, 2.0), &mn, &sn));
      }
    }
    c.requant[static_cast<size_t>(4 * o + 0)] = mp;
    c.requant[static_cast<size_t>(4 * o + 1)] = sp;
    c.requant[static_cast<size_t>(4 * o + 2)] = mn;
    c.requant[static_cast<size_t>(4 * o + 3)] = sn;
  }
  c.x_pixel_stride = s.in_c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  c.y_pixel_stride = s.out_c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  return c;
}

ConvS8Tensors::ConvS8Tensors(const ConvS8Case& c) {
  const ConvShape& s = c.shape;
  x = HostTensor(c.x_dtype, s.n, s.in_h, s.in_w, s.in_c, c.x_pixel_stride);
  if (c.zp_per_channel) {
    x.set_quant(std::vector<float>(static_cast<size_t>(s.in_c), 0.02f), c.zp_in, 3);
  } else {
    x.set_quant(0.02f, c.zp_in[0]);
  }
  for (size_t k = 0; k < c.x.size(); ++k) {
    if (c.x_dtype == DType::kU8) {
      x.flat<uint8_t>(static_cast<int64_t>(k)) = static_cast<uint8_t>(c.x[k]);
    } else {
      x.flat<int8_t>(static_cast<int64_t>(k)) = static_cast<int8_t>(c.x[k]);
    }
  }
  w = HostTensor(DType::kS8, s.out_c, s.k_h, s.k_w, s.in_c);
  for (size_t k = 0; k < c.w.size(); ++k)
    w.flat<int8_t>(static_cast<int64_t>(k)) = static_cast<int8_t>(c.w[k]);
  b = HostTensor(DType::kS32, 1, 1, 1, s.out_c);
  std::vector<int32_t> bias32(c.bias.begin(), c.bias.end());
  fill_view_s32(&b, bias32);
  rq = HostTensor(DType::kS32, 1, 1, s.out_c, 4);
  fill_view_s32(&rq, c.requant);
  y = HostTensor(DType::kS8, s.n, s.out_h, s.out_w, s.out_c, c.y_pixel_stride);
  y.set_quant(0.05f, c.zp_out);
  cb.in(x).in(w).in(b).in(rq).out(y);
  cb.attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
  cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
  cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
  cb.attr(attr::kActivation, static_cast<int32_t>(c.activation)).attr_float(attr::kAlphaBits, 0.1f);
}

void check_conv_s8(const KernelEntry& kernel, const ConvS8Case& c) {
  SCOPED_TRACE(c.describe());
  const ConvShape& s = c.shape;
  ConvS8Tensors t(c);
  const CallBuilder& cb = t.cb;
  HostTensor& y = t.y;
  std::vector<TensorView> pi, po;
  const KernelCall plan = cb.plan_call(&pi, &po);
  ASSERT_TRUE(kernel.supports(plan)) << kernel.name;
  EXPECT_EQ(kernel.workspace(plan), 0u);
  ASSERT_EQ(kernel.run(cb.call()), Status::kOk) << kernel.name;

  const std::vector<int64_t> acc = naive_conv_acc(s, c.x, c.zp_in, c.w, c.bias);
  const int32_t qmin = c.activation == Activation::kRelu ? c.zp_out : -128;
  int mismatches = 0;
  for (size_t k = 0; k < acc.size(); ++k) {
    ASSERT_GE(acc[k], std::numeric_limits<int32_t>::min());
    ASSERT_LE(acc[k], std::numeric_limits<int32_t>::max());
    const size_t o = k % static_cast<size_t>(s.out_c);
    const bool neg = acc[k] < 0;
    const int32_t mult = c.requant[4 * o + (neg ? 2 : 0)], shift = c.requant[4 * o + (neg ? 3 : 1)];
    const int32_t expected = naive_requant(acc[k], mult, shift, c.zp_out, qmin, 127);
    const int32_t got = y.flat<int8_t>(static_cast<int64_t>(k));
    if (got != expected && ++mismatches <= 5) {
      ADD_FAILURE() << kernel.name << " element " << k << " acc " << acc[k] << " expected "
                    << expected << " got " << got;
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_TRUE(y.canaries_intact()) << kernel.name << " wrote outside its output elements";
}

void check_conv_f32(const KernelEntry& kernel, Rng& rng, const ConvShape& s) {
  SCOPED_TRACE(s.describe());
  const int32_t xps = s.in_c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  const int32_t yps = s.out_c + (rng.chance(0.3) ? rng.uniform(1, 3) : 0);
  HostTensor x(DType::kF32, s.n, s.in_h, s.in_w, s.in_c, xps);
  HostTensor w(DType::kF32, s.out_c, s.k_h, s.k_w, s.in_c);
  HostTensor b(DType::kF32, 1, 1, 1, s.out_c);
  HostTensor y(DType::kF32, s.n, s.out_h, s.out_w, s.out_c, yps);
  auto random_values = [&](size_t count, double range) {
    std::vector<double> v(count);
    for (double& e : v) e = static_cast<double>(static_cast<float>(rng.real(-range, range)));
    return v;
  };
  const std::vector<double> xv = random_values(static_cast<size_t>(x.view().elements()), 1.0);
  const std::vector<double> wv = random_values(static_cast<size_t>(w.view().elements()), 0.5);
  const std::vector<double> bv = random_values(static_cast<size_t>(s.out_c), 0.3);
  const std::vector<float> xf(xv.begin(), xv.end()), wf(wv.begin(), wv.end()),
      bf(bv.begin(), bv.end());
  x.assign<float>(xf);
  w.assign<float>(wf);
  b.assign<float>(bf);
  const Activation act = static_cast<Activation>(rng.uniform(0, 2));
  const float alpha = rng.chance(0.5) ? 0.1f : static_cast<float>(rng.real(0.0, 0.5));

  CallBuilder cb;
  cb.in(x).in(w).in(b).out(y);
  cb.attr(attr::kStrideH, s.s_h).attr(attr::kStrideW, s.s_w);
  cb.attr(attr::kPadTop, s.pad_top).attr(attr::kPadBottom, s.pad_bottom);
  cb.attr(attr::kPadLeft, s.pad_left).attr(attr::kPadRight, s.pad_right);
  cb.attr(attr::kActivation, static_cast<int32_t>(act)).attr_float(attr::kAlphaBits, alpha);
  std::vector<TensorView> pi, po;
  ASSERT_TRUE(kernel.supports(cb.plan_call(&pi, &po))) << kernel.name;
  ASSERT_EQ(kernel.run(cb.call()), Status::kOk);

  const std::vector<double> ref = naive_conv_f64(s, xv, wv, bv);
  std::vector<double> ax(xv), aw(wv), ab(bv);
  for (double& e : ax) e = std::fabs(e);
  for (double& e : aw) e = std::fabs(e);
  for (double& e : ab) e = std::fabs(e);
  const std::vector<double> mag = naive_conv_f64(s, ax, aw, ab);
  int mismatches = 0;
  for (size_t k = 0; k < ref.size(); ++k) {
    double e = ref[k];
    if (act == Activation::kRelu && e < 0) e = 0;
    if (act == Activation::kLeakyRelu && e < 0) e *= static_cast<double>(alpha);
    const double got = static_cast<double>(y.flat<float>(static_cast<int64_t>(k)));
    const double tol = 1e-5 * mag[k] + 1e-6;
    if (!(std::fabs(got - e) <= tol) && ++mismatches <= 5) {
      ADD_FAILURE() << kernel.name << " element " << k << " expected " << e << " got " << got;
    }
  }
  EXPECT_EQ(mismatches, 0);
  // Bit for bit the documented summation order (float, bias then u, v, c ascending), whatever
  // blocking the kernel uses: float results must not change with a faster loop.
  const std::vector<float> ordered = naive_conv_f32_ordered(s, xf, wf, bf);
  int order_mismatches = 0;
  for (size_t k = 0; k < ordered.size(); ++k) {
    float e = ordered[k];
    if (act == Activation::kRelu && e < 0.0f) e = 0.0f;
    if (act == Activation::kLeakyRelu && e < 0.0f) e = alpha * e;
    const float got = y.flat<float>(static_cast<int64_t>(k));
    if (std::memcmp(&got, &e, sizeof(float)) != 0 && ++order_mismatches <= 5) {
      ADD_FAILURE() << kernel.name << " element " << k << " serial float " << e << " got " << got;
    }
  }
  EXPECT_EQ(order_mismatches, 0);
  EXPECT_TRUE(y.canaries_intact());
}

}  // namespace test
}  // namespace deeptam
