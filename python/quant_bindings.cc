// Python bindings of quant/ (module deeptam_py.quant): the C++ quantizer and int8 executor on a
// network built from .npz weights, so that train/fakequant.py can be checked bit for bit
// against the int8 arithmetic that ships (train/tests/test_fakequant.py).
//
//   deeptam_py.quant.int8_trace(npz, arch, width, labels, res_w, res_h, inputs, method="minmax")
//
// builds the float32 graph of `arch` from the .npz (TF names and layouts), calibrates it on the
// one sample `inputs` ({graph input name: float32 NHWC array}), quantizes it and runs the int8
// model with every activation observed. Returns {"layers": [...], "tensors": {...}}:
//   layers:  every conv2d / tconv2d / fully_connected op of the int8 model: name, type, input,
//            output (tensor names), attrs (the op's int32 attribute words), weights (s8, the
//            model's layout: OHWI, or [Nout, Nin]), weight_scale (f32 per output channel),
//            bias (s32), requant (s32 [Cout, 4]), float_weights / float_bias (f32, the float
//            model's), activation ("none" | "relu" | "leaky_relu"), alpha.
//   tensors: every s8 / u8 tensor the int8 model computes: codes (int8 / uint8, the model's
//            shape, NHWC), scale (f32 [count]), zero_point (int32 [count]).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "deeptam/ops.h"
#include "python/bindings.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/npz_reader.h"
#include "quant/quantize.h"
#include "quant/weight_sources.h"

namespace py = pybind11;

namespace deeptam {
namespace python {
namespace {

using FArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

template <typename T>
py::array_t<T> array_of(const std::vector<uint8_t>& bytes, const std::vector<int32_t>& dims) {
  std::vector<py::ssize_t> shape(dims.begin(), dims.end());
  py::array_t<T> a(shape);
  std::memcpy(a.mutable_data(), bytes.data(), bytes.size());
  return a;
}

template <typename T>
py::array_t<T> vec_array(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(T));
  return a;
}

void check(Status s, const std::string& what, const std::string& error) {
  if (s != Status::kOk) throw std::invalid_argument(what + ": " + error);
}

py::dict int8_trace(const std::string& npz_path, const std::string& arch, double width, int labels,
                    int res_w, int res_h, const py::dict& inputs, const std::string& method) {
  std::string error;
  quant::NpzFile npz;
  check(quant::read_npz(npz_path, &npz, &error), npz_path, error);
  quant::NetConfig cfg;
  cfg.arch = arch;
  cfg.width = width;
  cfg.labels = labels;
  cfg.width_px = res_w;
  cfg.height_px = res_h;
  quant::DtqWriter w;
  check(quant::build_network(
            cfg, quant::npz_weight_source(&npz, std::make_shared<std::set<std::string>>()), &w,
            &error),
        arch, error);
  std::vector<uint8_t> bytes;
  check(w.serialize(&bytes, &error), arch, error);
  quant::Graph g;
  check(quant::graph_from_bytes(bytes, &g, &error), arch, error);
  quant::CalibSample sample;
  for (auto item : inputs) {
    const FArray a = py::cast<FArray>(item.second);
    sample.inputs[py::cast<std::string>(item.first)].assign(a.data(), a.data() + a.size());
  }
  quant::QuantizeOptions o;
  if (!quant::parse_range_method(method, &o.range.method))
    throw std::invalid_argument("method " + method);
  quant::Calibration cal;
  quant::QuantizedModel q;
  check(quant::calibrate(g, {sample}, o.range, &cal, &error), "calibrate", error);
  check(quant::quantize_model(g, cal, o, &q, &error), "quantize", error);

  // Run the int8 model with every activation observed; outputs come back dequantized and are
  // turned back into codes (checked to be exact).
  const quant::Graph all = quant::with_all_activations_as_outputs(q.graph);
  quant::GraphRunner runner;
  check(runner.load(all, &error), "load", error);
  std::vector<const void*> ptrs;
  for (int32_t id : all.inputs) {
    const std::string& name = all.tensors[static_cast<size_t>(id)].name;
    const auto it = sample.inputs.find(name);
    if (it == sample.inputs.end()) throw std::invalid_argument("missing input " + name);
    ptrs.push_back(it->second.data());
  }
  std::vector<std::vector<float>> outs;
  check(runner.run(ptrs, &outs, &error), "run", error);
  py::dict tensors;
  for (size_t i = 0; i < all.outputs.size(); ++i) {
    const quant::GraphTensor& t = all.tensors[static_cast<size_t>(all.outputs[i])];
    if (t.dtype != DType::kS8 && t.dtype != DType::kU8) continue;
    const size_t count = t.quant.scale.size();
    const size_t C = static_cast<size_t>(t.channels());
    std::vector<uint8_t> codes(outs[i].size());
    for (size_t k = 0; k < outs[i].size(); ++k) {
      const size_t c = count > 1 ? k % C : 0;
      const float s = t.quant.scale[c];
      const int32_t zp = t.quant.zero_point[c];
      const long qv = std::lround(static_cast<double>(outs[i][k]) / static_cast<double>(s)) + zp;
      if (s * static_cast<float>(qv - zp) != outs[i][k]) {
        throw std::runtime_error(t.name + ": dequantized output is not on the code grid");
      }
      if (t.dtype == DType::kS8) {
        const int8_t v = static_cast<int8_t>(qv);
        std::memcpy(&codes[k], &v, 1);
      } else {
        codes[k] = static_cast<uint8_t>(qv);
      }
    }
    py::dict d;
    if (t.dtype == DType::kS8)
      d["codes"] = array_of<int8_t>(codes, t.dims);
    else
      d["codes"] = array_of<uint8_t>(codes, t.dims);
    d["scale"] = vec_array(t.quant.scale);
    d["zero_point"] = vec_array(t.quant.zero_point);
    tensors[py::str(t.name)] = d;
  }
  py::list layers;
  for (const quant::GraphOp& op : q.graph.ops) {
    if (op.type != OpType::kConv2d && op.type != OpType::kTConv2d &&
        op.type != OpType::kFullyConnected) {
      continue;
    }
    const quant::GraphTensor& wt = q.graph.tensors[static_cast<size_t>(op.inputs[1])];
    if (wt.dtype != DType::kS8) continue;  // kept float
    const quant::GraphTensor& bt = q.graph.tensors[static_cast<size_t>(op.inputs[2])];
    const quant::GraphTensor& rt = q.graph.tensors[static_cast<size_t>(op.inputs[3])];
    const int32_t fop = g.find_op(op.name);
    if (fop < 0) throw std::runtime_error(op.name + ": not in the float model");
    const quant::GraphOp& f = g.ops[static_cast<size_t>(fop)];
    const quant::GraphTensor& fw = g.tensors[static_cast<size_t>(f.inputs[1])];
    const quant::GraphTensor& fb = g.tensors[static_cast<size_t>(f.inputs[2])];
    const bool fc = op.type == OpType::kFullyConnected;
    std::vector<int32_t> attrs = op.attrs;
    attrs.resize(kMaxOpAttrs, 0);
    const int32_t act = attrs[static_cast<size_t>(fc ? attr::kFcActivation : attr::kActivation)];
    float alpha = 1.0f;
    if (act == static_cast<int32_t>(Activation::kLeakyRelu)) {
      std::memcpy(&alpha, &attrs[static_cast<size_t>(fc ? attr::kFcAlphaBits : attr::kAlphaBits)],
                  4);
    }
    py::dict d;
    d["name"] = op.name;
    d["type"] = op_type_name(op.type);
    d["input"] = q.graph.tensors[static_cast<size_t>(op.inputs[0])].name;
    d["output"] = q.graph.tensors[static_cast<size_t>(op.outputs[0])].name;
    d["attrs"] = attrs;
    d["weights"] = array_of<int8_t>(wt.bytes, wt.dims);
    d["weight_scale"] = vec_array(wt.quant.scale);
    d["bias"] = array_of<int32_t>(bt.bytes, bt.dims);
    d["requant"] = array_of<int32_t>(rt.bytes, rt.dims);
    d["float_weights"] = array_of<float>(fw.bytes, fw.dims);
    d["float_bias"] = array_of<float>(fb.bytes, fb.dims);
    d["activation"] = act == static_cast<int32_t>(Activation::kLeakyRelu) ? "leaky_relu"
                      : act == static_cast<int32_t>(Activation::kRelu)    ? "relu"
                                                                          : "none";
    d["alpha"] = alpha;
    layers.append(d);
  }
  py::dict r;
  r["layers"] = layers;
  r["tensors"] = tensors;
  return r;
}

}  // namespace

void register_quant(py::module_& m) {
  py::module_ q = m.def_submodule("quant", "quant/: the int8 quantizer and executor");
  q.def("int8_trace", &int8_trace, py::arg("npz"), py::arg("arch"), py::arg("width"),
        py::arg("labels"), py::arg("res_w"), py::arg("res_h"), py::arg("inputs"),
        py::arg("method") = "minmax",
        "Quantize ARCH built from NPZ on one sample and return every weighted layer's int8 "
        "tables and every int8 activation (see python/quant_bindings.cc)");
}

}  // namespace python
}  // namespace deeptam
