// Files that are never half written: what a run leaves on disk after a signal, a full card or a
// power cut is either the old content or the whole new one (docs/reliability.md, "Outputs").
#ifndef DEEPTAM_HOST_IO_DURABLE_FILE_H_
#define DEEPTAM_HOST_IO_DURABLE_FILE_H_

#include <cstddef>
#include <string>

#include "deeptam/status.h"

namespace deeptam {
namespace io {

/// The name of the temporary that write_file_atomic() writes beside `path`: ".NAME.partial" in
/// the same folder (hidden, and never a name a reader of the folder looks for). A file of that
/// name is only ever a write in progress or one that a SIGKILL or power cut interrupted.
std::string partial_path(const std::string& path);

/// Writes `size` bytes to `path` atomically: to partial_path(path), flushed to the device
/// (fsync), then renamed over `path`. On any failure the temporary is removed, `path` keeps its
/// old content (or stays absent), and *error is "PATH: reason" (strerror: "No space left on
/// device", ...). kDeviceError.
Status write_file_atomic(const std::string& path, const void* data, size_t size,
                         std::string* error);

/// A text file that grows by whole lines: each append() is one write(2) of one complete line,
/// so the process can be killed at any moment and the file still ends with a newline. When the
/// device refuses a line (full disk, I/O error), the part of it that was written is cut off
/// again (ftruncate) and the error names the file; the lines before it stay.
class LineAppender {
 public:
  LineAppender() = default;
  LineAppender(const LineAppender&) = delete;
  LineAppender& operator=(const LineAppender&) = delete;
  ~LineAppender();

  /// Creates or truncates `path`. kDeviceError with "PATH: reason".
  Status open(const std::string& path, std::string* error);
  /// Appends `line` (which must end with '\n'). kDeviceError with "PATH: reason"; after an
  /// error the file holds exactly the lines appended before it.
  Status append(const std::string& line, std::string* error);
  /// Flushes to the device (fsync) and closes. kDeviceError with "PATH: reason".
  Status close(std::string* error);
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  long long size_ = 0;  // bytes of whole lines
  std::string path_;
};

}  // namespace io
}  // namespace deeptam

#endif  // DEEPTAM_HOST_IO_DURABLE_FILE_H_
