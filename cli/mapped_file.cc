#include "cli/mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace deeptam {
namespace cli {

MappedFile::~MappedFile() {
  if (data_ != nullptr) munmap(data_, size_);
}

Status MappedFile::open(const std::string& path, std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *error = path + ": " + std::strerror(errno);
    return Status::kInvalidArgument;
  }
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    *error = path + ": not a regular file";
    ::close(fd);
    return Status::kInvalidArgument;
  }
  if (st.st_size == 0) {
    *error = path + ": empty file";
    ::close(fd);
    return Status::kModelCorrupt;
  }
  void* p = mmap(nullptr, static_cast<size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) {
    *error = path + ": mmap: " + std::strerror(errno);
    return Status::kInvalidArgument;
  }
  data_ = p;
  size_ = static_cast<size_t>(st.st_size);
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
