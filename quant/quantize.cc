#include "quant/quantize.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "quant/multiplier.h"

namespace deeptam {
namespace quant {
namespace {

Status fail(std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return Status::kInvalidArgument;
}

int32_t attr_at(const GraphOp& op, size_t i) { return i < op.attrs.size() ? op.attrs[i] : 0; }

std::vector<float> as_floats(const GraphTensor& t) {
  std::vector<float> v(t.bytes.size() / 4);
  if (!v.empty()) std::memcpy(v.data(), t.bytes.data(), v.size() * 4);
  return v;
}

template <typename T>
std::vector<uint8_t> to_bytes(const std::vector<T>& v) {
  std::vector<uint8_t> b(v.size() * sizeof(T));
  if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

bool is_view_op(OpType t) {
  return t == OpType::kReshape || t == OpType::kCrop || t == OpType::kResizeNearest;
}

struct Quantizer {
  const Graph& f;
  const Calibration& cal;
  const QuantizeOptions& o;
  std::string* error;

  Graph q;
  std::vector<int32_t> s8_of, f32_of;  // float tensor id -> id in q (-1: not yet)
  std::vector<int32_t> parent;         // union-find over float tensor ids
  std::vector<bool> qop;
  std::vector<float> scale;  // recorded params per float tensor
  std::vector<int32_t> zp;
  std::vector<double> range_lo, range_hi;
  std::vector<double> producer_scale;  // per op: the scale the op requantizes for
  std::vector<bool> per_channel_input;
  std::vector<std::vector<float>> in_scale;
  std::vector<std::vector<int32_t>> in_zp;
  std::set<int32_t> graph_outputs;
  QuantizedModel* out = nullptr;

  int32_t root(int32_t t) {
    while (parent[static_cast<size_t>(t)] != t) t = parent[static_cast<size_t>(t)];
    return t;
  }
  void unite(int32_t a, int32_t b) {
    a = root(a), b = root(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }
  const GraphTensor& ft(int32_t id) const { return f.tensors[static_cast<size_t>(id)]; }

  Status run();
  Status decide();
  Status ranges();
  int32_t get_s8(int32_t t);
  int32_t get_f32(int32_t t);
  int32_t new_s8_output(int32_t t);
  int32_t new_f32_output(int32_t t);
  int32_t copy_constant(int32_t t);
  void after_op(int32_t t);
  Status emit_weighted(size_t i, LayerQuantInfo* info);
  Status emit(size_t i);
};

Status Quantizer::decide() {
  const size_t nt = f.tensors.size();
  for (const GraphTensor& t : f.tensors) {
    if (!t.constant && t.dtype != DType::kF32) {
      return fail(error, "tensor '" + t.name + "' is " + dtype_name(t.dtype) +
                             ": the quantizer needs a float32 model");
    }
  }
  std::set<std::string> keep(o.keep_float.begin(), o.keep_float.end());
  for (const std::string& k : keep) {
    if (f.find_op(k) < 0) return fail(error, "--keep-float: no layer (op) called '" + k + "'");
  }
  for (const auto& kv : o.fault_output_scale) {
    if (f.find_op(kv.first) < 0) return fail(error, "fault: no layer called '" + kv.first + "'");
  }
  qop.assign(f.ops.size(), false);
  for (size_t i = 0; i < f.ops.size(); ++i) {
    const GraphOp& op = f.ops[i];
    if (op.type == OpType::kQuantize || op.type == OpType::kDequantize) {
      return fail(error, "op '" + op.name + "' is a quantize/dequantize: model already quantized");
    }
    bool quantize = keep.count(op.name) == 0;
    if ((op.type == OpType::kSoftmax || op.type == OpType::kSoftArgmin) && !o.int8_softmax) {
      quantize = false;
    }
    qop[i] = quantize;
  }
  parent.resize(nt);
  for (size_t t = 0; t < nt; ++t) parent[t] = static_cast<int32_t>(t);
  for (size_t i = 0; i < f.ops.size(); ++i) {
    const GraphOp& op = f.ops[i];
    if (!qop[i]) continue;
    if (is_view_op(op.type)) unite(op.inputs[0], op.outputs[0]);
    if (op.type == OpType::kConcat) {
      for (int32_t x : op.inputs) unite(x, op.outputs[0]);
    }
  }
  graph_outputs.insert(f.outputs.begin(), f.outputs.end());
  // Per-channel inputs: every consumer is a quantized conv2d and the input joins no group.
  per_channel_input.assign(nt, false);
  for (int32_t in : f.inputs) {
    bool ok = o.input_quant == InputQuant::kAuto && ft(in).channels() > 1;
    bool used = false;
    for (size_t i = 0; ok && i < f.ops.size(); ++i) {
      const GraphOp& op = f.ops[i];
      for (size_t k = 0; k < op.inputs.size(); ++k) {
        if (op.inputs[k] != in) continue;
        used = true;
        ok = ok && qop[i] && op.type == OpType::kConv2d && k == 0;
      }
    }
    for (size_t t = 0; ok && t < nt; ++t) {
      ok = !(static_cast<int32_t>(t) != in && root(static_cast<int32_t>(t)) == root(in));
    }
    per_channel_input[static_cast<size_t>(in)] = ok && used && !graph_outputs.count(in);
  }
  return Status::kOk;
}

Status Quantizer::ranges() {
  const size_t nt = f.tensors.size();
  if (o.range.method != RangeMethod::kMinMax) {
    for (const auto& kv : cal.tensors) {
      if (kv.second.hist.empty() && kv.second.max > kv.second.min) {
        return fail(error, std::string("range method ") + range_method_name(o.range.method) +
                               " needs histograms: calibrate with a method other than minmax");
      }
    }
  }
  range_lo.assign(nt, 0.0);
  range_hi.assign(nt, 0.0);
  std::vector<double> glo(nt, HUGE_VAL), ghi(nt, -HUGE_VAL);
  std::vector<bool> fixed_softmax(nt, false);
  for (size_t t = 0; t < nt; ++t) {
    const GraphTensor& g = f.tensors[t];
    if (g.constant) continue;
    const TensorStats* st = cal.find(g.name);
    if (st == nullptr || st->count == 0) continue;
    estimate_range(*st, o.range, &range_lo[t], &range_hi[t]);
    const size_t r = static_cast<size_t>(root(static_cast<int32_t>(t)));
    glo[r] = std::min(glo[r], range_lo[t]);
    ghi[r] = std::max(ghi[r], range_hi[t]);
  }
  for (size_t i = 0; i < f.ops.size(); ++i) {
    if (qop[i] && f.ops[i].type == OpType::kSoftmax) {
      fixed_softmax[static_cast<size_t>(root(f.ops[i].outputs[0]))] = true;
    }
  }
  scale.assign(nt, 0.0f);
  zp.assign(nt, 0);
  for (size_t t = 0; t < nt; ++t) {
    if (f.tensors[t].constant) continue;
    const size_t r = static_cast<size_t>(root(static_cast<int32_t>(t)));
    if (fixed_softmax[r]) {
      scale[t] = 1.0f / 256.0f;
      zp[t] = -128;
    } else if (glo[r] <= ghi[r]) {
      activation_params(glo[r], ghi[r], &scale[t], &zp[t]);
    }
  }
  // Faults: the whole group records factor x scale; the named op keeps requantizing for s.
  producer_scale.assign(f.ops.size(), 0.0);
  for (size_t i = 0; i < f.ops.size(); ++i) {
    const int32_t y = f.ops[i].outputs[0];
    producer_scale[i] = scale[static_cast<size_t>(y)];
  }
  for (const auto& kv : o.fault_output_scale) {
    const size_t i = static_cast<size_t>(f.find_op(kv.first));
    const int32_t r = root(f.ops[i].outputs[0]);
    for (size_t t = 0; t < nt; ++t) {
      if (root(static_cast<int32_t>(t)) == r) {
        scale[t] = static_cast<float>(static_cast<double>(scale[t]) * kv.second);
      }
    }
    for (size_t k = 0; k < f.ops.size(); ++k) {
      if (k != i && root(f.ops[k].outputs[0]) == r) {
        producer_scale[k] = scale[static_cast<size_t>(f.ops[k].outputs[0])];
      }
    }
  }
  // Per-channel input params.
  in_scale.assign(nt, {});
  in_zp.assign(nt, {});
  for (int32_t in : f.inputs) {
    const size_t t = static_cast<size_t>(in);
    const TensorStats* st = cal.find(ft(in).name);
    if (st == nullptr)
      return fail(error, "no calibration statistics for input '" + ft(in).name + "'");
    if (!per_channel_input[t]) {
      in_scale[t] = {scale[t]};
      in_zp[t] = {zp[t]};
      continue;
    }
    for (size_t c = 0; c < st->channel_min.size(); ++c) {
      float s = 0;
      int32_t z = 0;
      activation_params(st->channel_min[c], st->channel_max[c], &s, &z);
      in_scale[t].push_back(s);
      in_zp[t].push_back(z);
    }
  }
  return Status::kOk;
}

int32_t Quantizer::new_s8_output(int32_t t) {
  const GraphTensor& g = ft(t);
  GraphTensor n;
  n.name = graph_outputs.count(t) ? g.name + "/int8" : g.name;
  n.dtype = DType::kS8;
  n.dims = g.dims;
  n.quant = QuantSpec::per_tensor(scale[static_cast<size_t>(t)], zp[static_cast<size_t>(t)]);
  s8_of[static_cast<size_t>(t)] = q.add_tensor(n);
  return s8_of[static_cast<size_t>(t)];
}

int32_t Quantizer::new_f32_output(int32_t t) {
  GraphTensor n;
  n.name = ft(t).name;
  n.dtype = DType::kF32;
  n.dims = ft(t).dims;
  f32_of[static_cast<size_t>(t)] = q.add_tensor(n);
  return f32_of[static_cast<size_t>(t)];
}

int32_t Quantizer::get_s8(int32_t t) {
  const size_t k = static_cast<size_t>(t);
  if (s8_of[k] >= 0) return s8_of[k];
  const int32_t src = get_f32(t);
  GraphTensor n;
  n.name = ft(t).name + "/quantized";
  n.dtype = DType::kS8;
  n.dims = ft(t).dims;
  if (!in_scale[k].empty()) {
    n.quant.scale = in_scale[k];
    n.quant.zero_point = in_zp[k];
    n.quant.axis = in_scale[k].size() > 1 ? static_cast<int32_t>(n.dims.size()) - 1 : 0;
  } else {
    n.quant = QuantSpec::per_tensor(scale[k], zp[k]);
  }
  s8_of[k] = q.add_tensor(n);
  q.ops.push_back(GraphOp{OpType::kQuantize, ft(t).name + "/quantize", {src}, {s8_of[k]}, {}});
  return s8_of[k];
}

int32_t Quantizer::get_f32(int32_t t) {
  const size_t k = static_cast<size_t>(t);
  if (f32_of[k] >= 0) return f32_of[k];
  const int32_t src = s8_of[k];
  GraphTensor n;
  n.name = ft(t).name + "/dequantized";
  n.dtype = DType::kF32;
  n.dims = ft(t).dims;
  f32_of[k] = q.add_tensor(n);
  q.ops.push_back(GraphOp{OpType::kDequantize, ft(t).name + "/dequantize", {src}, {f32_of[k]}, {}});
  return f32_of[k];
}

int32_t Quantizer::copy_constant(int32_t t) { return q.add_tensor(ft(t)); }

// A quantized op just produced s8 tensor t: a graph output gets its dequantize here.
void Quantizer::after_op(int32_t t) {
  if (!graph_outputs.count(t) || s8_of[static_cast<size_t>(t)] < 0) return;
  const int32_t y = new_f32_output(t);
  q.ops.push_back(GraphOp{
      OpType::kDequantize, ft(t).name + "/dequantize", {s8_of[static_cast<size_t>(t)]}, {y}, {}});
}

Status Quantizer::emit_weighted(size_t i, LayerQuantInfo* info) {
  const GraphOp& op = f.ops[i];
  const bool fc = op.type == OpType::kFullyConnected;
  const int32_t x = get_s8(op.inputs[0]);
  const GraphTensor& xq = q.tensors[static_cast<size_t>(x)];
  const GraphTensor& wt = ft(op.inputs[1]);
  const std::vector<float> w = as_floats(wt);
  const std::vector<float> b = as_floats(ft(op.inputs[2]));
  const int32_t cout = wt.dims[0];
  const int32_t cin = wt.dims.back();
  const size_t per = w.size() / static_cast<size_t>(cout);
  const bool per_channel = xq.quant.scale.size() > 1;
  const int32_t act = attr_at(op, fc ? attr::kFcActivation : attr::kActivation);
  double alpha = 1.0;
  if (act == static_cast<int32_t>(Activation::kLeakyRelu)) {
    const int32_t bits = attr_at(op, fc ? attr::kFcAlphaBits : attr::kAlphaBits);
    float a;
    std::memcpy(&a, &bits, sizeof a);
    alpha = a;
  }
  const double s_out = producer_scale[i];
  std::vector<int8_t> wq(w.size());
  std::vector<float> ws(static_cast<size_t>(cout));
  std::vector<int32_t> bq(static_cast<size_t>(cout)), rq;
  info->has_weights = true;
  info->weight_min = HUGE_VAL, info->weight_max = -HUGE_VAL;
  info->weight_scale_min = HUGE_VAL, info->weight_scale_max = -HUGE_VAL;
  const auto s_in_of = [&](size_t k) {
    return static_cast<double>(xq.quant.scale[per_channel ? k % static_cast<size_t>(cin) : 0]);
  };
  for (int32_t oc = 0; oc < cout; ++oc) {
    const size_t base = static_cast<size_t>(oc) * per;
    // Per-channel input: fold s_in[c] into the weights (w' = w s_in[c]); the accumulator then
    // has scale s_w' alone. Per tensor: the usual s_in * s_w.
    double amax = 0.0;
    for (size_t k = 0; k < per; ++k) {
      const double v = w[base + k];
      info->weight_min = std::min(info->weight_min, v);
      info->weight_max = std::max(info->weight_max, v);
      amax = std::max(amax, std::fabs(per_channel ? v * s_in_of(k) : v));
    }
    const double s_in = per_channel ? 1.0 : static_cast<double>(xq.quant.scale[0]);
    const double bias_abs = std::fabs(static_cast<double>(b[static_cast<size_t>(oc)]));
    // The bias must fit in int32 with headroom (|b / (s_in s_w)| <= 2^30).
    double sw = std::max(amax / 127.0, bias_abs / (s_in * 1073741824.0));
    if (sw > amax / 127.0) ++info->clamped_bias;
    if (!(sw > 0.0)) sw = 1.0;  // all-zero channel: any scale
    const float swf = static_cast<float>(sw);
    ws[static_cast<size_t>(oc)] = swf;
    const double s_acc = s_in * static_cast<double>(swf);
    for (size_t k = 0; k < per; ++k) {
      const double v = per_channel ? static_cast<double>(w[base + k]) * s_in_of(k)
                                   : static_cast<double>(w[base + k]);
      const long r = std::lround(v / static_cast<double>(swf));
      wq[base + k] = static_cast<int8_t>(std::min(127L, std::max(-127L, r)));
    }
    const double bqv = std::nearbyint(static_cast<double>(b[static_cast<size_t>(oc)]) / s_acc);
    bq[static_cast<size_t>(oc)] = static_cast<int32_t>(std::lround(bqv));
    RequantChannel ch{};
    if (requant_channel(s_acc / s_out, alpha, &ch) != Status::kOk) {
      return fail(error, "layer '" + op.name + "' channel " + std::to_string(oc) +
                             ": requantization multiplier " + std::to_string(s_acc / s_out) +
                             " not representable");
    }
    if (ch.mult_pos == 0) ++info->dead_channels;
    rq.insert(rq.end(), {ch.mult_pos, ch.shift_pos, ch.mult_neg, ch.shift_neg});
    info->weight_scale_min = std::min(info->weight_scale_min, static_cast<double>(swf));
    info->weight_scale_max = std::max(info->weight_scale_max, static_cast<double>(swf));
  }
  GraphTensor wn;
  wn.name = wt.name;
  wn.dtype = DType::kS8;
  wn.dims = wt.dims;
  wn.constant = true;
  wn.bytes = to_bytes(wq);
  wn.quant.scale = ws;
  wn.quant.zero_point.assign(ws.size(), 0);
  wn.quant.axis = 0;
  const int32_t wid = q.add_tensor(wn);
  GraphTensor bn;
  bn.name = ft(op.inputs[2]).name;
  bn.dtype = DType::kS32;
  bn.dims = {cout};
  bn.constant = true;
  bn.bytes = to_bytes(bq);
  const int32_t bid = q.add_tensor(bn);
  GraphTensor rn;
  rn.name = op.name + "/requant";
  rn.dtype = DType::kS32;
  rn.dims = {cout, 4};
  rn.constant = true;
  rn.bytes = to_bytes(rq);
  const int32_t rid = q.add_tensor(rn);
  const int32_t y = new_s8_output(op.outputs[0]);
  q.ops.push_back(GraphOp{op.type, op.name, {x, wid, bid, rid}, {y}, op.attrs});
  return Status::kOk;
}

Status Quantizer::emit(size_t i) {
  const GraphOp& op = f.ops[i];
  const int32_t y = op.outputs[0];
  LayerQuantInfo info;
  info.op_name = op.name;
  info.type = op.type;
  info.float_tensor = ft(y).name;
  info.kept_float = !qop[i];
  if (const TensorStats* st = cal.find(ft(y).name)) {
    info.observed_min = st->min;
    info.observed_max = st->max;
  }
  info.range_lo = range_lo[static_cast<size_t>(y)];
  info.range_hi = range_hi[static_cast<size_t>(y)];
  if (!qop[i]) {
    std::vector<int32_t> ins;
    for (int32_t x : op.inputs) ins.push_back(ft(x).constant ? copy_constant(x) : get_f32(x));
    std::vector<int32_t> outs;
    for (int32_t t : op.outputs) outs.push_back(new_f32_output(t));
    q.ops.push_back(GraphOp{op.type, op.name, ins, outs, op.attrs});
    if (op_has_weights(op.type)) {
      const std::vector<float> w = as_floats(ft(op.inputs[1]));
      info.has_weights = !w.empty();
      if (!w.empty()) {
        info.weight_min = *std::min_element(w.begin(), w.end());
        info.weight_max = *std::max_element(w.begin(), w.end());
      }
    }
    info.int8_tensor = ft(y).name;
    info.scale = scale[static_cast<size_t>(y)];  // what a quantized consumer would use
    info.zero_point = zp[static_cast<size_t>(y)];
    out->layers.push_back(info);
    return Status::kOk;
  }
  switch (op.type) {
    case OpType::kConv2d:
    case OpType::kTConv2d:
    case OpType::kFullyConnected:
      DEEPTAM_RETURN_IF_ERROR(emit_weighted(i, &info));
      break;
    case OpType::kAdd: {
      std::vector<int32_t> ins;
      std::vector<double> s;
      for (int32_t x : op.inputs) {
        ins.push_back(get_s8(x));
        s.push_back(static_cast<double>(q.tensors[static_cast<size_t>(ins.back())].quant.scale[0]));
      }
      std::vector<int32_t> table;
      if (add_rescale_table(s, producer_scale[i], &table) != Status::kOk) {
        return fail(error, "layer '" + op.name + "': add rescale multiplier not representable");
      }
      GraphTensor t;
      t.name = op.name + "/rescale";
      t.dtype = DType::kS32;
      t.dims = {static_cast<int32_t>(ins.size()) + 1, 2};
      t.constant = true;
      t.bytes = to_bytes(table);
      ins.push_back(q.add_tensor(t));
      const int32_t yq = new_s8_output(y);
      q.ops.push_back(GraphOp{op.type, op.name, ins, {yq}, op.attrs});
      break;
    }
    case OpType::kConcat:
    case OpType::kReshape:
    case OpType::kCrop:
    case OpType::kResizeNearest: {
      std::vector<int32_t> ins;
      for (int32_t x : op.inputs) ins.push_back(get_s8(x));
      const int32_t yq = new_s8_output(y);
      for (int32_t x : ins) {
        const QuantSpec& a = q.tensors[static_cast<size_t>(x)].quant;
        const QuantSpec& b = q.tensors[static_cast<size_t>(yq)].quant;
        if (a.scale != b.scale || a.zero_point != b.zero_point) {
          return fail(error, "layer '" + op.name + "': input '" +
                                 q.tensors[static_cast<size_t>(x)].name +
                                 "' cannot share the output's quantization (per-channel input?)");
        }
      }
      q.ops.push_back(GraphOp{op.type, op.name, ins, {yq}, op.attrs});
      break;
    }
    case OpType::kAbsTanh: {
      const int32_t x = get_s8(op.inputs[0]);
      const GraphTensor& xq = q.tensors[static_cast<size_t>(x)];
      const int32_t yq = new_s8_output(y);
      GraphTensor t;
      t.name = op.name + "/lut";
      t.dtype = DType::kS8;
      t.dims = {256};
      t.constant = true;
      t.bytes =
          to_bytes(abs_tanh_lut(static_cast<double>(xq.quant.scale[0]), xq.quant.zero_point[0],
                                producer_scale[i], zp[static_cast<size_t>(y)]));
      const int32_t lut = q.add_tensor(t);
      q.ops.push_back(GraphOp{op.type, op.name, {x, lut}, {yq}, op.attrs});
      break;
    }
    case OpType::kSoftmax:
    case OpType::kSoftArgmin: {
      const int32_t x = get_s8(op.inputs[0]);
      GraphTensor t;
      t.name = op.name + "/exp_table";
      t.dtype = DType::kS32;
      t.dims = {256};
      t.constant = true;
      t.bytes = to_bytes(
          softmax_exp_table(static_cast<double>(q.tensors[static_cast<size_t>(x)].quant.scale[0])));
      std::vector<int32_t> ins = {x};
      int32_t yq = -1;
      if (op.type == OpType::kSoftArgmin) {
        ins.push_back(copy_constant(op.inputs[1]));
        if (op.inputs.size() > 2) ins.push_back(get_f32(op.inputs[2]));
        yq = new_f32_output(y);
      } else {
        yq = new_s8_output(y);
      }
      ins.push_back(q.add_tensor(t));
      q.ops.push_back(GraphOp{op.type, op.name, ins, {yq}, op.attrs});
      break;
    }
    default:
      return fail(error, "layer '" + op.name + "': op " + op_type_name(op.type) +
                             " cannot be quantized (keep it float with --keep-float)");
  }
  const size_t yk = static_cast<size_t>(y);
  if (s8_of[yk] >= 0) {
    const GraphTensor& yt = q.tensors[static_cast<size_t>(s8_of[yk])];
    info.int8_tensor = yt.name;
    info.int8_output = true;
    info.scale = yt.quant.scale[0];
    info.zero_point = yt.quant.zero_point[0];
  } else {
    info.int8_tensor = ft(y).name;
  }
  out->layers.push_back(info);
  after_op(y);
  return Status::kOk;
}

Status Quantizer::run() {
  DEEPTAM_RETURN_IF_ERROR(decide());
  DEEPTAM_RETURN_IF_ERROR(ranges());
  s8_of.assign(f.tensors.size(), -1);
  f32_of.assign(f.tensors.size(), -1);
  for (int32_t in : f.inputs) {
    GraphTensor n;
    n.name = ft(in).name;
    n.dtype = DType::kF32;
    n.dims = ft(in).dims;
    f32_of[static_cast<size_t>(in)] = q.add_tensor(n);
    q.inputs.push_back(f32_of[static_cast<size_t>(in)]);
    InputQuantInfo ii;
    ii.name = n.name;
    ii.per_channel = per_channel_input[static_cast<size_t>(in)];
    ii.scale = in_scale[static_cast<size_t>(in)];
    ii.zero_point = in_zp[static_cast<size_t>(in)];
    out->inputs.push_back(ii);
  }
  for (size_t i = 0; i < f.ops.size(); ++i) DEEPTAM_RETURN_IF_ERROR(emit(i));
  for (int32_t t : f.outputs) q.outputs.push_back(get_f32(t));
  q.meta = f.meta;
  std::string keep;
  for (const std::string& k : o.keep_float) keep += (keep.empty() ? "" : ",") + k;
  std::string inputs;
  for (const InputQuantInfo& ii : out->inputs) {
    inputs +=
        (inputs.empty() ? "" : ",") + ii.name + (ii.per_channel ? ":per_channel" : ":per_tensor");
  }
  q.set_meta("quantization",
             "int8: weights symmetric per output channel, activations "
             "asymmetric per tensor");
  q.set_meta("quant_method", range_method_name(o.range.method));
  q.set_meta("quant_calibration_samples", std::to_string(cal.num_samples));
  q.set_meta("quant_keep_float", keep);
  q.set_meta("quant_inputs", inputs);
  q.set_meta("precision", keep.empty() ? "int8" : "int8+float32");  // not the float model's
  out->graph = std::move(q);
  out->method = o.range.method;
  return Status::kOk;
}

}  // namespace

const LayerQuantInfo* QuantizedModel::find(const std::string& op_name) const {
  for (const LayerQuantInfo& l : layers) {
    if (l.op_name == op_name) return &l;
  }
  return nullptr;
}

void activation_params(double lo, double hi, float* scale, int32_t* zero_point) {
  lo = std::min(lo, 0.0);
  hi = std::max(hi, 0.0);
  double s = (hi - lo) / 255.0;
  if (!(s > 0.0) || !std::isfinite(s)) s = 1.0 / 1048576.0;
  *scale = static_cast<float>(s);
  const double z = -128.0 - lo / static_cast<double>(*scale);
  *zero_point = static_cast<int32_t>(std::min(127.0, std::max(-128.0, std::nearbyint(z))));
}

Status add_rescale_table(const std::vector<double>& s, double s_out, std::vector<int32_t>* table) {
  table->clear();
  double smax = 0.0;
  for (double v : s) smax = std::max(smax, v);
  if (!(smax > 0.0) || !(s_out > 0.0)) return Status::kInvalidArgument;
  for (double v : s) {
    int32_t m = 0, sh = 0;
    DEEPTAM_RETURN_IF_ERROR(quantize_multiplier(v / (2.0 * smax), &m, &sh));
    if (sh > 0) return Status::kInvalidArgument;
    table->push_back(m);
    table->push_back(sh);
  }
  int32_t m = 0, sh = 0;
  DEEPTAM_RETURN_IF_ERROR(quantize_multiplier(2.0 * smax / (1048576.0 * s_out), &m, &sh));
  table->push_back(m);
  table->push_back(sh);
  return Status::kOk;
}

std::vector<int32_t> softmax_exp_table(double input_scale) {
  std::vector<int32_t> t(256);
  for (int d = 0; d < 256; ++d) {
    t[static_cast<size_t>(d)] =
        static_cast<int32_t>(std::floor(65536.0 * std::exp(-input_scale * d) + 0.5));
  }
  return t;
}

std::vector<int8_t> abs_tanh_lut(double s_in, int32_t zp_in, double s_out, int32_t zp_out) {
  std::vector<int8_t> lut(256);
  for (int q = -128; q < 128; ++q) {
    const double y = std::fabs(std::tanh(s_in * (q - zp_in)));
    long v = std::lround(y / s_out) + zp_out;
    v = v < -128 ? -128 : (v > 127 ? 127 : v);
    lut[static_cast<size_t>(q + 128)] = static_cast<int8_t>(v);
  }
  return lut;
}

Status quantize_model(const Graph& float_model, const Calibration& calibration,
                      const QuantizeOptions& options, QuantizedModel* out, std::string* error) {
  QuantizedModel r;
  Quantizer z{float_model, calibration, options, error, {}, {}, {}, {}, {}, {},
              {},          {},          {},      {},    {}, {}, {}, {}, &r};
  DEEPTAM_RETURN_IF_ERROR(z.run());
  *out = std::move(r);
  return Status::kOk;
}

}  // namespace quant
}  // namespace deeptam
