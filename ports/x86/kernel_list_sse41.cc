// The SSE4.1 kernels of the default table (ports/cpu/kernel_table.cc), in preference order per
// (op, domain). Compiled with the SSE4.1 flags, but holds only data and one function that runs
// no SSE4.1 instruction (it is called on every CPU while the table is built).
#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/cost_volume_row.h"
#include "ports/cpu/port_kernels.h"

namespace deeptam {
namespace ports {
namespace sse41 {

bool conv2d_s8_cout4_sse41_supports(const KernelCall& call);
size_t conv2d_s8_cout4_sse41_workspace(const KernelCall& call);
Status conv2d_s8_cout4_sse41(const KernelCall& call);
size_t conv2d_s8_cout4_sse41_pack_bytes(const KernelCall& call);
Status conv2d_s8_cout4_sse41_pack(const KernelCall& call, void* packed);
bool conv2d_s8_sse41_supports(const KernelCall& call);
size_t conv2d_s8_sse41_workspace(const KernelCall& call);
Status conv2d_s8_sse41(const KernelCall& call);
size_t conv2d_s8_sse41_pack_bytes(const KernelCall& call);
Status conv2d_s8_sse41_pack(const KernelCall& call, void* packed);
bool tconv2d_s8_sse41_supports(const KernelCall& call);
size_t tconv2d_s8_sse41_workspace(const KernelCall& call);
Status tconv2d_s8_sse41(const KernelCall& call);
size_t tconv2d_s8_sse41_pack_bytes(const KernelCall& call);
Status tconv2d_s8_sse41_pack(const KernelCall& call, void* packed);
Status cost_volume_row_sse41(const KernelCall& call);

namespace {

constexpr KernelEntry kConv2dS8[] = {
    // 1-4 output channels first: the reduction along the lanes (conv_s8_cout4_x86.h).
    {"conv2d_s8_cout4_sse41", Isa::kSse41, conv2d_s8_cout4_sse41_supports,
     conv2d_s8_cout4_sse41_workspace, conv2d_s8_cout4_sse41, conv2d_s8_cout4_sse41_pack_bytes,
     conv2d_s8_cout4_sse41_pack, output_row_tiles},
    {"conv2d_s8_sse41", Isa::kSse41, conv2d_s8_sse41_supports, conv2d_s8_sse41_workspace,
     conv2d_s8_sse41, conv2d_s8_sse41_pack_bytes, conv2d_s8_sse41_pack, output_row_tiles},
};
constexpr KernelEntry kTConv2dS8[] = {
    {"tconv2d_s8_sse41", Isa::kSse41, tconv2d_s8_sse41_supports, tconv2d_s8_sse41_workspace,
     tconv2d_s8_sse41, tconv2d_s8_sse41_pack_bytes, tconv2d_s8_sse41_pack, output_row_tiles},
};

constexpr KernelEntry kCostVolumeRow[] = {
    {"cost_volume_row_sse41", Isa::kSse41, cost_volume_row_supports, cost_volume_row_workspace,
     cost_volume_row_sse41},
};

template <size_t N>
KernelList list_of(const KernelEntry (&e)[N]) {
  return KernelList{e, static_cast<int32_t>(N)};
}

}  // namespace
}  // namespace sse41

KernelList sse41_kernels(OpType op, KernelDomain domain) {
  if (domain != KernelDomain::kS8) return KernelList{};
  switch (op) {
    case OpType::kConv2d:
      return sse41::list_of(sse41::kConv2dS8);
    case OpType::kTConv2d:
      return sse41::list_of(sse41::kTConv2dS8);
    default:
      return KernelList{};
  }
}

KernelList sse41_stage_kernels(StageKernel stage) {
  return stage == StageKernel::kCostVolumeRow ? sse41::list_of(sse41::kCostVolumeRow)
                                              : KernelList{};
}

}  // namespace ports
}  // namespace deeptam
