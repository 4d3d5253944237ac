// ISA-neutral table selection shared by kernel_list_neon.cc and kernel_list_neon_dot.cc: both
// return constant tables only, so this holds no vector code and compiles to baseline
// instructions under either object's flags. Internal linkage (anonymous namespace,
// docs/style.md 2.1).
#ifndef DEEPTAM_PORTS_ARM_KERNEL_LIST_ARM_H_
#define DEEPTAM_PORTS_ARM_KERNEL_LIST_ARM_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/kernel_abi.h"

namespace deeptam {
namespace ports {
namespace {

template <size_t N>
constexpr KernelList list_of(const KernelEntry (&entries)[N]) {
  return KernelList{entries, static_cast<int32_t>(N)};
}

// The s8 conv / tconv / fc table for (op, domain); empty for anything else.
template <size_t A, size_t B, size_t C>
inline KernelList s8_kernel_list(OpType op, KernelDomain domain, const KernelEntry (&conv)[A],
                                 const KernelEntry (&tconv)[B], const KernelEntry (&fc)[C]) {
  if (domain != KernelDomain::kS8) return KernelList{};
  switch (op) {
    case OpType::kConv2d:
      return list_of(conv);
    case OpType::kTConv2d:
      return list_of(tconv);
    case OpType::kFullyConnected:
      return list_of(fc);
    default:
      return KernelList{};
  }
}

}  // namespace
}  // namespace ports
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_ARM_KERNEL_LIST_ARM_H_
