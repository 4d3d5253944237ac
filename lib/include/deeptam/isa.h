// Instruction-set paths. The names are used everywhere: CLI, DEEPTAM_ISA, file and kernel names.
#ifndef DEEPTAM_ISA_H_
#define DEEPTAM_ISA_H_

#include <cstdint>

namespace deeptam {

/// One bit per implementation path; the portable reference path always exists.
enum class Isa : uint32_t {
  kReference = 1u << 0,
  kSse41 = 1u << 1,
  kAvx2 = 1u << 2,
  kAvx512Vnni = 1u << 3,
  kNeon = 1u << 4,
  kNeonDot = 1u << 5,
};

/// A set of paths (bit mask). Trivially copyable.
class IsaSet {
 public:
  constexpr IsaSet() = default;
  constexpr explicit IsaSet(uint32_t bits) : bits_(bits) {}
  static constexpr IsaSet of(Isa a) { return IsaSet(static_cast<uint32_t>(a)); }
  /// Every path this binary knows; a kernel table filters by what it was built with.
  static constexpr IsaSet all() { return IsaSet(0x3fu); }
  constexpr bool contains(Isa a) const { return (bits_ & static_cast<uint32_t>(a)) != 0; }
  constexpr IsaSet with(Isa a) const { return IsaSet(bits_ | static_cast<uint32_t>(a)); }
  constexpr uint32_t bits() const { return bits_; }

 private:
  uint32_t bits_ = static_cast<uint32_t>(Isa::kReference);
};

/// "reference", "sse41", "avx2", "avx512vnni", "neon", "neon_dot"; "?" otherwise.
const char* isa_name(Isa a);
/// Parses one of the names above; false when unknown.
bool parse_isa(const char* name, Isa* out);

}  // namespace deeptam

#endif  // DEEPTAM_ISA_H_
