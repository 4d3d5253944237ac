// Static names of enums (status, dtype, ISA); op names come from DEEPTAM_OPS (lib/ops).
#include <cstring>

#include "deeptam/isa.h"
#include "deeptam/status.h"
#include "deeptam/tensor.h"

namespace deeptam {

const char* status_string(Status s) {
  switch (s) {
    case Status::kOk:
      return "ok";
    case Status::kInvalidArgument:
      return "invalid argument";
    case Status::kUnsupported:
      return "unsupported";
    case Status::kArenaTooSmall:
      return "arena too small";
    case Status::kMisaligned:
      return "misaligned";
    case Status::kModelCorrupt:
      return "model corrupt";
    case Status::kModelVersion:
      return "model version";
    case Status::kDeviceError:
      return "device error";
    case Status::kTimeout:
      return "timeout";
    case Status::kInternal:
      return "internal error";
  }
  return "unknown status";
}

const char* dtype_name(DType t) {
  switch (t) {
    case DType::kS8:
      return "s8";
    case DType::kS32:
      return "s32";
    case DType::kF32:
      return "f32";
    case DType::kU8:
      return "u8";
    case DType::kInvalid:
      break;
  }
  return "invalid";
}

namespace {
struct IsaNameEntry {
  Isa isa;
  const char* name;
};
constexpr IsaNameEntry kIsaNames[] = {
    {Isa::kReference, "reference"},   {Isa::kSse41, "sse41"}, {Isa::kAvx2, "avx2"},
    {Isa::kAvx512Vnni, "avx512vnni"}, {Isa::kNeon, "neon"},   {Isa::kNeonDot, "neon_dot"},
};
}  // namespace

const char* isa_name(Isa a) {
  for (const IsaNameEntry& e : kIsaNames) {
    if (e.isa == a) return e.name;
  }
  return "?";
}

bool parse_isa(const char* name, Isa* out) {
  if (name == nullptr) return false;
  for (const IsaNameEntry& e : kIsaNames) {
    if (std::strcmp(e.name, name) == 0) {
      *out = e.isa;
      return true;
    }
  }
  return false;
}

}  // namespace deeptam
