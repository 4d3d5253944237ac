// WeightSources over weight files: .npz exports of train (TF variable names and layouts)
// and original TensorFlow checkpoints. Both check every shape and record which variables were
// used, so a converter can list the file's unknown ones.
#ifndef DEEPTAM_QUANT_WEIGHT_SOURCES_H_
#define DEEPTAM_QUANT_WEIGHT_SOURCES_H_

#include <memory>
#include <set>
#include <string>
#include <vector>

#include "quant/deeptam_graphs.h"
#include "quant/npz_reader.h"
#include "quant/tf_checkpoint.h"

namespace deeptam {
namespace quant {

/// The variable names a source was asked for (shared with the WeightSource it came with).
using UsedNames = std::shared_ptr<std::set<std::string>>;

/// Weights from an .npz archive; `npz` must outlive the source. Errors name the variable:
/// "missing variable 'X'", "variable 'X': the network expects [3,1,14,24], the file has [..]".
WeightSource npz_weight_source(const NpzFile* npz, UsedNames used);

/// Weights from an opened TF checkpoint (float32 variables); `ckpt` must outlive the source.
WeightSource checkpoint_weight_source(const TfCheckpoint* ckpt, UsedNames used);

/// Training-only state of a snapshot: optimizer slots (.../Adam, .../Adam_1, .../Momentum,
/// .../RMSProp[_1], .../ExponentialMovingAverage), beta1_power, beta2_power, global_step.
bool is_training_state(const std::string& name);

/// Whether `name` lies in the TF scopes of `arch` (net_F1/ and net_M1/ for tracking1, ...).
bool in_network_scope(const std::string& name, const std::string& arch);

/// Names in `all` inside the TF scopes of `arch` (net_F1/ and net_M1/ for tracking1, net_D_fb/,
/// ...; a checkpoint may hold several networks) that the build did not use, leaving out
/// training-only state (optimizer slots .../Adam, .../Adam_1, .../Momentum, beta1_power,
/// beta2_power, global_step) and the golden fixtures' inputs/, outputs/, meta/ entries.
std::vector<std::string> unknown_variables(const std::vector<std::string>& all,
                                           const std::set<std::string>& used,
                                           const std::string& arch);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_WEIGHT_SOURCES_H_
