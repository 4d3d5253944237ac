// The AVX-512 VNNI kernels of the default table (ports/cpu/kernel_table.cc), in preference order
// per (op, domain). Compiled with the AVX-512 VNNI flags, but holds only data and one function
// that runs no AVX-512 instruction (it is called on every CPU while the table is built).
#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace ports {
namespace avx512vnni {

bool conv2d_s8_cout4_avx512vnni_supports(const KernelCall& call);
size_t conv2d_s8_cout4_avx512vnni_workspace(const KernelCall& call);
Status conv2d_s8_cout4_avx512vnni(const KernelCall& call);
size_t conv2d_s8_cout4_avx512vnni_pack_bytes(const KernelCall& call);
Status conv2d_s8_cout4_avx512vnni_pack(const KernelCall& call, void* packed);
bool conv2d_s8_6x64c4_avx512vnni_supports(const KernelCall& call);
size_t conv2d_s8_6x64c4_avx512vnni_workspace(const KernelCall& call);
Status conv2d_s8_6x64c4_avx512vnni(const KernelCall& call);
size_t conv2d_s8_6x64c4_avx512vnni_pack_bytes(const KernelCall& call);
Status conv2d_s8_6x64c4_avx512vnni_pack(const KernelCall& call, void* packed);
bool tconv2d_s8_avx512vnni_supports(const KernelCall& call);
size_t tconv2d_s8_avx512vnni_workspace(const KernelCall& call);
Status tconv2d_s8_avx512vnni(const KernelCall& call);
size_t tconv2d_s8_avx512vnni_pack_bytes(const KernelCall& call);
Status tconv2d_s8_avx512vnni_pack(const KernelCall& call, void* packed);
Status cost_volume_row_avx512vnni(const KernelCall& call);
bool fc_s8_avx512vnni_supports(const KernelCall& call);
size_t fc_s8_avx512vnni_workspace(const KernelCall& call);
Status fc_s8_avx512vnni(const KernelCall& call);

namespace {

constexpr KernelEntry kConv2dS8[] = {
    // 1-4 output channels first: the reduction along the lanes (conv2d_s8_cout4_avx512vnni.cc).
    {"conv2d_s8_cout4_avx512vnni", Isa::kAvx512Vnni, conv2d_s8_cout4_avx512vnni_supports,
     conv2d_s8_cout4_avx512vnni_workspace, conv2d_s8_cout4_avx512vnni,
     conv2d_s8_cout4_avx512vnni_pack_bytes, conv2d_s8_cout4_avx512vnni_pack, output_row_tiles},
    {"conv2d_s8_6x64c4_avx512vnni", Isa::kAvx512Vnni, conv2d_s8_6x64c4_avx512vnni_supports,
     conv2d_s8_6x64c4_avx512vnni_workspace, conv2d_s8_6x64c4_avx512vnni,
     conv2d_s8_6x64c4_avx512vnni_pack_bytes, conv2d_s8_6x64c4_avx512vnni_pack, output_row_tiles},
};
constexpr KernelEntry kTConv2dS8[] = {
    {"tconv2d_s8_avx512vnni", Isa::kAvx512Vnni, tconv2d_s8_avx512vnni_supports,
     tconv2d_s8_avx512vnni_workspace, tconv2d_s8_avx512vnni, tconv2d_s8_avx512vnni_pack_bytes,
     tconv2d_s8_avx512vnni_pack, output_row_tiles},
};
constexpr KernelEntry kFcS8[] = {
    {"fc_s8_avx512vnni", Isa::kAvx512Vnni, fc_s8_avx512vnni_supports, fc_s8_avx512vnni_workspace,
     fc_s8_avx512vnni, nullptr, nullptr, output_channel_tiles},
};

constexpr KernelEntry kCostVolumeRow[] = {
    {"cost_volume_row_avx512vnni", Isa::kAvx512Vnni, cost_volume_row_supports,
     cost_volume_row_workspace, cost_volume_row_avx512vnni},
};

template <size_t N>
KernelList list_of(const KernelEntry (&e)[N]) {
  return KernelList{e, static_cast<int32_t>(N)};
}

}  // namespace
}  // namespace avx512vnni

KernelList avx512vnni_kernels(OpType op, KernelDomain domain) {
  if (domain != KernelDomain::kS8) return KernelList{};
  switch (op) {
    case OpType::kConv2d:
      return avx512vnni::list_of(avx512vnni::kConv2dS8);
    case OpType::kTConv2d:
      return avx512vnni::list_of(avx512vnni::kTConv2dS8);
    case OpType::kFullyConnected:
      return avx512vnni::list_of(avx512vnni::kFcS8);
    default:
      return KernelList{};
  }
}

KernelList avx512vnni_stage_kernels(StageKernel stage) {
  return stage == StageKernel::kCostVolumeRow ? avx512vnni::list_of(avx512vnni::kCostVolumeRow)
                                              : KernelList{};
}

}  // namespace ports
}  // namespace deeptam
