// The reference stage kernels, and the domain rule of kernel calls. The reference kernels of
// the ops are registered by their op files (lib/ops/<op>.cc).
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace {

constexpr KernelEntry kCostVolumeRow[] = {DEEPTAM_REF_ENTRY(cost_volume_row_reference)};

template <size_t N>
constexpr KernelList list_of(const KernelEntry (&entries)[N]) {
  return KernelList{entries, static_cast<int32_t>(N)};
}

}  // namespace

KernelList reference_stage_kernels(StageKernel stage) {
  switch (stage) {
    case StageKernel::kCostVolumeRow:
      return list_of(kCostVolumeRow);
    case StageKernel::kCount:
      break;
  }
  return KernelList{};
}

KernelDomain kernel_domain(const KernelCall& call) {
  if (call.num_inputs >= 1 && call.num_outputs >= 1 && call.inputs != nullptr &&
      call.outputs != nullptr && call.inputs[0].dtype == DType::kF32 &&
      call.outputs[0].dtype == DType::kF32) {
    return KernelDomain::kF32;
  }
  return KernelDomain::kS8;
}

}  // namespace deeptam
