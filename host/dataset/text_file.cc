#include "host/dataset/text_file.h"

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace deeptam {
namespace dataset {

Status TextFile::open(const std::string& path, std::string* error) {
  path_ = path;
  text_.clear();
  pos_ = 0;
  line_ = 0;
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = path + ": cannot open (" + std::strerror(errno) + ")";
    return Status::kInvalidArgument;
  }
  char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text_.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) {
    *error = path + ": read error";
    return Status::kInvalidArgument;
  }
  return Status::kOk;
}

void TextFile::assign(const std::string& path, std::string contents) {
  path_ = path;
  text_ = std::move(contents);
  pos_ = 0;
  line_ = 0;
}

bool TextFile::next(TextLine* line, bool commas) {
  while (pos_ < text_.size()) {
    size_t end = text_.find('\n', pos_);
    if (end == std::string::npos) end = text_.size();
    std::string_view s(text_.data() + pos_, end - pos_);
    pos_ = end + 1;
    ++line_;
    auto is_sep = [commas](char c) {
      return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' || (commas && c == ',');
    };
    size_t i = 0;
    while (i < s.size() && is_sep(s[i])) ++i;
    if (i == s.size() || s[i] == '#') continue;  // blank or comment
    line->number = line_;
    line->count = 0;
    line->overflow = false;
    while (i < s.size()) {
      const size_t b = i;
      while (i < s.size() && !is_sep(s[i])) ++i;
      if (line->count < TextLine::kMaxFields) {
        line->field[line->count++] = s.substr(b, i - b);
      } else {
        line->overflow = true;
      }
      while (i < s.size() && is_sep(s[i])) ++i;
    }
    return true;
  }
  return false;
}

std::string TextFile::error_at(int line, const std::string& what) const {
  return path_ + ":" + std::to_string(line) + ": " + what;
}

bool parse_double(std::string_view s, double* out) {
  char buf[80];
  if (s.empty() || s.size() >= sizeof buf) return false;
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = 0;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(buf, &end);
  if (end != buf + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool parse_int(std::string_view s, long long* out) {
  char buf[32];
  if (s.empty() || s.size() >= sizeof buf) return false;
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = 0;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(buf, &end, 10);
  if (end != buf + s.size() || errno == ERANGE) return false;
  *out = v;
  return true;
}

bool parse_doubles(const TextFile& file, const TextLine& line, int first, int n, double* out,
                   std::string* error) {
  for (int k = 0; k < n; ++k) {
    const std::string_view f = line.field[first + k];
    if (!parse_double(f, &out[k])) {
      *error = file.error_at(line.number, "field " + std::to_string(first + k + 1) + " ('" +
                                              std::string(f) + "') is not a number");
      return false;
    }
  }
  return true;
}

bool is_file(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool is_dir(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string join_path(const std::string& a, const std::string& b) {
  if (!b.empty() && b[0] == '/') return b;
  if (a.empty()) return b;
  if (a.back() == '/') return a + b;
  return a + "/" + b;
}

}  // namespace dataset
}  // namespace deeptam
