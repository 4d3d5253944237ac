// The NEON dot-product (SDOT) kernels of the default table (ports/cpu/kernel_table.cc calls this
// when DEEPTAM_HAVE_NEON_DOT). This object gets -march=armv8.2-a+dotprod but runs on every
// aarch64 core, so it only returns constant tables (checked: baseline instructions only).
#include "deeptam/kernel_abi.h"
#include "lib/kernels/params/common.h"
#include "ports/arm/kernel_list_arm.h"
#include "ports/cpu/port_kernels.h"

namespace deeptam {
namespace ports {
namespace neon {

bool conv2d_s8_cout2_neon_supports(const KernelCall& call);
size_t conv2d_s8_cout4_neon_workspace(const KernelCall& call);
Status conv2d_s8_cout4_neon(const KernelCall& call);
size_t conv2d_s8_cout4_neon_pack_bytes(const KernelCall& call);
Status conv2d_s8_cout4_neon_pack(const KernelCall& call, void* packed);

}  // namespace neon

namespace neon_dot {

bool conv2d_s8_neon_dot_supports(const KernelCall& call);
size_t conv2d_s8_neon_dot_workspace(const KernelCall& call);
Status conv2d_s8_neon_dot(const KernelCall& call);
size_t conv2d_s8_neon_dot_pack_bytes(const KernelCall& call);
Status conv2d_s8_neon_dot_pack(const KernelCall& call, void* packed);
bool tconv2d_s8_neon_dot_supports(const KernelCall& call);
size_t tconv2d_s8_neon_dot_workspace(const KernelCall& call);
Status tconv2d_s8_neon_dot(const KernelCall& call);
size_t tconv2d_s8_neon_dot_pack_bytes(const KernelCall& call);
Status tconv2d_s8_neon_dot_pack(const KernelCall& call, void* packed);
bool fc_s8_neon_dot_supports(const KernelCall& call);
size_t fc_s8_neon_dot_workspace(const KernelCall& call);
Status fc_s8_neon_dot(const KernelCall& call);

}  // namespace neon_dot

namespace {

constexpr KernelEntry kConv2dS8[] = {
    // 1-2 output channels first: the plain NEON kernel (ports/arm/conv2d_s8_cout4_neon.cc) beats
    // the SDOT tile there, which fills 1-2 of its 16 lanes.
    {"conv2d_s8_cout2_neon", Isa::kNeon, neon::conv2d_s8_cout2_neon_supports,
     neon::conv2d_s8_cout4_neon_workspace, neon::conv2d_s8_cout4_neon,
     neon::conv2d_s8_cout4_neon_pack_bytes, neon::conv2d_s8_cout4_neon_pack, output_row_tiles},
    {"conv2d_s8_neon_dot", Isa::kNeonDot, neon_dot::conv2d_s8_neon_dot_supports,
     neon_dot::conv2d_s8_neon_dot_workspace, neon_dot::conv2d_s8_neon_dot,
     neon_dot::conv2d_s8_neon_dot_pack_bytes, neon_dot::conv2d_s8_neon_dot_pack, output_row_tiles},
};
constexpr KernelEntry kTConv2dS8[] = {
    {"tconv2d_s8_neon_dot", Isa::kNeonDot, neon_dot::tconv2d_s8_neon_dot_supports,
     neon_dot::tconv2d_s8_neon_dot_workspace, neon_dot::tconv2d_s8_neon_dot,
     neon_dot::tconv2d_s8_neon_dot_pack_bytes, neon_dot::tconv2d_s8_neon_dot_pack,
     output_row_tiles},
};
constexpr KernelEntry kFcS8[] = {
    {"fc_s8_neon_dot", Isa::kNeonDot, neon_dot::fc_s8_neon_dot_supports,
     neon_dot::fc_s8_neon_dot_workspace, neon_dot::fc_s8_neon_dot, nullptr, nullptr,
     output_channel_tiles},
};

}  // namespace

KernelList neon_dot_kernels(OpType op, KernelDomain domain) {
  return s8_kernel_list(op, domain, kConv2dS8, kTConv2dS8, kFcS8);
}

}  // namespace ports
}  // namespace deeptam
