// CPU feature detection and the default kernel table (implemented in ports/cpu).
#ifndef DEEPTAM_DISPATCH_H_
#define DEEPTAM_DISPATCH_H_

#include "deeptam/engine.h"
#include "deeptam/isa.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/status.h"

namespace deeptam {

/// Paths this CPU and OS can execute (CPUID + XGETBV on x86, getauxval HWCAP on ARM Linux),
/// detected once and cached. Always contains kReference.
IsaSet host_isa();

/// Paths compiled into this binary.
IsaSet compiled_isa();

/// Every kernel of this build, in preference order per op (most specific ISA first, reference
/// last). Built once; the reference built into lib/kernels is always present.
const KernelTable& default_kernels();

/// Reads DEEPTAM_ISA once (reference|sse41|avx2|avx512vnni|neon|neon_dot). With no variable set:
/// *options is left as is and kOk. With a known name the CPU runs: force_isa is set.
/// kInvalidArgument for an unknown name, kUnsupported for a path the CPU or build lacks; `why`
/// (optional, >= 128 bytes) receives a message.
Status isa_options_from_env(EngineOptions* options, char* why = nullptr, int why_bytes = 0);

}  // namespace deeptam

#endif  // DEEPTAM_DISPATCH_H_
