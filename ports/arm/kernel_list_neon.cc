// The plain NEON kernels of the default table (ports/cpu/kernel_table.cc calls this when
// DEEPTAM_HAVE_NEON). This object gets the NEON flags, so it only returns constant tables: no
// vector code may run here before the HWCAP check (the armv7 baseline has no NEON).
#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "lib/kernels/params/cost_volume_row.h"
#include "ports/arm/kernel_list_arm.h"
#include "ports/cpu/port_kernels.h"

namespace deeptam {
namespace ports {
namespace neon {

bool conv2d_s8_cout4_neon_supports(const KernelCall& call);
size_t conv2d_s8_cout4_neon_workspace(const KernelCall& call);
Status conv2d_s8_cout4_neon(const KernelCall& call);
size_t conv2d_s8_cout4_neon_pack_bytes(const KernelCall& call);
Status conv2d_s8_cout4_neon_pack(const KernelCall& call, void* packed);
bool conv2d_s8_neon_supports(const KernelCall& call);
size_t conv2d_s8_neon_workspace(const KernelCall& call);
Status conv2d_s8_neon(const KernelCall& call);
size_t conv2d_s8_neon_pack_bytes(const KernelCall& call);
Status conv2d_s8_neon_pack(const KernelCall& call, void* packed);
bool tconv2d_s8_neon_supports(const KernelCall& call);
size_t tconv2d_s8_neon_workspace(const KernelCall& call);
Status tconv2d_s8_neon(const KernelCall& call);
size_t tconv2d_s8_neon_pack_bytes(const KernelCall& call);
Status tconv2d_s8_neon_pack(const KernelCall& call, void* packed);
bool fc_s8_neon_supports(const KernelCall& call);
size_t fc_s8_neon_workspace(const KernelCall& call);
Status fc_s8_neon(const KernelCall& call);
#if defined(__aarch64__)
Status cost_volume_row_neon(const KernelCall& call);
bool quantize_s8_neon_supports(const KernelCall& call);
size_t quantize_s8_neon_workspace(const KernelCall& call);
Status quantize_s8_neon(const KernelCall& call);
#endif

}  // namespace neon

namespace {

constexpr KernelEntry kConv2dS8[] = {
    // 1-4 output channels first (ports/arm/conv2d_s8_cout4_neon.cc).
    {"conv2d_s8_cout4_neon", Isa::kNeon, neon::conv2d_s8_cout4_neon_supports,
     neon::conv2d_s8_cout4_neon_workspace, neon::conv2d_s8_cout4_neon,
     neon::conv2d_s8_cout4_neon_pack_bytes, neon::conv2d_s8_cout4_neon_pack, output_row_tiles},
    {"conv2d_s8_neon", Isa::kNeon, neon::conv2d_s8_neon_supports, neon::conv2d_s8_neon_workspace,
     neon::conv2d_s8_neon, neon::conv2d_s8_neon_pack_bytes, neon::conv2d_s8_neon_pack,
     output_row_tiles},
};
constexpr KernelEntry kTConv2dS8[] = {
    {"tconv2d_s8_neon", Isa::kNeon, neon::tconv2d_s8_neon_supports, neon::tconv2d_s8_neon_workspace,
     neon::tconv2d_s8_neon, neon::tconv2d_s8_neon_pack_bytes, neon::tconv2d_s8_neon_pack,
     output_row_tiles},
};
constexpr KernelEntry kFcS8[] = {
    {"fc_s8_neon", Isa::kNeon, neon::fc_s8_neon_supports, neon::fc_s8_neon_workspace,
     neon::fc_s8_neon, nullptr, nullptr, output_channel_tiles},
};
#if defined(__aarch64__)
// aarch64 only: the row needs vdivq_f32 / FRINTM, which armv7 NEON lacks (an armv7 build runs
// the reference row).
constexpr KernelEntry kCostVolumeRow[] = {
    {"cost_volume_row_neon", Isa::kNeon, cost_volume_row_supports, cost_volume_row_workspace,
     neon::cost_volume_row_neon},
};
constexpr KernelEntry kQuantizeS8[] = {
    {"quantize_s8_neon", Isa::kNeon, neon::quantize_s8_neon_supports,
     neon::quantize_s8_neon_workspace, neon::quantize_s8_neon, nullptr, nullptr, output_row_tiles},
};
#endif

}  // namespace

KernelList neon_kernels(OpType op, KernelDomain domain) {
#if defined(__aarch64__)
  if (op == OpType::kQuantize && domain == KernelDomain::kS8) return list_of(kQuantizeS8);
#endif
  return s8_kernel_list(op, domain, kConv2dS8, kTConv2dS8, kFcS8);
}

KernelList neon_stage_kernels(StageKernel stage) {
#if defined(__aarch64__)
  if (stage == StageKernel::kCostVolumeRow) return list_of(kCostVolumeRow);
#endif
  static_cast<void>(stage);
  return KernelList{};
}

}  // namespace ports
}  // namespace deeptam
