// Hooks through which the ISA folders contribute kernels to the default table. Each ISA's
// object library defines its function (ports/x86/kernel_list_<isa>.cc,
// ports/arm/kernel_list_<isa>.cc: the file name must end in _<isa>.cc, which is how
// ports/CMakeLists.txt assigns ISA flags); kernel_table.cc calls it only when that ISA is compiled
// in (DEEPTAM_HAVE_<ISA>).
#ifndef DEEPTAM_PORTS_CPU_PORT_KERNELS_H_
#define DEEPTAM_PORTS_CPU_PORT_KERNELS_H_

#include "deeptam/kernel_abi.h"

namespace deeptam {
namespace ports {

/// Kernels of one ISA for (op, domain), in preference order; an empty list when it has none.
KernelList avx512vnni_kernels(OpType op, KernelDomain domain);
KernelList avx2_kernels(OpType op, KernelDomain domain);
KernelList sse41_kernels(OpType op, KernelDomain domain);
KernelList neon_dot_kernels(OpType op, KernelDomain domain);
KernelList neon_kernels(OpType op, KernelDomain domain);

/// Whether the CPU (and the OS's AVX-512 state) has AVX-512 VBMI: a feature inside the
/// avx512vnni path (cost_volume_row_avx512vnni's window path), not a kernel path of its own.
/// Detected once with the ISA set (cpu_features.cc); false off x86.
bool host_has_avx512vbmi();

/// Stage kernels of one ISA (deeptam/kernel_abi.h StageKernel), in preference order; only the
/// ISAs that have some define this hook.
KernelList avx512vnni_stage_kernels(StageKernel stage);
KernelList avx2_stage_kernels(StageKernel stage);
KernelList sse41_stage_kernels(StageKernel stage);
KernelList neon_stage_kernels(StageKernel stage);

}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CPU_PORT_KERNELS_H_
