// Status codes returned by every fallible function of libdeeptam. No exception crosses the API.
#ifndef DEEPTAM_STATUS_H_
#define DEEPTAM_STATUS_H_

#include <cstdint>

namespace deeptam {

/// Result of a fallible call. kOk is 0 so `if (s != Status::kOk)` reads naturally.
enum class [[nodiscard]] Status : uint8_t{
    kOk = 0,
    kInvalidArgument,  ///< A caller-supplied value (shape, pointer, option) is wrong.
    kUnsupported,  ///< Valid request that this build or CPU cannot serve (e.g. forced ISA absent).
    kArenaTooSmall,  ///< The arena is smaller than required_arena_bytes(); nothing was written.
    kMisaligned,     ///< A buffer does not have the required alignment.
    kModelCorrupt,   ///< The .dtq bytes fail validation (bounds, CRC, shapes, attributes).
    kModelVersion,   ///< The .dtq was written by an incompatible format version.
    kDeviceError,    ///< Camera or OS device failure.
    kTimeout,        ///< A wait ran past its deadline.
    kInternal,       ///< A bug in libdeeptam: please report it.
};

/// Short, static, human-readable name of a status ("kArenaTooSmall" -> "arena too small").
const char* status_string(Status s);

}  // namespace deeptam

#define DEEPTAM_RETURN_IF_ERROR(expr)            \
  do {                                           \
    const ::deeptam::Status deeptam_s_ = (expr); \
    if (deeptam_s_ != ::deeptam::Status::kOk) {  \
      return deeptam_s_;                         \
    }                                            \
  } while (0)

#endif  // DEEPTAM_STATUS_H_
