#include "quant/weight_sources.h"

#include <utility>

namespace deeptam {
namespace quant {
namespace {

template <typename T>
std::string shape_string(const std::vector<T>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + "]";
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool in_scope(const std::string& name, const std::string& arch) {
  const auto starts = [&name](const char* p) { return name.rfind(p, 0) == 0; };
  if (arch.size() == 9 && arch.rfind("tracking", 0) == 0) {
    const std::string l(1, arch[8]);
    return starts(("net_F" + l + "/").c_str()) || starts(("net_M" + l + "/").c_str());
  }
  const bool refine = starts("net_D_iter_D_refine/net_D_single_refine/");
  if (arch == "mapping_fb") return starts("net_D_fb/");
  if (arch == "mapping_refine") return refine;
  if (arch == "mapping_nb") return starts("net_D_iter_D_refine/") && !refine;
  return true;
}

}  // namespace

WeightSource npz_weight_source(const NpzFile* npz, UsedNames used) {
  return [npz, used](const std::string& name, const std::vector<int64_t>& shape,
                     std::vector<float>* values, std::string* error) {
    const NpyArray* a = npz->find(name);
    if (a == nullptr) {
      *error = "missing variable '" + name + "' (expected shape " + shape_string(shape) + ")";
      return Status::kInvalidArgument;
    }
    if (a->shape != shape) {
      *error = "variable '" + name + "': the network expects " + shape_string(shape) +
               ", the file has " + shape_string(a->shape);
      return Status::kInvalidArgument;
    }
    DEEPTAM_RETURN_IF_ERROR(npz->get_float(name, values, nullptr, error));
    used->insert(name);
    return Status::kOk;
  };
}

WeightSource checkpoint_weight_source(const TfCheckpoint* ckpt, UsedNames used) {
  return [ckpt, used](const std::string& name, const std::vector<int64_t>& shape,
                      std::vector<float>* values, std::string* error) {
    const TfTensorInfo* t = ckpt->find(name);
    if (t == nullptr) {
      *error = "missing variable '" + name + "' (expected shape " + shape_string(shape) + ")";
      return Status::kInvalidArgument;
    }
    if (t->shape != shape) {
      *error = "variable '" + name + "': the network expects " + shape_string(shape) +
               ", the checkpoint has " + shape_string(t->shape);
      return Status::kInvalidArgument;
    }
    std::vector<int64_t> got;
    DEEPTAM_RETURN_IF_ERROR(ckpt->read_float(name, values, &got, error));
    used->insert(name);
    return Status::kOk;
  };
}

bool is_training_state(const std::string& name) {
  static const char* const kTrainingState[] = {
      "/Adam", "/Adam_1", "/Momentum", "/RMSProp", "/RMSProp_1", "/ExponentialMovingAverage"};
  bool training =
      name == "global_step" || ends_with(name, "beta1_power") || ends_with(name, "beta2_power");
  for (const char* t : kTrainingState) training = training || ends_with(name, t);
  return training;
}

bool in_network_scope(const std::string& name, const std::string& arch) {
  return in_scope(name, arch);
}

std::vector<std::string> unknown_variables(const std::vector<std::string>& all,
                                           const std::set<std::string>& used,
                                           const std::string& arch) {
  std::vector<std::string> out;
  for (const std::string& name : all) {
    if (used.count(name) != 0 || !in_scope(name, arch)) continue;
    if (!is_training_state(name)) out.push_back(name);
  }
  return out;
}

}  // namespace quant
}  // namespace deeptam
