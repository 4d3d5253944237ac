// deeptam exec MODEL.dtq --inputs IN.npz --out OUT.npz [--layout nhwc|nchw]: runs any .dtq once on
// the arrays of IN.npz named after its graph inputs and writes every graph output to OUT.npz
// (float32, named after the output tensors), so a conversion can be held against the outputs of
// another framework. --layout nchw takes and gives rank-4 arrays as [N,C,H,W] (the original
// TensorFlow graphs' channels-first layout); the .dtq graphs are NHWC.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "quant/calibrate.h"
#include "quant/npz_reader.h"

namespace deeptam {
namespace cli {
namespace {

struct ExecOptions {
  std::string model;
  std::string inputs;
  std::string out;
  std::string layout = "nhwc";
};

std::string shape_string(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + "]";
}

std::string name_list(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

// The graph tensor's dims as the user gives them: NHWC as stored, or NCHW for rank 4.
std::vector<int64_t> user_dims(const quant::GraphTensor& t, bool nchw) {
  std::vector<int64_t> d(t.dims.begin(), t.dims.end());
  if (nchw && d.size() == 4) d = {d[0], d[3], d[1], d[2]};
  return d;
}

// [N,H,W,C] <-> [N,C,H,W] (to_nchw false: NCHW in, NHWC out).
std::vector<float> transpose4(const std::vector<float>& v, const std::vector<int32_t>& nhwc,
                              bool to_nchw) {
  const int64_t n = nhwc[0], h = nhwc[1], w = nhwc[2], c = nhwc[3];
  std::vector<float> out(v.size());
  for (int64_t b = 0; b < n; ++b)
    for (int64_t k = 0; k < c; ++k)
      for (int64_t y = 0; y < h; ++y)
        for (int64_t x = 0; x < w; ++x) {
          const size_t i_nhwc = static_cast<size_t>(((b * h + y) * w + x) * c + k);
          const size_t i_nchw = static_cast<size_t>(((b * c + k) * h + y) * w + x);
          if (to_nchw) {
            out[i_nchw] = v[i_nhwc];
          } else {
            out[i_nhwc] = v[i_nchw];
          }
        }
  return out;
}

// Every failure is kInvalidArgument (the model or the inputs do not fit), printed here; a
// --layout other than nhwc / nchw is refused by the command before.
Status run_exec(const ExecOptions& o) {
  const char* cmd = "deeptam exec";
  const bool nchw = o.layout == "nchw";
  quant::Graph g;
  std::string error;
  if (quant::graph_from_file(o.model, &g, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s: %s\n", cmd, o.model.c_str(), error.c_str());
    return Status::kInvalidArgument;
  }
  quant::NpzFile in;
  if (quant::read_npz(o.inputs, &in, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s\n", cmd, error.c_str());
    return Status::kInvalidArgument;
  }
  std::vector<std::string> input_names;
  for (int32_t t : g.inputs) input_names.push_back(g.tensors[static_cast<size_t>(t)].name);
  // Every array must be an input and every input must be given: nothing is silently ignored.
  for (const std::string& name : in.names) {
    bool known = false;
    for (const std::string& n : input_names) known = known || n == name;
    if (!known) {
      std::fprintf(stderr, "%s: %s holds '%s', which is not an input of %s (its inputs: %s)\n", cmd,
                   o.inputs.c_str(), name.c_str(), o.model.c_str(), name_list(input_names).c_str());
      return Status::kInvalidArgument;
    }
  }
  std::vector<std::vector<uint8_t>> buffers;
  for (int32_t t : g.inputs) {
    const quant::GraphTensor& gt = g.tensors[static_cast<size_t>(t)];
    const std::vector<int64_t> want = user_dims(gt, nchw);
    if (in.find(gt.name) == nullptr) {
      std::fprintf(stderr, "%s: input '%s' %s (%s) is missing from %s\n", cmd, gt.name.c_str(),
                   shape_string(want).c_str(),
                   nchw && want.size() == 4 ? "NCHW" : "as the graph has it", o.inputs.c_str());
      return Status::kInvalidArgument;
    }
    std::vector<float> v;
    std::vector<int64_t> shape;
    if (in.get_float(gt.name, &v, &shape, &error) != Status::kOk) {
      std::fprintf(stderr, "%s: %s: %s\n", cmd, o.inputs.c_str(), error.c_str());
      return Status::kInvalidArgument;
    }
    if (shape != want) {
      std::fprintf(stderr, "%s: input '%s' has shape %s in %s; %s expects %s (%s layout)\n", cmd,
                   gt.name.c_str(), shape_string(shape).c_str(), o.inputs.c_str(), o.model.c_str(),
                   shape_string(want).c_str(), o.layout.c_str());
      return Status::kInvalidArgument;
    }
    for (float x : v) {
      if (!std::isfinite(x)) {
        std::fprintf(stderr, "%s: input '%s' holds a non-finite value\n", cmd, gt.name.c_str());
        return Status::kInvalidArgument;
      }
    }
    if (nchw && gt.dims.size() == 4) v = transpose4(v, gt.dims, false);
    std::vector<uint8_t> bytes;
    if (gt.dtype == DType::kF32) {
      bytes.resize(v.size() * sizeof(float));
      std::memcpy(bytes.data(), v.data(), bytes.size());
    } else if (gt.dtype == DType::kS8 &&
               (gt.quant.scale.size() == 1 ||
                gt.quant.scale.size() == static_cast<size_t>(gt.channels()))) {
      // An s8 graph input (the mapper's fixed-point cost volume): quantized with its parameters,
      // per tensor or per channel (the last, NHWC axis).
      const size_t per = gt.quant.scale.size();
      for (size_t i = 0; i < v.size(); ++i) {
        const size_t c = per == 1 ? 0 : i % per;
        const double q =
            std::nearbyint(static_cast<double>(v[i]) / static_cast<double>(gt.quant.scale[c])) +
            gt.quant.zero_point[c];
        bytes.push_back(
            static_cast<uint8_t>(static_cast<int8_t>(std::max(-128.0, std::min(127.0, q)))));
      }
    } else {
      std::fprintf(stderr, "%s: input '%s' has dtype %s, which exec cannot feed\n", cmd,
                   gt.name.c_str(), dtype_name(gt.dtype));
      return Status::kInvalidArgument;
    }
    buffers.push_back(std::move(bytes));
  }
  quant::GraphRunner runner;
  if (runner.load(g, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s: %s\n", cmd, o.model.c_str(), error.c_str());
    return Status::kInvalidArgument;
  }
  std::vector<const void*> ptrs;
  for (const auto& b : buffers) ptrs.push_back(b.data());
  std::vector<std::vector<float>> outputs;
  if (runner.run(ptrs, &outputs, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s: %s\n", cmd, o.model.c_str(), error.c_str());
    return Status::kInvalidArgument;
  }
  quant::NpzFile out;
  for (size_t i = 0; i < g.outputs.size(); ++i) {
    const quant::GraphTensor& gt = g.tensors[static_cast<size_t>(g.outputs[i])];
    std::vector<float>& v = outputs[i];
    if (nchw && gt.dims.size() == 4) v = transpose4(v, gt.dims, true);
    out.add_float(gt.name, user_dims(gt, nchw), v);
  }
  if (quant::write_npz(o.out, out, &error) != Status::kOk) {
    std::fprintf(stderr, "%s: %s\n", cmd, error.c_str());
    return Status::kInvalidArgument;
  }
  for (size_t i = 0; i < g.outputs.size(); ++i) {
    const quant::GraphTensor& gt = g.tensors[static_cast<size_t>(g.outputs[i])];
    std::printf("%s %s\n", gt.name.c_str(), shape_string(user_dims(gt, nchw)).c_str());
  }
  std::printf("%zu output(s) written to %s\n", g.outputs.size(), o.out.c_str());
  return Status::kOk;
}

}  // namespace

void add_exec_command(CLI::App& app) {
  auto o = std::make_shared<ExecOptions>();
  CLI::App* cmd = app.add_subcommand(
      "exec", "Run any .dtq once on named input arrays (.npz) and write every graph output (.npz)");
  cmd->add_option("model", o->model, "the .dtq model (float32 or int8)")->required();
  cmd->add_option(
         "--inputs", o->inputs,
         "an .npz with one float array per graph input, named as the input (deeptam info lists them)")
      ->required();
  cmd->add_option("--out", o->out,
                  "the .npz to write: every graph output, float32 (int8 dequantized)")
      ->required();
  cmd->add_option(
         "--layout", o->layout,
         "nhwc: arrays as the .dtq graph has them; nchw: rank-4 arrays as [N,C,H,W], like the "
         "original TensorFlow graphs")
      ->capture_default_str();
  cmd->callback([o]() {
    if (o->layout != "nhwc" && o->layout != "nchw") {
      std::fprintf(stderr, "deeptam exec: --layout must be nhwc or nchw, not '%s'\n",
                   o->layout.c_str());
      throw CLI::RuntimeError(2);
    }
    if (run_exec(*o) != Status::kOk) throw CLI::RuntimeError(1);
  });
}

}  // namespace cli
}  // namespace deeptam
