// A fixed-size error record: a Status plus a short message naming what is wrong.
// Formatting happens only on error paths, never on the hot path; no heap is used.
#ifndef DEEPTAM_ERROR_H_
#define DEEPTAM_ERROR_H_

#include <cstddef>

#include "deeptam/status.h"

namespace deeptam {

/// Holds the last error of an object (reader, engine). Copyable, 256 bytes of message.
class ErrorInfo {
 public:
  static constexpr size_t kMaxMessage = 256;

  /// Records `status` and a printf-style message; returns `status` so callers can
  /// `return err.set(Status::kModelCorrupt, "tensor %d: ...", i);`.
  Status set(Status status, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  void clear() {
    status_ = Status::kOk;
    message_[0] = '\0';
  }
  Status status() const { return status_; }
  /// NUL-terminated message, empty when status() is kOk.
  const char* message() const { return message_; }

 private:
  Status status_ = Status::kOk;
  char message_[kMaxMessage] = {};
};

}  // namespace deeptam

#endif  // DEEPTAM_ERROR_H_
