#include "deeptam/error.h"

#include <cstdarg>
#include <cstdio>

namespace deeptam {

Status ErrorInfo::set(Status status, const char* fmt, ...) {
  status_ = status;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(message_, kMaxMessage, fmt, args);
  va_end(args);
  return status;
}

}  // namespace deeptam
