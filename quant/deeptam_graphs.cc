// Graph builders of the DeepTAM networks (see deeptam_graphs.h and docs/graphs.md).
#include "quant/deeptam_graphs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>

#include "deeptam/dispatch.h"
#include "deeptam/model.h"
#include "deeptam/model_stats.h"
#include "deeptam/ops.h"

namespace deeptam {
namespace quant {
namespace {

constexpr int kHypotheses = 64;
constexpr float kLeak = 0.1f;

// splitmix64: a portable, seedable stream (std distributions differ between standard libraries).
struct SplitMix {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double normal() {  // Box-Muller
    const double u1 = std::max(uniform(), 1e-300), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
};

uint64_t fnv1a(const std::string& s, uint64_t h) {
  for (char ch : s) h = (h ^ static_cast<uint8_t>(ch)) * 0x100000001b3ull;
  return h;
}

int64_t product(const std::vector<int64_t>& d) {
  int64_t p = 1;
  for (int64_t v : d) p *= v;
  return p;
}

std::string shape_str(const std::vector<int64_t>& d) {
  std::string s = "[";
  for (size_t i = 0; i < d.size(); ++i) s += (i ? "," : "") + std::to_string(d[i]);
  return s + "]";
}

int32_t float_bits(float f) {
  int32_t b = 0;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

// TF SAME along one axis (docs/design.md §3.1): out = ceil(in/s), extra pad after.
void same_pad(int in, int k, int s, int* out, int* before, int* after) {
  *out = (in + s - 1) / s;
  const int total = std::max((*out - 1) * s + k - in, 0);
  *before = total / 2;
  *after = total - *before;
}

enum class Pad { kSame, kValid };

// An activation tensor of the graph being built (NHWC, batch 1). id < 0: not emitted (a dead
// head in counting mode).
struct T {
  int32_t id = -1;
  int h = 0, w = 0, c = 0;
};

// Emits ops into a DtqWriter while tracking shapes. The first failure is sticky: later calls do
// nothing and return an empty T, and ok()/error() report it. In dead mode (an unused head that
// is not emitted) layers only compute shapes and count their params and MACs.
class Builder {
 public:
  Builder(const WeightSource& weights, DtqWriter* out) : weights_(weights), out_(out) {}

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  void fail(const std::string& msg) {
    if (error_.empty()) error_ = msg;
  }

  // Layers added while dead count as unused; they are emitted only when `emit` is true.
  void set_dead(bool dead, bool emit) {
    dead_ = dead;
    emit_ = !dead || emit;
  }

  int64_t params() const { return params_; }
  int64_t unused_params() const { return unused_params_; }
  int64_t unused_macs() const { return unused_macs_; }

  T input(const std::string& name, int h, int w, int c) {
    T t{-1, h, w, c};
    if (!ok() || !emit_) return t;
    t.id = out_->add_activation(name, DType::kF32, {1, h, w, c});
    inputs_.push_back(t.id);
    return t;
  }
  void output(const T& t) {
    if (ok() && t.id >= 0) outputs_.push_back(t.id);
  }
  void finish() {
    if (!ok()) return;
    out_->set_inputs(inputs_);
    out_->set_outputs(outputs_);
  }

  // tf.layers.conv2d: kernel kh x kw, stride sh x sw, SAME (TF asymmetric) or VALID padding.
  T conv(const std::string& name, const T& x, int kh, int kw, int sh, int sw, Pad pad, int cout,
         bool leaky) {
    T y;
    if (!ok()) return y;
    int pt = 0, pb = 0, pl = 0, pr = 0;
    if (pad == Pad::kSame) {
      same_pad(x.h, kh, sh, &y.h, &pt, &pb);
      same_pad(x.w, kw, sw, &y.w, &pl, &pr);
    } else {
      y.h = x.h >= kh ? (x.h - kh) / sh + 1 : 0;
      y.w = x.w >= kw ? (x.w - kw) / sw + 1 : 0;
    }
    y.c = cout;
    if (y.h < 1 || y.w < 1) {
      fail(name + ": input " + std::to_string(x.h) + "x" + std::to_string(x.w) +
           " too small for a " + std::to_string(kh) + "x" + std::to_string(kw) +
           " VALID kernel (resolution too small)");
      return T{};
    }
    count(name, int64_t{kh} * kw * x.c * cout + cout, int64_t{y.h} * y.w * kh * kw * x.c * cout);
    if (!emit_) return y;
    std::vector<float> k, b;
    if (!fetch(name + "/kernel", {kh, kw, x.c, cout}, &k) || !fetch(name + "/bias", {cout}, &b)) {
      return T{};
    }
    const int32_t wt = out_->add_constant_f32(name + "/kernel", {cout, kh, kw, x.c},
                                              graph_layout::conv_tf_to_ohwi(k, kh, kw, x.c, cout));
    const int32_t bt = out_->add_constant_f32(name + "/bias", {cout}, b);
    y.id = out_->add_activation(name, DType::kF32, {1, y.h, y.w, y.c});
    out_->add_op(OpType::kConv2d, name, {x.id, wt, bt}, {y.id},
                 {sh, sw, pt, pb, pl, pr, act(leaky), leaky ? float_bits(kLeak) : 0});
    return y;
  }

  // Separable pair (§3.2): <name>y k x 1 stride (s,1) -> cy, then <name>x 1 x k stride (1,s).
  T conv2(const std::string& name, const T& x, int k, int s, Pad pad, int cy, int cout) {
    const T y = conv(name + "y", x, k, 1, s, 1, pad, cy, true);
    return conv(name + "x", y, 1, k, 1, s, pad, cout, true);
  }

  // tf.layers.conv2d_transpose k4 s2 SAME (§3.3): out = 2 * in, scatter pad 1 top/left.
  T tconv(const std::string& name, const T& x, int cout, bool leaky) {
    T y{-1, 2 * x.h, 2 * x.w, cout};
    if (!ok()) return T{};
    count(name, int64_t{16} * x.c * cout + cout, int64_t{x.h} * x.w * 16 * x.c * cout);
    if (!emit_) return y;
    std::vector<float> k, b;
    if (!fetch(name + "/kernel", {4, 4, cout, x.c}, &k) || !fetch(name + "/bias", {cout}, &b)) {
      return T{};
    }
    const int32_t wt = out_->add_constant_f32(name + "/kernel", {cout, 4, 4, x.c},
                                              graph_layout::tconv_tf_to_ohwi(k, 4, 4, x.c, cout));
    const int32_t bt = out_->add_constant_f32(name + "/bias", {cout}, b);
    y.id = out_->add_activation(name, DType::kF32, {1, y.h, y.w, y.c});
    out_->add_op(OpType::kTConv2d, name, {x.id, wt, bt}, {y.id},
                 {2, 2, 1, 0, 1, 0, act(leaky), leaky ? float_bits(kLeak) : 0});
    return y;
  }

  // tf.layers.dense on the channel-major flatten (§3.6), lrelu; output neurons permuted for
  // the hypothesis reshape (graph_layout::dense_tf_to_fc).
  T dense_hypotheses(const std::string& name, const T& x, int nout) {
    T y{-1, 1, 1, nout};
    if (!ok()) return T{};
    const int nin = x.h * x.w * x.c;
    count(name, int64_t{nin} * nout + nout, int64_t{nin} * nout);
    if (!emit_) return y;
    std::vector<float> k, b;
    if (!fetch(name + "/kernel", {nin, nout}, &k) || !fetch(name + "/bias", {nout}, &b)) {
      return T{};
    }
    const int32_t wt =
        out_->add_constant_f32(name + "/kernel", {nout, 1, 1, nin},
                               graph_layout::dense_tf_to_fc(k, nin, nout, kHypotheses));
    const int32_t bt = out_->add_constant_f32(
        name + "/bias", {nout}, graph_layout::permute_hypothesis_bias(b, kHypotheses));
    y.id = out_->add_activation(name, DType::kF32, {1, 1, 1, nout});
    out_->add_op(OpType::kFullyConnected, name, {x.id, wt, bt}, {y.id},
                 {static_cast<int32_t>(FlattenOrder::kChannelMajor), act(true), float_bits(kLeak)});
    return y;
  }

  T reshape(const std::string& name, const T& x, int h, int w, int c) {
    T y{-1, h, w, c};
    if (!ok() || !emit_) return y;
    y.id = out_->add_activation(name, DType::kF32, {1, h, w, c});
    out_->add_op(OpType::kReshape, name, {x.id}, {y.id});
    return y;
  }

  T crop(const std::string& name, const T& x, int h, int w) {
    if (!ok() || (x.h == h && x.w == w)) return x;
    T y{-1, h, w, x.c};
    if (!emit_) return y;
    y.id = out_->add_activation(name, DType::kF32, {1, h, w, x.c});
    out_->add_op(OpType::kCrop, name, {x.id}, {y.id}, {0, 0});
    return y;
  }

  // Channel concat in the given order. With crop_to_min (tracking, §3.4) every input is first
  // cropped to the element-wise minimum H, W keeping the top-left region.
  T concat(const std::string& name, std::vector<T> xs, bool crop_to_min) {
    if (!ok()) return T{};
    int h = xs[0].h, w = xs[0].w, c = 0;
    for (const T& x : xs) h = std::min(h, x.h), w = std::min(w, x.w), c += x.c;
    for (size_t i = 0; i < xs.size(); ++i) {
      if (xs[i].h == h && xs[i].w == w) continue;
      if (!crop_to_min) {
        fail(name + ": inputs of different spatial sizes (resolution not divisible by 16?)");
        return T{};
      }
      xs[i] = crop(name + "/crop" + std::to_string(i), xs[i], h, w);
    }
    T y{-1, h, w, c};
    if (!emit_) return y;
    std::vector<int32_t> ids;
    for (const T& x : xs) ids.push_back(x.id);
    y.id = out_->add_activation(name, DType::kF32, {1, h, w, c});
    out_->add_op(OpType::kConcat, name, ids, {y.id}, {3});
    return y;
  }

  // Element-wise sum of equally shaped tensors, no activation (NB decoder, §7.4).
  T add(const std::string& name, const std::vector<T>& xs) {
    if (!ok()) return T{};
    for (const T& x : xs) {
      if (x.h != xs[0].h || x.w != xs[0].w || x.c != xs[0].c) {
        fail(name + ": summands of different shapes");
        return T{};
      }
    }
    T y{-1, xs[0].h, xs[0].w, xs[0].c};
    if (!emit_) return y;
    std::vector<int32_t> ids;
    for (const T& x : xs) ids.push_back(x.id);
    y.id = out_->add_activation(name, DType::kF32, {1, y.h, y.w, y.c});
    out_->add_op(OpType::kAdd, name, ids, {y.id});
    return y;
  }

  T abs_tanh(const std::string& name, const T& x) {
    T y = x;
    if (!ok() || !emit_) return y;
    y.id = out_->add_activation(name, DType::kF32, {1, x.h, x.w, x.c});
    out_->add_op(OpType::kAbsTanh, name, {x.id}, {y.id});
    return y;
  }

  T soft_argmin(const std::string& name, const T& cost, const std::vector<float>& labels,
                const T& multiplier) {
    T y{-1, cost.h, cost.w, 1};
    if (!ok() || !emit_) return y;
    const int32_t lt =
        out_->add_constant_f32(name + "/labels", {static_cast<int32_t>(labels.size())}, labels);
    y.id = out_->add_activation(name, DType::kF32, {1, y.h, y.w, 1});
    out_->add_op(OpType::kSoftArgmin, name, {cost.id, lt, multiplier.id}, {y.id});
    return y;
  }

 private:
  static int32_t act(bool leaky) {
    return static_cast<int32_t>(leaky ? Activation::kLeakyRelu : Activation::kNone);
  }

  void count(const std::string&, int64_t params, int64_t macs) {
    params_ += params;
    if (dead_) {
      unused_params_ += params;
      unused_macs_ += macs;
    }
  }

  bool fetch(const std::string& name, const std::vector<int64_t>& shape, std::vector<float>* v) {
    v->clear();
    std::string why;
    if (!weights_) {
      fail(name + ": no weight source");
      return false;
    }
    const Status s = weights_(name, shape, v, &why);
    if (s != Status::kOk) {
      fail(why.empty() ? name + ": weight source failed (" + status_string(s) + ")" : why);
      return false;
    }
    if (static_cast<int64_t>(v->size()) != product(shape)) {
      fail(name + ": weight source returned " + std::to_string(v->size()) + " values, expected " +
           std::to_string(product(shape)) + " for shape " + shape_str(shape));
      return false;
    }
    return true;
  }

  const WeightSource& weights_;
  DtqWriter* out_;
  std::string error_;
  bool dead_ = false, emit_ = true;
  int64_t params_ = 0, unused_params_ = 0, unused_macs_ = 0;
  std::vector<int32_t> inputs_, outputs_;
};

struct Resolved {
  int level = 0;  // tracking 1..3, 0 for mapping
  int w = 0, h = 0;
};

// Tracking level (§5.1-5.4): flow block net_F<l>/flowdepth + motion block net_M<l>/motion.
void build_tracking(const NetConfig& cfg, const Resolved& r, Builder* b, int* values_per_hyp) {
  const auto c = [&cfg](int n) { return scaled_channels(n, cfg.width); };
  const std::string f = "net_F" + std::to_string(r.level) + "/flowdepth/";
  const std::string m = "net_M" + std::to_string(r.level) + "/motion/";
  const Pad same = Pad::kSame, valid = Pad::kValid;
  const T x = b->input("flow_input", r.h, r.w, 14);
  const T dep = b->input("depth_input", r.h, r.w, 2);
  const T conv0 = b->conv2(f + "conv0", x, 3, 1, same, c(24), c(24));
  const T conv0_1 = b->conv2(f + "conv0_1", conv0, 3, 1, same, c(24), c(24));
  const T conv1 = b->conv2(f + "conv1", conv0_1, 3, 2, same, c(24), c(32));
  const T conv1_1 = b->conv2(f + "conv1_1", conv1, 3, 1, same, c(32), c(32));
  const T conv2 = b->conv2(f + "conv2", conv1_1, 3, 2, same, c(48), c(64));
  const T conv2_1 = b->conv2(f + "conv2_1", conv2, 3, 1, same, c(64), c(64));
  const T conv3 = b->conv2(f + "conv3", conv2_1, 3, 2, same, c(96), c(128));
  const T conv3_1 = b->conv2(f + "conv3_1", conv3, 3, 1, same, c(128), c(128));
  const T pf3a = b->conv(f + "predict_flow3/conv1", conv3_1, 3, 3, 1, 1, same, c(24), true);
  const T pf3 = b->conv(f + "predict_flow3/conv2", pf3a, 3, 3, 1, 1, same, 4, false);
  const T up32 = b->tconv(f + "upsample_flow3to2/upconv", pf3, 4, false);
  const T r2 = b->tconv(f + "refine2/upconv", conv3_1, c(64), true);
  // Tracking order [upconv, skip, upsampled prediction], top-left crop to the minimum (§3.4).
  const T concat2 = b->concat(f + "refine2/concat", {r2, conv2_1, up32}, true);
  const T r1 = b->tconv(f + "refine1/upconv", concat2, c(48), true);
  const T concat1 = b->concat(f + "refine1/concat", {r1, conv1_1}, true);
  const T r0 = b->tconv(f + "refine0/upconv", concat1, c(32), true);
  const T concat0 = b->concat(f + "refine0/concat", {r0, conv0_1}, true);
  b->set_dead(true, cfg.include_unused);  // predict_flow0: training-only head (§12.9)
  const T pf0a = b->conv(f + "predict_flow0/conv1", concat0, 3, 3, 1, 1, same, c(24), true);
  const T pf0 = b->conv(f + "predict_flow0/conv2", pf0a, 3, 3, 1, 1, same, 4, false);
  b->set_dead(false, true);
  // Motion block (§5.1 step D), all VALID.
  static const int kMotionHp[3][4] = {{3, 2, 3, 2}, {5, 4, 3, 2}, {5, 4, 5, 4}};
  const int* hp = kMotionHp[r.level - 1];
  T a = b->conv2(m + "motion_conv1_a", concat0, hp[0], hp[1], valid, c(32), c(32));
  a = b->conv2(m + "motion_conv2_a", a, 3, 1, valid, c(32), c(32));
  T bb = b->conv2(m + "motion_conv1_b", dep, hp[0], hp[1], valid, c(16), c(16));
  bb = b->conv2(m + "motion_conv2_b", bb, 3, 1, valid, c(16), c(16));
  const T mc2 = b->concat(m + "motion_conv2", {a, bb}, false);  // branch a first
  const T mc3 = b->conv2(m + "motion_conv3", mc2, hp[2], hp[3], valid, c(96), c(96));
  const T mc4 = b->conv2(m + "motion_conv4", mc3, 3, 2, valid, c(128), c(128));
  const T mc5 = b->conv2(m + "motion_conv5", mc4, 3, 2, valid, c(256), c(256));
  if (!b->ok()) return;
  // As the reference: V = (C5*H5*W5) // 64 values per hypothesis, fc1 maps C5*H5*W5 -> 64*V.
  const int v = mc5.h * mc5.w * mc5.c / kHypotheses;
  if (v < 1) {
    b->fail("motion_conv5 output " + std::to_string(mc5.h * mc5.w * mc5.c) + " values < " +
            std::to_string(kHypotheses) + " hypotheses (width or resolution too small)");
    return;
  }
  *values_per_hyp = v;
  const T fc1 = b->dense_hypotheses(m + "motion_fc1", mc5, kHypotheses * v);
  // Zero-cost view: row j = hypothesis j = f[c*64 + j] thanks to the fc1 output permutation.
  const T hyp = b->reshape(m + "hypotheses", fc1, kHypotheses, 1, v);
  const T g1 = b->conv(m + "motion_conv6", hyp, 1, 1, 1, 1, valid, v, true);
  const T g2 = b->conv(m + "motion_conv7", g1, 1, 1, 1, 1, valid, c(16), true);
  const T o = b->conv(m + "motion_predict", g2, 1, 1, 1, 1, valid, 6, false);
  b->output(o);
  if (cfg.tracking_flow3_output) b->output(pf3);
  if (cfg.include_unused) b->output(pf0);
}

// Fixed band net_D_fb (§7.3).
void build_fb(const NetConfig& cfg, const Resolved& r, Builder* b) {
  const auto c = [&cfg](int n) { return scaled_channels(n, cfg.width); };
  const std::string e = "net_D_fb/depth_encoder/", d = "net_D_fb/decoder/";
  const Pad s = Pad::kSame;
  const T x = b->input("fb_input", r.h, r.w, 3 + cfg.labels);
  const T conv0 = b->conv2(e + "conv0", x, 7, 1, s, c(48), c(48));
  const T conv0_1 = b->conv2(e + "conv0_1", conv0, 3, 1, s, c(48), c(48));
  const T conv1 = b->conv2(e + "conv1", conv0_1, 7, 2, s, c(64), c(64));
  const T conv1_1 = b->conv2(e + "conv1_1", conv1, 3, 1, s, c(64), c(64));
  const T conv2 = b->conv2(e + "conv2", conv1_1, 5, 2, s, c(128), c(128));
  const T conv2_1 = b->conv2(e + "conv2_1", conv2, 3, 1, s, c(128), c(128));
  const T conv3 = b->conv2(e + "conv3", conv2_1, 5, 2, s, c(256), c(256));
  const T conv3_1 = b->conv2(e + "conv3_1", conv3, 3, 1, s, c(256), c(256));
  const T conv4 = b->conv2(e + "conv4", conv3_1, 3, 2, s, c(512), c(512));
  const T conv4_1 = b->conv2(e + "conv4_1", conv4, 3, 1, s, c(512), c(512));
  const T r4 = b->tconv(d + "refine4/upconv", conv4_1, c(256), true);
  const T concat4 = b->concat(d + "refine4/concat", {r4, conv3_1}, false);  // [upconv, skip]
  const T r3 = b->tconv(d + "refine3/upconv", concat4, c(128), true);       // no skip
  const T r2 = b->tconv(d + "refine2/upconv", r3, c(64), true);
  const T r1 = b->tconv(d + "refine1/upconv", r2, c(48), true);
  const T cv = b->conv2(d + "refine1/costvolume", r1, 3, 1, s, c(32), c(32));
  const T h1 = b->conv(d + "refine1/conv1", cv, 3, 3, 1, 1, s, c(24), true);
  const T raw = b->conv(d + "refine1/conv2", h1, 3, 3, 1, 1, s, 1, false);
  const T st = b->abs_tanh("net_D_fb/abs_tanh", raw);
  b->output(raw);
  b->output(st);
}

// Narrow band net_D_iter_D_refine (§7.4), cv_encoder as wired in the code (§12.7).
void build_nb(const NetConfig& cfg, const Resolved& r, Builder* b) {
  const auto c = [&cfg](int n) { return scaled_channels(n, cfg.width); };
  const std::string e = "net_D_iter_D_refine/depth_encoder/";
  const std::string v = "net_D_iter_D_refine/cv_encoder/";
  const std::string d = "net_D_iter_D_refine/decoder/";
  const Pad s = Pad::kSame;
  const int l = cfg.labels;
  const T x = b->input("nb_input", r.h, r.w, 3 + l);
  T d_prev;
  if (cfg.nb_soft_argmin) d_prev = b->input("d_prev", r.h, r.w, 1);
  const T conv0 = b->conv2(e + "conv0", x, 7, 1, s, c(32), c(32));
  const T conv0_1 = b->conv2(e + "conv0_1", conv0, 3, 1, s, c(32), c(32));
  const T conv1 = b->conv2(e + "conv1", conv0_1, 7, 2, s, c(64), c(64));
  const T conv1_1 = b->conv2(e + "conv1_1", conv1, 3, 1, s, c(64), c(64));
  const T conv2 = b->conv2(e + "conv2", conv1_1, 5, 2, s, c(128), c(128));
  const T conv2_1 = b->conv2(e + "conv2_1", conv2, 3, 1, s, c(128), c(128));
  const T conv3 = b->conv2(e + "conv3", conv2_1, 5, 2, s, c(128), c(128));
  const T conv3_1 = b->conv2(e + "conv3_1", conv3, 3, 1, s, c(128), c(128));
  const T conv4 = b->conv2(e + "conv4", conv3_1, 3, 2, s, c(256), c(256));
  const T conv4_1 = b->conv2(e + "conv4_1", conv4, 3, 1, s, c(256), c(256));
  b->set_dead(true, cfg.include_unused);  // cv_encoder/conv0: dead in the reference graph
  const T raw_cv = b->input("cost_volume", r.h, r.w, l);
  const T cv0 = b->conv2(v + "conv0", raw_cv, 3, 1, s, c(32), c(32));
  b->set_dead(false, true);
  const T cv0_1 = b->conv2(v + "conv0_1", conv0, 3, 1, s, c(32), c(32));  // reads conv0
  const T cv1 = b->conv2(v + "conv1", cv0_1, 3, 2, s, c(64), c(64));
  const T cv1_1 = b->conv2(v + "conv1_1", cv1, 3, 1, s, c(64), c(64));
  const T cv2 = b->conv2(v + "conv2", cv1_1, 3, 2, s, c(128), c(128));
  const T cv2_1 = b->conv2(v + "conv2_1", cv2, 3, 1, s, c(128), c(128));
  const T r4 = b->tconv(d + "refine4/upconv", conv4_1, c(128), true);
  const T concat4 = b->concat(d + "refine4/concat", {r4, conv3_1}, false);
  const T r3 = b->tconv(d + "refine3/upconv", concat4, c(128), true);
  const T sum3 = b->add(d + "refine3/sum", {r3, conv2_1, cv2_1});
  const T r2 = b->tconv(d + "refine2/upconv", sum3, c(64), true);
  const T sum2 = b->add(d + "refine2/sum", {r2, conv1_1, cv1_1});
  const T r1 = b->tconv(d + "refine1/upconv", sum2, c(32), true);
  const T sum1 = b->add(d + "refine1/sum", {r1, conv0_1, cv0_1});
  const T cost = b->conv2(d + "refine1/costvolume", sum1, 3, 1, s, l, l);
  b->output(cost);
  if (cfg.nb_soft_argmin) {
    std::vector<float> lambda(static_cast<size_t>(l));
    for (int i = 0; i < l; ++i) {  // numpy linspace(0.8, 1.2, L)
      lambda[static_cast<size_t>(i)] =
          l == 1 ? 0.8f : static_cast<float>(0.8 + 0.4 * i / static_cast<double>(l - 1));
    }
    b->output(b->soft_argmin("net_D_iter_D_refine/soft_argmin", cost, lambda, d_prev));
  }
  if (cfg.include_unused) b->output(cv0);
}

// Refinement net_D_iter_D_refine/net_D_single_refine/depth_org_reso (§7.5).
void build_refine(const NetConfig& cfg, const Resolved& r, Builder* b) {
  const auto c = [&cfg](int n) { return scaled_channels(n, cfg.width); };
  const std::string p = "net_D_iter_D_refine/net_D_single_refine/depth_org_reso/";
  const Pad s = Pad::kSame;
  const T x = b->input("refine_input", r.h, r.w, 4 + cfg.labels);
  const T conv0 = b->conv2(p + "conv0", x, 9, 1, s, c(32), c(32));
  const T conv0_1 = b->conv2(p + "conv0_1", conv0, 3, 1, s, c(32), c(32));
  const T conv1 = b->conv2(p + "conv1", conv0_1, 9, 2, s, c(64), c(64));
  const T conv1_1 = b->conv2(p + "conv1_1", conv1, 3, 1, s, c(64), c(64));
  const T conv2 = b->conv2(p + "conv2", conv1_1, 7, 2, s, c(128), c(128));
  const T conv2_1 = b->conv2(p + "conv2_1", conv2, 3, 1, s, c(128), c(128));
  const T conv3 = b->conv2(p + "conv3", conv2_1, 5, 2, s, c(256), c(256));
  const T conv3_1 = b->conv2(p + "conv3_1", conv3, 3, 1, s, c(256), c(256));
  const T conv4 = b->conv2(p + "conv4", conv3_1, 5, 2, s, c(512), c(512));
  const T conv4_1 = b->conv2(p + "conv4_1", conv4, 3, 1, s, c(512), c(512));
  const T r4 = b->tconv(p + "refine4/upconv", conv4_1, c(256), true);
  const T cat4 = b->concat(p + "refine4/concat", {r4, conv3_1}, false);
  const T r3 = b->tconv(p + "refine3/upconv", cat4, c(128), true);
  const T cat3 = b->concat(p + "refine3/concat", {r3, conv2_1}, false);
  const T r2 = b->tconv(p + "refine2/upconv", cat3, c(64), true);
  const T cat2 = b->concat(p + "refine2/concat", {r2, conv1_1}, false);
  const T r1 = b->tconv(p + "refine1/upconv", cat2, c(32), true);
  const T cat1 = b->concat(p + "refine1/concat", {r1, conv0_1}, false);
  const T h1 = b->conv(p + "predict_depth0/conv1", cat1, 3, 3, 1, 1, s, c(24), true);
  b->output(b->conv(p + "predict_depth0/conv2", h1, 3, 3, 1, 1, s, 1, false));
}

std::string fmt_width(double w) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", w);
  return buf;
}

Status invalid(std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return Status::kInvalidArgument;
}

}  // namespace

int scaled_channels(int c, double width) {
  return std::max(1, static_cast<int>(std::floor(c * width + 0.5)));
}

WeightSource random_weights(uint32_t seed) {
  return [seed](const std::string& name, const std::vector<int64_t>& shape,
                std::vector<float>* values, std::string*) {
    SplitMix rng{fnv1a(name, 0xcbf29ce484222325ull ^ (uint64_t{seed} << 32))};
    values->resize(static_cast<size_t>(product(shape)));
    if (shape.size() == 1) {  // bias
      for (float& v : *values) v = static_cast<float>(0.1 * rng.uniform() - 0.05);
      return Status::kOk;
    }
    // conv [kh,kw,Cin,Cout], deconv [4,4,Cout,Cin] (4 taps per output), dense [Nin,Nout].
    const bool deconv = name.find("upconv") != std::string::npos;
    const int64_t fan_in = shape.size() == 2 ? shape[0]
                           : deconv          ? 4 * shape[3]
                                             : shape[0] * shape[1] * shape[2];
    const double stddev = std::sqrt(2.0 / static_cast<double>(std::max<int64_t>(fan_in, 1)));
    for (float& v : *values) v = static_cast<float>(stddev * rng.normal());
    return Status::kOk;
  };
}

WeightSource zero_weights() {
  return [](const std::string&, const std::vector<int64_t>& shape, std::vector<float>* values,
            std::string*) {
    values->assign(static_cast<size_t>(product(shape)), 0.0f);
    return Status::kOk;
  };
}

Status build_network(const NetConfig& cfg, const WeightSource& weights, DtqWriter* out,
                     std::string* error) {
  if (out == nullptr) return invalid(error, "build_network: no output writer");
  Resolved r;
  std::string role;
  if (cfg.arch == "tracking1" || cfg.arch == "tracking2" || cfg.arch == "tracking3") {
    r.level = cfg.arch.back() - '0';
    r.w = 80 << (r.level - 1);
    r.h = 60 << (r.level - 1);
    role = "tracking";
  } else if (cfg.arch == "mapping_fb" || cfg.arch == "mapping_nb" || cfg.arch == "mapping_refine") {
    r.w = 320;
    r.h = 240;
    role = cfg.arch;
  } else {
    return invalid(error, "unknown arch '" + cfg.arch +
                              "' (expected tracking1, tracking2, tracking3, mapping_fb, "
                              "mapping_nb or mapping_refine)");
  }
  if (!(cfg.width > 0.0) || cfg.width > 16.0) {
    return invalid(error, "width multiplier " + fmt_width(cfg.width) + " outside (0, 16]");
  }
  if (cfg.labels < 1 || cfg.labels > 1024) {
    return invalid(error, "labels " + std::to_string(cfg.labels) + " outside [1, 1024]");
  }
  if (cfg.width_px != 0 || cfg.height_px != 0) {
    if (cfg.width_px < 1 || cfg.height_px < 1 || cfg.width_px > 8192 || cfg.height_px > 8192) {
      return invalid(error, "resolution " + std::to_string(cfg.width_px) + "x" +
                                std::to_string(cfg.height_px) + " invalid");
    }
    r.w = cfg.width_px;
    r.h = cfg.height_px;
  }
  if (r.level == 0 && (r.w % 16 != 0 || r.h % 16 != 0)) {
    return invalid(error, "mapping networks need W and H divisible by 16, got " +
                              std::to_string(r.w) + "x" + std::to_string(r.h) +
                              " (build them at CostVolumeConfig::net_width() x net_height(), "
                              "e.g. 160x128 for a 160x120 cost volume: the Mapper pads it)");
  }
  Builder b(weights, out);
  int values_per_hyp = 0;
  if (r.level != 0) {
    build_tracking(cfg, r, &b, &values_per_hyp);
  } else if (cfg.arch == "mapping_fb") {
    build_fb(cfg, r, &b);
  } else if (cfg.arch == "mapping_nb") {
    build_nb(cfg, r, &b);
  } else {
    build_refine(cfg, r, &b);
  }
  b.finish();
  if (!b.ok()) return invalid(error, cfg.arch + ": " + b.error());
  out->set_meta("role", role);
  out->set_meta("arch", cfg.arch);
  out->set_meta("width", fmt_width(cfg.width));
  out->set_meta("labels", r.level != 0 ? "0" : std::to_string(cfg.labels));
  out->set_meta("resolution", std::to_string(r.w) + "x" + std::to_string(r.h));
  out->set_meta("precision", "float32");
  out->set_meta("include_unused", cfg.include_unused ? "1" : "0");
  out->set_meta("checkpoint_params", std::to_string(b.params()));
  out->set_meta("unused_params", std::to_string(b.unused_params()));
  out->set_meta("unused_macs", std::to_string(b.unused_macs()));
  if (r.level != 0) {
    out->set_meta("level", std::to_string(r.level));
    out->set_meta("values_per_hypothesis", std::to_string(values_per_hyp));
    out->set_meta("hypothesis_layout",
                  "row j of [1,64,1,V] = motion_fc1 f[c*64+j] (fc1 "
                  "outputs permuted at build time)");
  }
  return Status::kOk;
}

Status ModelBlob::assign(const DtqWriter& writer, std::string* error) {
  std::vector<uint8_t> bytes;
  DEEPTAM_RETURN_IF_ERROR(writer.serialize(&bytes, error));
  storage_.assign(bytes.size() + 64, 0);
  const uintptr_t base = reinterpret_cast<uintptr_t>(storage_.data());
  uint8_t* aligned = storage_.data() + ((64 - base % 64) % 64);
  std::memcpy(aligned, bytes.data(), bytes.size());
  data_ = aligned;
  size_ = bytes.size();
  return Status::kOk;
}

namespace {

Status parse_blob(const ModelBlob& blob, const std::string& what, ModelView* model,
                  std::string* error) {
  ErrorInfo err;
  const Status s = ModelView::parse(blob.data(), blob.size(), model, &err);
  if (s != Status::kOk && error != nullptr) *error = what + ": parse: " + err.message();
  return s;
}

}  // namespace

Status measure_network(const NetConfig& config, NetworkFigures* out, std::string* error) {
  NetConfig cfg = config;
  ModelBlob blobs[2];
  ModelView models[2];
  for (int full = 0; full < 2; ++full) {
    cfg.include_unused = full != 0;
    DtqWriter writer;
    DEEPTAM_RETURN_IF_ERROR(build_network(cfg, zero_weights(), &writer, error));
    DEEPTAM_RETURN_IF_ERROR(blobs[full].assign(writer, error));
    DEEPTAM_RETURN_IF_ERROR(parse_blob(blobs[full], cfg.arch, &models[full], error));
  }
  const ModelStats needed = model_stats(models[0]);
  const ModelStats all = model_stats(models[1]);
  *out = NetworkFigures{};
  out->params = all.params;
  out->macs = needed.macs;
  out->macs_all = all.macs;
  out->params_needed = needed.params;
  out->num_ops = models[0].num_ops();
  const char* ckpt = models[0].meta("checkpoint_params");
  const char* unused_macs = models[0].meta("unused_macs");
  if (ckpt == nullptr || unused_macs == nullptr || std::stoll(ckpt) != all.params ||
      needed.macs + std::stoll(unused_macs) != all.macs) {
    if (error != nullptr) {
      *error = cfg.arch +
               ": metadata checkpoint_params/unused_macs disagree with the graph "
               "built with include_unused";
    }
    return Status::kInternal;
  }
  const KernelTable& kernels = default_kernels();
  ErrorInfo err;
  const Status s =
      required_arena_bytes(models[0], kernels, kernels.runnable, {}, &out->arena, &err);
  if (s != Status::kOk) {
    if (error != nullptr) *error = cfg.arch + ": cannot plan: " + err.message();
    return s;
  }
  return Status::kOk;
}

namespace graph_layout {

std::vector<float> conv_tf_to_ohwi(const std::vector<float>& tf, int kh, int kw, int cin,
                                   int cout) {
  std::vector<float> o(tf.size());
  for (int u = 0; u < kh; ++u)
    for (int v = 0; v < kw; ++v)
      for (int c = 0; c < cin; ++c)
        for (int k = 0; k < cout; ++k) {
          o[static_cast<size_t>(((int64_t{k} * kh + u) * kw + v) * cin + c)] =
              tf[static_cast<size_t>(((int64_t{u} * kw + v) * cin + c) * cout + k)];
        }
  return o;
}

std::vector<float> tconv_tf_to_ohwi(const std::vector<float>& tf, int kh, int kw, int cin,
                                    int cout) {
  std::vector<float> o(tf.size());
  for (int u = 0; u < kh; ++u)
    for (int v = 0; v < kw; ++v)
      for (int k = 0; k < cout; ++k)
        for (int c = 0; c < cin; ++c) {
          o[static_cast<size_t>(((int64_t{k} * kh + u) * kw + v) * cin + c)] =
              tf[static_cast<size_t>(((int64_t{u} * kw + v) * cout + k) * cin + c)];
        }
  return o;
}

namespace {
// Old output neuron held by new neuron n (new n = j*V + c holds old c*H + j).
int64_t hypothesis_source(int64_t n, int64_t nout, int hypotheses) {
  if (hypotheses <= 0 || nout % hypotheses != 0) return n;
  const int64_t v = nout / hypotheses;
  return (n % v) * hypotheses + n / v;
}
}  // namespace

std::vector<float> dense_tf_to_fc(const std::vector<float>& tf, int nin, int nout, int hypotheses) {
  std::vector<float> o(tf.size());
  for (int64_t n = 0; n < nout; ++n) {
    const int64_t src = hypothesis_source(n, nout, hypotheses);
    for (int64_t k = 0; k < nin; ++k) {
      o[static_cast<size_t>(n * nin + k)] = tf[static_cast<size_t>(k * nout + src)];
    }
  }
  return o;
}

std::vector<float> permute_hypothesis_bias(const std::vector<float>& bias, int hypotheses) {
  std::vector<float> o(bias.size());
  const int64_t nout = static_cast<int64_t>(bias.size());
  for (int64_t n = 0; n < nout; ++n) {
    o[static_cast<size_t>(n)] = bias[static_cast<size_t>(hypothesis_source(n, nout, hypotheses))];
  }
  return o;
}

}  // namespace graph_layout

}  // namespace quant
}  // namespace deeptam
