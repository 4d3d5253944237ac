// Read-only memory mapping of a model file: weights are used in place, and a stray write faults.
#ifndef DEEPTAM_CLI_MAPPED_FILE_H_
#define DEEPTAM_CLI_MAPPED_FILE_H_

#include <cstddef>
#include <string>

#include "deeptam/status.h"

namespace deeptam {
namespace cli {

class MappedFile {
 public:
  MappedFile() = default;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile();

  /// Maps `path` PROT_READ. kInvalidArgument with *error naming the path and errno text.
  Status open(const std::string& path, std::string* error);
  const void* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  void* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_MAPPED_FILE_H_
