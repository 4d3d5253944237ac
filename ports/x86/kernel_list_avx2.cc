// The AVX2 kernels of the default table (ports/cpu/kernel_table.cc), in preference order per
// (op, domain). Compiled with the AVX2 flags, but holds only data and one function that runs
// no AVX2 instruction (it is called on every CPU while the table is built).
#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/cost_volume_row.h"
#include "ports/cpu/port_kernels.h"

namespace deeptam {
namespace ports {
namespace avx2 {

bool conv2d_s8_cout4_avx2_supports(const KernelCall& call);
size_t conv2d_s8_cout4_avx2_workspace(const KernelCall& call);
Status conv2d_s8_cout4_avx2(const KernelCall& call);
size_t conv2d_s8_cout4_avx2_pack_bytes(const KernelCall& call);
Status conv2d_s8_cout4_avx2_pack(const KernelCall& call, void* packed);
bool conv2d_s8_avx2_supports(const KernelCall& call);
size_t conv2d_s8_avx2_workspace(const KernelCall& call);
Status conv2d_s8_avx2(const KernelCall& call);
size_t conv2d_s8_avx2_pack_bytes(const KernelCall& call);
Status conv2d_s8_avx2_pack(const KernelCall& call, void* packed);
bool tconv2d_s8_avx2_supports(const KernelCall& call);
size_t tconv2d_s8_avx2_workspace(const KernelCall& call);
Status tconv2d_s8_avx2(const KernelCall& call);
size_t tconv2d_s8_avx2_pack_bytes(const KernelCall& call);
Status tconv2d_s8_avx2_pack(const KernelCall& call, void* packed);
bool fc_s8_avx2_supports(const KernelCall& call);
size_t fc_s8_avx2_workspace(const KernelCall& call);
Status fc_s8_avx2(const KernelCall& call);
Status cost_volume_row_avx2(const KernelCall& call);
bool conv2d_f32_avx2_supports(const KernelCall& call);
size_t conv2d_f32_avx2_workspace(const KernelCall& call);
Status conv2d_f32_avx2(const KernelCall& call);
size_t conv2d_f32_avx2_pack_bytes(const KernelCall& call);
Status conv2d_f32_avx2_pack(const KernelCall& call, void* packed);
bool tconv2d_f32_avx2_supports(const KernelCall& call);
size_t tconv2d_f32_avx2_workspace(const KernelCall& call);
Status tconv2d_f32_avx2(const KernelCall& call);
size_t tconv2d_f32_avx2_pack_bytes(const KernelCall& call);
Status tconv2d_f32_avx2_pack(const KernelCall& call, void* packed);
bool quantize_s8_avx2_supports(const KernelCall& call);
size_t quantize_s8_avx2_workspace(const KernelCall& call);
Status quantize_s8_avx2(const KernelCall& call);

namespace {

constexpr KernelEntry kConv2dS8[] = {
    // 1-4 output channels first: the reduction along the lanes (conv_s8_cout4_x86.h).
    {"conv2d_s8_cout4_avx2", Isa::kAvx2, conv2d_s8_cout4_avx2_supports,
     conv2d_s8_cout4_avx2_workspace, conv2d_s8_cout4_avx2, conv2d_s8_cout4_avx2_pack_bytes,
     conv2d_s8_cout4_avx2_pack, output_row_tiles},
    {"conv2d_s8_avx2", Isa::kAvx2, conv2d_s8_avx2_supports, conv2d_s8_avx2_workspace,
     conv2d_s8_avx2, conv2d_s8_avx2_pack_bytes, conv2d_s8_avx2_pack, output_row_tiles},
};
constexpr KernelEntry kTConv2dS8[] = {
    {"tconv2d_s8_avx2", Isa::kAvx2, tconv2d_s8_avx2_supports, tconv2d_s8_avx2_workspace,
     tconv2d_s8_avx2, tconv2d_s8_avx2_pack_bytes, tconv2d_s8_avx2_pack, output_row_tiles},
};
constexpr KernelEntry kFcS8[] = {
    {"fc_s8_avx2", Isa::kAvx2, fc_s8_avx2_supports, fc_s8_avx2_workspace, fc_s8_avx2, nullptr,
     nullptr, output_channel_tiles},
};
constexpr KernelEntry kConv2dF32[] = {
    {"conv2d_f32_avx2", Isa::kAvx2, conv2d_f32_avx2_supports, conv2d_f32_avx2_workspace,
     conv2d_f32_avx2, conv2d_f32_avx2_pack_bytes, conv2d_f32_avx2_pack, output_row_tiles},
};
constexpr KernelEntry kTConv2dF32[] = {
    {"tconv2d_f32_avx2", Isa::kAvx2, tconv2d_f32_avx2_supports, tconv2d_f32_avx2_workspace,
     tconv2d_f32_avx2, tconv2d_f32_avx2_pack_bytes, tconv2d_f32_avx2_pack, output_row_tiles},
};
constexpr KernelEntry kQuantizeS8[] = {
    {"quantize_s8_avx2", Isa::kAvx2, quantize_s8_avx2_supports, quantize_s8_avx2_workspace,
     quantize_s8_avx2, nullptr, nullptr, output_row_tiles},
};

constexpr KernelEntry kCostVolumeRow[] = {
    {"cost_volume_row_avx2", Isa::kAvx2, cost_volume_row_supports, cost_volume_row_workspace,
     cost_volume_row_avx2},
};

template <size_t N>
KernelList list_of(const KernelEntry (&e)[N]) {
  return KernelList{e, static_cast<int32_t>(N)};
}

}  // namespace
}  // namespace avx2

KernelList avx2_kernels(OpType op, KernelDomain domain) {
  if (domain == KernelDomain::kF32) {
    switch (op) {
      case OpType::kConv2d:
        return avx2::list_of(avx2::kConv2dF32);
      case OpType::kTConv2d:
        return avx2::list_of(avx2::kTConv2dF32);
      default:
        return KernelList{};
    }
  }
  switch (op) {
    case OpType::kConv2d:
      return avx2::list_of(avx2::kConv2dS8);
    case OpType::kTConv2d:
      return avx2::list_of(avx2::kTConv2dS8);
    case OpType::kFullyConnected:
      return avx2::list_of(avx2::kFcS8);
    case OpType::kQuantize:
      return avx2::list_of(avx2::kQuantizeS8);
    default:
      return KernelList{};
  }
}

KernelList avx2_stage_kernels(StageKernel stage) {
  return stage == StageKernel::kCostVolumeRow ? avx2::list_of(avx2::kCostVolumeRow) : KernelList{};
}

}  // namespace ports
}  // namespace deeptam
