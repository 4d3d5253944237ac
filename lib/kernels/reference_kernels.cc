// The table of reference kernels: one entry per (op, domain) that has one.
#include "lib/kernels/reference_kernels.h"

#include "lib/kernels/params/common.h"

namespace deeptam {
namespace {

#define DEEPTAM_REF_ENTRY(name) \
  { #name, Isa::kReference, name##_supports, name##_workspace, name }
// A kernel that computes any tile of its output (deeptam/kernel_abi.h), split by `tiles`.
#define DEEPTAM_REF_TILED_ENTRY(name, tiles) \
  { #name, Isa::kReference, name##_supports, name##_workspace, name, nullptr, nullptr, tiles }

// clang-format off: one row per kernel reads better than wrapped initializers.
constexpr KernelEntry kConv2dS8[] = {DEEPTAM_REF_TILED_ENTRY(conv2d_s8_reference, output_row_tiles)};
constexpr KernelEntry kConv2dF32[] = {DEEPTAM_REF_TILED_ENTRY(conv2d_f32_reference, output_row_tiles)};
constexpr KernelEntry kTConv2dS8[] = {DEEPTAM_REF_TILED_ENTRY(tconv2d_s8_reference, output_row_tiles)};
constexpr KernelEntry kTConv2dF32[] = {DEEPTAM_REF_TILED_ENTRY(tconv2d_f32_reference, output_row_tiles)};
constexpr KernelEntry kFcS8[] = {DEEPTAM_REF_TILED_ENTRY(fc_s8_reference, output_channel_tiles)};
constexpr KernelEntry kFcF32[] = {DEEPTAM_REF_TILED_ENTRY(fc_f32_reference, output_channel_tiles)};
constexpr KernelEntry kAddS8[] = {DEEPTAM_REF_ENTRY(add_s8_reference)};
constexpr KernelEntry kAddF32[] = {DEEPTAM_REF_ENTRY(add_f32_reference)};
constexpr KernelEntry kConcatS8[] = {DEEPTAM_REF_ENTRY(concat_s8_reference)};
constexpr KernelEntry kConcatF32[] = {DEEPTAM_REF_ENTRY(concat_f32_reference)};
constexpr KernelEntry kCropS8[] = {DEEPTAM_REF_ENTRY(crop_s8_reference)};
constexpr KernelEntry kCropF32[] = {DEEPTAM_REF_ENTRY(crop_f32_reference)};
constexpr KernelEntry kResizeS8[] = {DEEPTAM_REF_ENTRY(resize_nearest_s8_reference)};
constexpr KernelEntry kResizeF32[] = {DEEPTAM_REF_ENTRY(resize_nearest_f32_reference)};
constexpr KernelEntry kAbsTanhS8[] = {DEEPTAM_REF_ENTRY(abs_tanh_s8_reference)};
constexpr KernelEntry kAbsTanhF32[] = {DEEPTAM_REF_ENTRY(abs_tanh_f32_reference)};
constexpr KernelEntry kSoftmaxS8[] = {DEEPTAM_REF_ENTRY(softmax_s8_reference)};
constexpr KernelEntry kSoftmaxF32[] = {DEEPTAM_REF_ENTRY(softmax_f32_reference)};
constexpr KernelEntry kSoftArgminS8[] = {DEEPTAM_REF_ENTRY(soft_argmin_s8_reference)};
constexpr KernelEntry kSoftArgminF32[] = {DEEPTAM_REF_ENTRY(soft_argmin_f32_reference)};
constexpr KernelEntry kQuantizeS8[] = {DEEPTAM_REF_ENTRY(quantize_s8_reference)};
constexpr KernelEntry kDequantizeS8[] = {DEEPTAM_REF_ENTRY(dequantize_s8_reference)};
constexpr KernelEntry kReshapeS8[] = {DEEPTAM_REF_ENTRY(reshape_s8_reference)};
constexpr KernelEntry kReshapeF32[] = {DEEPTAM_REF_ENTRY(reshape_f32_reference)};
constexpr KernelEntry kCostVolumeRow[] = {DEEPTAM_REF_ENTRY(cost_volume_row_reference)};
// clang-format on

#undef DEEPTAM_REF_ENTRY
#undef DEEPTAM_REF_TILED_ENTRY

template <size_t N>
constexpr KernelList list_of(const KernelEntry (&entries)[N]) {
  return KernelList{entries, static_cast<int32_t>(N)};
}

}  // namespace

KernelList reference_kernels(OpType op, KernelDomain domain) {
  const bool f32 = domain == KernelDomain::kF32;
  switch (op) {
    case OpType::kConv2d:
      return f32 ? list_of(kConv2dF32) : list_of(kConv2dS8);
    case OpType::kTConv2d:
      return f32 ? list_of(kTConv2dF32) : list_of(kTConv2dS8);
    case OpType::kFullyConnected:
      return f32 ? list_of(kFcF32) : list_of(kFcS8);
    case OpType::kAdd:
      return f32 ? list_of(kAddF32) : list_of(kAddS8);
    case OpType::kConcat:
      return f32 ? list_of(kConcatF32) : list_of(kConcatS8);
    case OpType::kCrop:
      return f32 ? list_of(kCropF32) : list_of(kCropS8);
    case OpType::kResizeNearest:
      return f32 ? list_of(kResizeF32) : list_of(kResizeS8);
    case OpType::kAbsTanh:
      return f32 ? list_of(kAbsTanhF32) : list_of(kAbsTanhS8);
    case OpType::kSoftmax:
      return f32 ? list_of(kSoftmaxF32) : list_of(kSoftmaxS8);
    case OpType::kSoftArgmin:
      return f32 ? list_of(kSoftArgminF32) : list_of(kSoftArgminS8);
    case OpType::kQuantize:
      return f32 ? KernelList{} : list_of(kQuantizeS8);
    case OpType::kDequantize:
      return f32 ? KernelList{} : list_of(kDequantizeS8);
    case OpType::kReshape:
      return f32 ? list_of(kReshapeF32) : list_of(kReshapeS8);
    case OpType::kInvalid:
    case OpType::kCount:
      break;
  }
  return KernelList{};
}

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
