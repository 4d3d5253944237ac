// CPU feature detection: CPUID + XGETBV on x86 (the OS must enable the register state),
// getauxval(AT_HWCAP) on ARM Linux. Never /proc/cpuinfo. The only global state of the library.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "deeptam/dispatch.h"
#include "ports/cpu/port_kernels.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif
#if defined(__linux__) && (defined(__aarch64__) || defined(__arm__))
#include <sys/auxv.h>
#endif

namespace deeptam {
namespace {

#if defined(__x86_64__) || defined(__i386__)
uint64_t read_xcr0() {
  uint32_t eax = 0, edx = 0;
  __asm__ volatile("xgetbv" : "=a"(eax), "=d"(edx) : "c"(0));
  return (uint64_t{edx} << 32) | eax;
}

bool detect_avx512vbmi() {
  unsigned a7 = 0, b7 = 0, c7 = 0, d7 = 0;
  return host_isa().contains(Isa::kAvx512Vnni) && __get_cpuid_count(7, 0, &a7, &b7, &c7, &d7) &&
         (c7 & (1u << 1)) != 0;
}

IsaSet detect() {
  IsaSet set = IsaSet::of(Isa::kReference);
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return set;
  const bool sse41 = (c & (1u << 19)) != 0;
  const bool osxsave = (c & (1u << 27)) != 0;
  if (sse41) set = set.with(Isa::kSse41);
  if (!osxsave) return set;
  const uint64_t xcr0 = read_xcr0();
  const bool os_avx = (xcr0 & 0x6) == 0x6;       // XMM and YMM state
  const bool os_avx512 = (xcr0 & 0xe6) == 0xe6;  // plus opmask, ZMM_Hi256, Hi16_ZMM
  unsigned a7 = 0, b7 = 0, c7 = 0, d7 = 0;
  if (!__get_cpuid_count(7, 0, &a7, &b7, &c7, &d7)) return set;
  const bool avx2 = (b7 & (1u << 5)) != 0;
  const bool fma = (c & (1u << 12)) != 0;
  if (os_avx && avx2 && fma) set = set.with(Isa::kAvx2);
  const bool avx512f = (b7 & (1u << 16)) != 0, avx512bw = (b7 & (1u << 30)) != 0,
             avx512vl = (b7 & (1u << 31)) != 0, vnni = (c7 & (1u << 11)) != 0;
  if (os_avx && os_avx512 && avx512f && avx512bw && avx512vl && vnni) {
    set = set.with(Isa::kAvx512Vnni);
  }
  return set;
}
#elif defined(__linux__) && defined(__aarch64__)
IsaSet detect() {
  IsaSet set = IsaSet::of(Isa::kReference);
  const unsigned long hwcap = getauxval(AT_HWCAP);
  if (hwcap & (1ul << 1)) set = set.with(Isa::kNeon);      // HWCAP_ASIMD
  if (hwcap & (1ul << 20)) set = set.with(Isa::kNeonDot);  // HWCAP_ASIMDDP
  return set;
}
#elif defined(__linux__) && defined(__arm__)
IsaSet detect() {
  IsaSet set = IsaSet::of(Isa::kReference);
  if (getauxval(AT_HWCAP) & (1ul << 12)) set = set.with(Isa::kNeon);  // HWCAP_NEON
  return set;
}
#else
IsaSet detect() { return IsaSet::of(Isa::kReference); }
#endif

}  // namespace

IsaSet host_isa() {
  static const IsaSet kHost = detect();
  return kHost;
}

bool ports::host_has_avx512vbmi() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool kVbmi = detect_avx512vbmi();
  return kVbmi;
#else
  return false;
#endif
}

Status isa_options_from_env(EngineOptions* options, char* why, int why_bytes) {
  const char* value = std::getenv("DEEPTAM_ISA");
  if (value == nullptr || value[0] == '\0') return Status::kOk;
  Isa isa = Isa::kReference;
  if (!parse_isa(value, &isa)) {
    if (why != nullptr) {
      std::snprintf(why, static_cast<size_t>(why_bytes),
                    "DEEPTAM_ISA=%s: unknown path (reference|sse41|avx2|avx512vnni|neon|neon_dot)",
                    value);
    }
    return Status::kInvalidArgument;
  }
  if (!host_isa().contains(isa) || !compiled_isa().contains(isa)) {
    if (why != nullptr) {
      std::snprintf(why, static_cast<size_t>(why_bytes), "DEEPTAM_ISA=%s: %s", value,
                    host_isa().contains(isa) ? "not compiled into this build"
                                             : "this CPU does not support it");
    }
    return Status::kUnsupported;
  }
  options->force_isa = true;
  options->forced = isa;
  return Status::kOk;
}

}  // namespace deeptam
