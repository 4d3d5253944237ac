#include "quant/calibrate.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>

#include "deeptam/dispatch.h"
#include "quant/deeptam_graphs.h"

namespace deeptam {
namespace quant {
namespace {

Status fail(std::string* error, Status s, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return s;
}

// Quantization entry of element `i` of a view whose last axis has `c` channels.
float view_scale(const QuantParams& q, int64_t i, int32_t c) {
  return q.count <= 1 ? (q.count == 1 ? q.scale[0] : 1.0f) : q.scale[i % c];
}
int32_t view_zp(const QuantParams& q, int64_t i, int32_t c) {
  return q.count <= 1 ? (q.count == 1 ? q.zero_point[0] : 0) : q.zero_point[i % c];
}

}  // namespace

int64_t GraphTensor::elements() const {
  int64_t e = 1;
  for (int32_t d : dims) e *= d;
  return e;
}

int32_t Graph::find(const std::string& name) const {
  for (size_t i = 0; i < tensors.size(); ++i) {
    if (tensors[i].name == name) return static_cast<int32_t>(i);
  }
  return -1;
}

int32_t Graph::find_op(const std::string& name) const {
  for (size_t i = 0; i < ops.size(); ++i) {
    if (ops[i].name == name) return static_cast<int32_t>(i);
  }
  return -1;
}

int32_t Graph::producer(int32_t t) const {
  for (size_t i = 0; i < ops.size(); ++i) {
    for (int32_t o : ops[i].outputs) {
      if (o == t) return static_cast<int32_t>(i);
    }
  }
  return -1;
}

int32_t Graph::add_tensor(GraphTensor t) {
  tensors.push_back(std::move(t));
  return static_cast<int32_t>(tensors.size()) - 1;
}

std::string Graph::meta_value(const std::string& key) const {
  for (const auto& kv : meta) {
    if (kv.first == key) return kv.second;
  }
  return "";
}

bool make_graph_input_s8(Graph* g, const std::string& name) {
  const int32_t t = g->find(name);
  for (size_t i = 0; t >= 0 && i < g->ops.size(); ++i) {
    const GraphOp& op = g->ops[i];
    if (op.type != OpType::kQuantize || op.inputs.empty() || op.inputs[0] != t) continue;
    const int32_t q = op.outputs[0];
    for (int32_t& in : g->inputs) {
      if (in == t) in = q;
    }
    g->ops.erase(g->ops.begin() + static_cast<long>(i));
    g->tensors[static_cast<size_t>(t)].name = name + "/float_unused";
    g->tensors[static_cast<size_t>(q)].name = name;
    return true;
  }
  return false;
}

void Graph::set_meta(const std::string& key, const std::string& value) {
  for (auto& kv : meta) {
    if (kv.first == key) {
      kv.second = value;
      return;
    }
  }
  meta.emplace_back(key, value);
}

Status graph_from_model(const ModelView& m, Graph* out, std::string*) {
  Graph g;
  for (int32_t t = 0; t < m.num_tensors(); ++t) {
    const TensorInfo ti = m.tensor(t);
    GraphTensor gt;
    gt.name = ti.name;
    gt.dtype = ti.dtype;
    gt.dims.assign(ti.dims, ti.dims + ti.rank);
    gt.constant = ti.is_constant;
    if (ti.is_constant && ti.data_bytes > 0) {
      const uint8_t* p = static_cast<const uint8_t*>(ti.data);
      gt.bytes.assign(p, p + ti.data_bytes);
    }
    for (int32_t k = 0; k < ti.quant.count; ++k) {
      gt.quant.scale.push_back(ti.quant.scale[k]);
      gt.quant.zero_point.push_back(ti.quant.zero_point[k]);
    }
    gt.quant.axis = ti.quant.axis;
    gt.packing = ti.packing;
    g.tensors.push_back(std::move(gt));
  }
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const OpInfo oi = m.op(i);
    GraphOp op;
    op.type = oi.type;
    op.name = oi.name;
    op.inputs.assign(oi.inputs, oi.inputs + oi.num_inputs);
    op.outputs.assign(oi.outputs, oi.outputs + oi.num_outputs);
    int n = kMaxOpAttrs;
    while (n > 0 && oi.attrs[n - 1] == 0) --n;
    op.attrs.assign(oi.attrs, oi.attrs + n);
    g.ops.push_back(std::move(op));
  }
  for (int32_t i = 0; i < m.num_inputs(); ++i) g.inputs.push_back(m.input(i));
  for (int32_t i = 0; i < m.num_outputs(); ++i) g.outputs.push_back(m.output(i));
  for (int32_t i = 0; i < m.num_meta(); ++i) {
    const char* k = nullptr;
    const char* v = nullptr;
    m.meta_at(i, &k, &v);
    g.meta.emplace_back(k, v);
  }
  *out = std::move(g);
  return Status::kOk;
}

Status graph_from_bytes(const std::vector<uint8_t>& blob, Graph* out, std::string* error) {
  // ModelView::parse needs a 64-byte aligned blob.
  std::vector<uint8_t> storage(blob.size() + 64);
  const uintptr_t base = reinterpret_cast<uintptr_t>(storage.data());
  uint8_t* p = storage.data() + ((64 - base % 64) % 64);
  if (!blob.empty()) std::memcpy(p, blob.data(), blob.size());
  ModelView m;
  ErrorInfo err;
  const Status s = ModelView::parse(p, blob.size(), &m, &err);
  if (s != Status::kOk) return fail(error, s, err.message());
  return graph_from_model(m, out, error);
}

Status graph_from_file(const std::string& path, Graph* out, std::string* error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(error, Status::kInvalidArgument, path + ": cannot open");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const Status s = graph_from_bytes(bytes, out, error);
  if (s != Status::kOk && error != nullptr) *error = path + ": " + *error;
  return s;
}

Status graph_to_writer(const Graph& g, DtqWriter* w, std::string*) {
  *w = DtqWriter();
  for (const GraphTensor& t : g.tensors) {
    if (t.constant) {
      w->add_constant(t.name, t.dtype, t.dims, t.bytes, t.quant, t.packing);
    } else {
      w->add_activation(t.name, t.dtype, t.dims, t.quant);
    }
  }
  for (const GraphOp& op : g.ops) w->add_op(op.type, op.name, op.inputs, op.outputs, op.attrs);
  w->set_inputs(g.inputs);
  w->set_outputs(g.outputs);
  for (const auto& kv : g.meta) w->set_meta(kv.first, kv.second);
  return Status::kOk;
}

Status graph_serialize(const Graph& g, std::vector<uint8_t>* out, std::string* error) {
  DtqWriter w;
  DEEPTAM_RETURN_IF_ERROR(graph_to_writer(g, &w, error));
  return w.serialize(out, error);
}

Graph with_all_activations_as_outputs(const Graph& g) {
  Graph r = g;
  std::set<int32_t> seen(g.outputs.begin(), g.outputs.end());
  for (const GraphOp& op : g.ops) {
    for (int32_t t : op.outputs) {
      if (seen.insert(t).second) r.outputs.push_back(t);
    }
  }
  return r;
}

// ---------------------------------------------------------------------------------------------

struct GraphRunner::Impl {
  ModelBlob blob;
  ModelView model;
  ArenaRequirements req;
  std::unique_ptr<uint8_t, void (*)(void*)> arena{nullptr, std::free};
  Engine engine;
};

GraphRunner::GraphRunner() : impl_(new Impl) {}
GraphRunner::~GraphRunner() = default;

Status GraphRunner::load(const Graph& g, std::string* error, const EngineOptions& options) {
  impl_.reset(new Impl);
  DtqWriter w;
  DEEPTAM_RETURN_IF_ERROR(graph_to_writer(g, &w, error));
  DEEPTAM_RETURN_IF_ERROR(impl_->blob.assign(w, error));
  ErrorInfo err;
  Status s = ModelView::parse(impl_->blob.data(), impl_->blob.size(), &impl_->model, &err);
  if (s != Status::kOk) return fail(error, s, std::string("parse: ") + err.message());
  const KernelTable& k = default_kernels();
  s = required_arena_bytes(impl_->model, k, k.runnable, options, &impl_->req, &err);
  if (s != Status::kOk) return fail(error, s, std::string("plan: ") + err.message());
  const size_t bytes = (impl_->req.total_bytes + 63) / 64 * 64;
  impl_->arena.reset(static_cast<uint8_t*>(std::aligned_alloc(64, bytes == 0 ? 64 : bytes)));
  s = impl_->engine.init(impl_->model, k, {impl_->arena.get(), impl_->req.total_bytes}, options);
  if (s != Status::kOk) {
    return fail(error, s, std::string("init: ") + impl_->engine.last_error().message());
  }
  return Status::kOk;
}

const ModelView& GraphRunner::model() const { return impl_->model; }
Engine& GraphRunner::engine() { return impl_->engine; }
size_t GraphRunner::input_bytes(int32_t i) const { return impl_->engine.input_bytes(i); }

Status GraphRunner::run(const std::vector<const void*>& inputs,
                        std::vector<std::vector<float>>* outputs, std::string* error) {
  Engine& e = impl_->engine;
  const ModelView& m = impl_->model;
  if (static_cast<int32_t>(inputs.size()) != m.num_inputs()) {
    return fail(error, Status::kInvalidArgument, "wrong number of inputs");
  }
  std::vector<ConstByteSpan> in;
  for (size_t i = 0; i < inputs.size(); ++i) {
    in.push_back({inputs[i], e.input_bytes(static_cast<int32_t>(i))});
  }
  std::vector<std::vector<uint8_t>> raw(static_cast<size_t>(m.num_outputs()));
  std::vector<ByteSpan> out;
  for (int32_t i = 0; i < m.num_outputs(); ++i) {
    raw[static_cast<size_t>(i)].resize(e.output_bytes(i));
    out.push_back({raw[static_cast<size_t>(i)].data(), e.output_bytes(i)});
  }
  const Status s = e.run(in.data(), static_cast<int32_t>(in.size()), out.data(),
                         static_cast<int32_t>(out.size()));
  if (s != Status::kOk) {
    return fail(error, s,
                std::string("run: op ") + std::to_string(e.last_error_op()) + ": " +
                    e.last_error().message());
  }
  outputs->resize(raw.size());
  for (int32_t i = 0; i < m.num_outputs(); ++i) {
    const TensorView v = e.output_view(i);
    const std::vector<uint8_t>& r = raw[static_cast<size_t>(i)];
    std::vector<float>& o = (*outputs)[static_cast<size_t>(i)];
    const int64_t n = v.elements();
    o.resize(static_cast<size_t>(n));
    for (int64_t k = 0; k < n; ++k) {
      const size_t kk = static_cast<size_t>(k);
      switch (v.dtype) {
        case DType::kF32:
          std::memcpy(&o[kk], r.data() + 4 * kk, 4);
          break;
        case DType::kS32: {
          int32_t x;
          std::memcpy(&x, r.data() + 4 * kk, 4);
          o[kk] = static_cast<float>(x);
          break;
        }
        case DType::kS8:
        case DType::kU8: {
          const int32_t q =
              v.dtype == DType::kS8 ? int32_t{static_cast<int8_t>(r[kk])} : int32_t{r[kk]};
          o[kk] = view_scale(v.quant, k, v.c) * static_cast<float>(q - view_zp(v.quant, k, v.c));
          break;
        }
        case DType::kInvalid:
          o[kk] = 0.0f;
          break;
      }
    }
  }
  return Status::kOk;
}

// ---------------------------------------------------------------------------------------------

Status check_sample(const Graph& g, const CalibSample& s, std::string* error) {
  for (int32_t id : g.inputs) {
    const GraphTensor& t = g.tensors[static_cast<size_t>(id)];
    const auto it = s.inputs.find(t.name);
    if (it == s.inputs.end()) {
      return fail(error, Status::kInvalidArgument,
                  "calibration sample has no input '" + t.name + "'");
    }
    if (static_cast<int64_t>(it->second.size()) != t.elements()) {
      return fail(error, Status::kInvalidArgument,
                  "calibration input '" + t.name + "' has " + std::to_string(it->second.size()) +
                      " values, the model expects " + std::to_string(t.elements()));
    }
    for (float v : it->second) {
      if (!std::isfinite(v)) {
        return fail(error, Status::kInvalidArgument,
                    "calibration input '" + t.name + "' holds a non-finite value");
      }
    }
  }
  for (const auto& kv : s.inputs) {
    bool known = false;
    for (int32_t id : g.inputs)
      known = known || g.tensors[static_cast<size_t>(id)].name == kv.first;
    if (!known) {
      return fail(error, Status::kInvalidArgument,
                  "calibration sample has '" + kv.first + "', which is not a graph input");
    }
  }
  return Status::kOk;
}

const char* range_method_name(RangeMethod m) {
  switch (m) {
    case RangeMethod::kMinMax:
      return "minmax";
    case RangeMethod::kPercentile:
      return "percentile";
    case RangeMethod::kMse:
      return "mse";
  }
  return "?";
}

bool parse_range_method(const std::string& s, RangeMethod* out) {
  if (s == "minmax")
    *out = RangeMethod::kMinMax;
  else if (s == "percentile")
    *out = RangeMethod::kPercentile;
  else if (s == "mse")
    *out = RangeMethod::kMse;
  else
    return false;
  return true;
}

const TensorStats* Calibration::find(const std::string& name) const {
  const auto it = tensors.find(name);
  return it == tensors.end() ? nullptr : &it->second;
}

namespace {

void first_pass(TensorStats* st, const float* v, int64_t n, int32_t channels, bool per_channel) {
  if (per_channel && st->channel_min.empty()) {
    st->channel_min.assign(static_cast<size_t>(channels), HUGE_VAL);
    st->channel_max.assign(static_cast<size_t>(channels), -HUGE_VAL);
  }
  if (st->count == 0) st->min = HUGE_VAL, st->max = -HUGE_VAL;
  for (int64_t i = 0; i < n; ++i) {
    const double x = v[i];
    st->min = std::min(st->min, x);
    st->max = std::max(st->max, x);
    st->sum += x;
    st->sum_sq += x * x;
    if (per_channel) {
      const size_t c = static_cast<size_t>(i % channels);
      st->channel_min[c] = std::min(st->channel_min[c], x);
      st->channel_max[c] = std::max(st->channel_max[c], x);
    }
  }
  st->count += n;
}

void hist_pass(TensorStats* st, const float* v, int64_t n, int32_t bins) {
  if (st->hist.empty()) st->hist.assign(static_cast<size_t>(bins), 0);
  const double width = st->max - st->min;
  for (int64_t i = 0; i < n; ++i) {
    int64_t b = 0;
    if (width > 0) {
      b = static_cast<int64_t>(std::floor((static_cast<double>(v[i]) - st->min) / width * bins));
      b = std::min<int64_t>(std::max<int64_t>(b, 0), bins - 1);
    }
    ++st->hist[static_cast<size_t>(b)];
  }
}

}  // namespace

Status calibrate(const Graph& g, const std::vector<CalibSample>& samples,
                 const RangeOptions& options, Calibration* out, std::string* error,
                 const ProgressFn& progress) {
  if (samples.empty()) return fail(error, Status::kInvalidArgument, "no calibration samples");
  if (options.bins < 16) return fail(error, Status::kInvalidArgument, "bins < 16");
  for (const GraphTensor& t : g.tensors) {
    if (!t.constant && t.dtype != DType::kF32) {
      return fail(error, Status::kInvalidArgument,
                  "tensor '" + t.name + "' is " + dtype_name(t.dtype) +
                      ": calibration needs a float32 model");
    }
  }
  for (const CalibSample& s : samples) DEEPTAM_RETURN_IF_ERROR(check_sample(g, s, error));
  const Graph obs = with_all_activations_as_outputs(g);
  GraphRunner runner;
  DEEPTAM_RETURN_IF_ERROR(runner.load(obs, error));
  Calibration cal;
  cal.options = options;
  cal.num_samples = static_cast<int32_t>(samples.size());
  const bool need_hist = options.method != RangeMethod::kMinMax;
  // Keep the activations for the histogram pass when they are small; otherwise run again.
  int64_t act_values = 0;
  for (int32_t t : obs.outputs) act_values += obs.tensors[static_cast<size_t>(t)].elements();
  const bool cache =
      need_hist && act_values * static_cast<int64_t>(samples.size()) <= (int64_t{64} << 20);
  std::vector<std::vector<std::vector<float>>> cached;
  const int total = static_cast<int>(samples.size()) * (need_hist && !cache ? 2 : 1);
  int done = 0;
  for (int pass = 0; pass < (need_hist ? 2 : 1); ++pass) {
    for (size_t si = 0; si < samples.size(); ++si) {
      const CalibSample& s = samples[si];
      std::vector<const void*> in;
      for (int32_t id : g.inputs) {
        const GraphTensor& t = g.tensors[static_cast<size_t>(id)];
        const std::vector<float>& v = s.inputs.at(t.name);
        in.push_back(v.data());
        TensorStats& st = cal.tensors[t.name];
        st.name = t.name;
        if (pass == 0)
          first_pass(&st, v.data(), t.elements(), t.channels(), true);
        else
          hist_pass(&st, v.data(), t.elements(), options.bins);
      }
      std::vector<std::vector<float>> outs;
      if (pass == 1 && cache) {
        outs = std::move(cached[si]);
      } else {
        const Status st = runner.run(in, &outs, error);
        if (st != Status::kOk) return st;
        if (progress) progress("calibrate", ++done, total);
      }
      for (size_t k = 0; k < obs.outputs.size(); ++k) {
        const GraphTensor& t = obs.tensors[static_cast<size_t>(obs.outputs[k])];
        const std::vector<float>& v = outs[k];
        for (float x : v) {
          if (!std::isfinite(x)) {
            return fail(error, Status::kInvalidArgument,
                        "activation '" + t.name + "' is not finite on calibration sample " +
                            std::to_string(si));
          }
        }
        TensorStats& st = cal.tensors[t.name];
        st.name = t.name;
        if (pass == 0)
          first_pass(&st, v.data(), static_cast<int64_t>(v.size()), t.channels(), false);
        else
          hist_pass(&st, v.data(), static_cast<int64_t>(v.size()), options.bins);
      }
      if (pass == 0 && cache) cached.push_back(std::move(outs));
    }
  }
  *out = std::move(cal);
  return Status::kOk;
}

double histogram_quant_mse(const TensorStats& s, double lo, double hi) {
  lo = std::min(lo, 0.0);
  hi = std::max(hi, 0.0);
  const double step = (hi - lo) / 255.0;
  if (s.hist.empty() || s.count == 0) return step * step / 12.0;
  const double width = (s.max - s.min) / static_cast<double>(s.hist.size());
  double err = 0.0;
  for (size_t b = 0; b < s.hist.size(); ++b) {
    if (s.hist[b] == 0) continue;
    const double v = s.min + (static_cast<double>(b) + 0.5) * width;
    double e = step * step / 12.0;
    if (v < lo) e = (lo - v) * (lo - v);
    if (v > hi) e = (v - hi) * (v - hi);
    err += e * static_cast<double>(s.hist[b]);
  }
  return err / static_cast<double>(s.count);
}

namespace {

double histogram_quantile(const TensorStats& s, double q) {
  const double target = q * static_cast<double>(s.count);
  const double width = (s.max - s.min) / static_cast<double>(s.hist.size());
  double cum = 0.0;
  for (size_t b = 0; b < s.hist.size(); ++b) {
    const double n = static_cast<double>(s.hist[b]);
    if (n > 0 && cum + n >= target) {
      const double frac = std::min(1.0, std::max(0.0, (target - cum) / n));
      return s.min + (static_cast<double>(b) + frac) * width;
    }
    cum += n;
  }
  return s.max;
}

}  // namespace

void estimate_range(const TensorStats& s, const RangeOptions& o, double* lo, double* hi) {
  *lo = s.min;
  *hi = s.max;
  if (o.method == RangeMethod::kMinMax || s.hist.empty() || s.count == 0 || !(s.max > s.min)) {
    return;
  }
  if (o.method == RangeMethod::kPercentile) {
    const double p = std::min(100.0, std::max(50.0, o.percentile)) / 100.0;
    *lo = std::max(s.min, histogram_quantile(s, 1.0 - p));
    *hi = std::min(s.max, histogram_quantile(s, p));
    return;
  }
  // MSE: shrink both ends toward 0 together, then refine each end alone. Candidates are visited
  // from the widest down with strict improvement, so ties keep the wider range.
  constexpr int kSteps = 100;
  double best_lo = s.min, best_hi = s.max;
  double best = histogram_quant_mse(s, best_lo, best_hi);
  for (int k = kSteps - 1; k >= 1; --k) {
    const double a = static_cast<double>(k) / kSteps;
    const double e = histogram_quant_mse(s, s.min * a, s.max * a);
    if (e < best) best = e, best_lo = s.min * a, best_hi = s.max * a;
  }
  const double joint_lo = best_lo, joint_hi = best_hi;
  for (int k = 2 * kSteps; k >= 1; --k) {  // hi alone in (0, 2] x the joint choice, within max
    const double h = std::min(s.max, joint_hi * static_cast<double>(k) / kSteps);
    const double e = histogram_quant_mse(s, best_lo, h);
    if (e < best) best = e, best_hi = h;
  }
  for (int k = 2 * kSteps; k >= 1; --k) {
    const double l = std::max(s.min, joint_lo * static_cast<double>(k) / kSteps);
    const double e = histogram_quant_mse(s, l, best_hi);
    if (e < best) best = e, best_lo = l;
  }
  *lo = best_lo;
  *hi = best_hi;
}

}  // namespace quant
}  // namespace deeptam
