// Line-oriented reading of the small text files of dataset folders (rgb.txt, groundtruth.txt,
// intrinsics.txt, 7-Scenes pose and intrinsics files). Tolerates CRLF, tabs and trailing
// whitespace; '#' starts a comment line. Errors name the file and line: "path:12: what".
#ifndef DEEPTAM_HOST_DATASET_TEXT_FILE_H_
#define DEEPTAM_HOST_DATASET_TEXT_FILE_H_

#include <cstddef>
#include <string>
#include <string_view>

#include "deeptam/status.h"

namespace deeptam {
namespace dataset {

/// One data line split into fields.
struct TextLine {
  static constexpr int kMaxFields = 24;
  int number = 0;  ///< 1-based line number in the file
  int count = 0;   ///< fields found (at most kMaxFields; `overflow` says there were more)
  bool overflow = false;
  std::string_view field[kMaxFields];
};

/// A whole text file held in memory (setup time), walked line by line.
class TextFile {
 public:
  /// Reads `path`. kInvalidArgument with "path: cannot open" in *error when it cannot be read.
  Status open(const std::string& path, std::string* error);
  /// As open(), but from bytes (tests).
  void assign(const std::string& path, std::string contents);

  /// The next line that is neither blank nor a comment. Fields are separated by spaces and tabs,
  /// and also by commas when `commas` is set. Returns false at the end of the file.
  bool next(TextLine* line, bool commas = false);

  const std::string& path() const { return path_; }
  /// "path:line: what".
  std::string error_at(int line, const std::string& what) const;

 private:
  std::string path_, text_;
  size_t pos_ = 0;
  int line_ = 0;
};

/// Parses a finite decimal or exponent number filling the whole field (e.g. "7.0352107e-001").
bool parse_double(std::string_view s, double* out);
/// Parses a decimal integer filling the whole field.
bool parse_int(std::string_view s, long long* out);

/// Parses fields [first, first+n) of `line` as doubles; on failure sets *error to
/// "path:line: field k ('text') is not a number" and returns false.
bool parse_doubles(const TextFile& file, const TextLine& line, int first, int n, double* out,
                   std::string* error);

/// True when `path` names an existing regular file / directory.
bool is_file(const std::string& path);
bool is_dir(const std::string& path);
/// a + "/" + b, unless b is absolute.
std::string join_path(const std::string& a, const std::string& b);

}  // namespace dataset
}  // namespace deeptam

#endif  // DEEPTAM_HOST_DATASET_TEXT_FILE_H_
