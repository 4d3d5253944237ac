#include "host/io/durable_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace deeptam {
namespace io {
namespace {

Status device_error(const std::string& path, int err, std::string* error) {
  *error = path + ": " + std::strerror(err);
  return Status::kDeviceError;
}

// write(2) until all `size` bytes are out; false with errno set on failure (a short write of a
// full device reports ENOSPC on the next call).
bool write_all(int fd, const char* p, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) {
      errno = ENOSPC;
      return false;
    }
    p += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

}  // namespace

std::string partial_path(const std::string& path) {
  const size_t slash = path.rfind('/');
  const size_t base = slash == std::string::npos ? 0 : slash + 1;
  return path.substr(0, base) + "." + path.substr(base) + ".partial";
}

Status write_file_atomic(const std::string& path, const void* data, size_t size,
                         std::string* error) {
  const std::string tmp = partial_path(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return device_error(path, errno, error);
  const bool written = write_all(fd, static_cast<const char*>(data), size) && ::fsync(fd) == 0;
  const int write_errno = errno;
  if (::close(fd) != 0 && written) {
    const int close_errno = errno;
    ::unlink(tmp.c_str());
    return device_error(path, close_errno, error);
  }
  if (!written) {
    ::unlink(tmp.c_str());
    return device_error(path, write_errno, error);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int rename_errno = errno;
    ::unlink(tmp.c_str());
    return device_error(path, rename_errno, error);
  }
  return Status::kOk;
}

LineAppender::~LineAppender() {
  if (fd_ >= 0) ::close(fd_);
}

Status LineAppender::open(const std::string& path, std::string* error) {
  if (fd_ >= 0) ::close(fd_);
  path_ = path;
  size_ = 0;
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) return device_error(path, errno, error);
  return Status::kOk;
}

Status LineAppender::append(const std::string& line, std::string* error) {
  if (fd_ < 0) return device_error(path_, EBADF, error);
  if (!write_all(fd_, line.data(), line.size())) {
    const int err = errno;
    // Cut the part of the line that did go out, so the file ends on a whole line.
    if (::ftruncate(fd_, static_cast<off_t>(size_)) != 0) {
      *error = path_ + ": " + std::strerror(err) +
               " (and the partial line could not be removed: " + std::strerror(errno) + ")";
      return Status::kDeviceError;
    }
    return device_error(path_, err, error);
  }
  size_ += static_cast<long long>(line.size());
  return Status::kOk;
}

Status LineAppender::close(std::string* error) {
  if (fd_ < 0) return Status::kOk;
  const bool synced = ::fsync(fd_) == 0;
  const int sync_errno = errno;
  const bool closed = ::close(fd_) == 0;
  const int close_errno = errno;
  fd_ = -1;
  if (!synced) return device_error(path_, sync_errno, error);
  if (!closed) return device_error(path_, close_errno, error);
  return Status::kOk;
}

}  // namespace io
}  // namespace deeptam
