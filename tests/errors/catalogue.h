// The bad-input catalogue (docs/errors.md) is generated from the tests in this folder: each case
// calls expect_error(), which asserts the exact status and message and, when the environment
// variable DEEPTAM_ERRORS_CATALOGUE names a file, appends the case to it as one JSON line
// ({"test", "input", "status", "message"}). tests/errors/gen_errors_md.py runs the tests with it
// set and writes the markdown; the CTest `errors_catalogue_up_to_date` fails when docs/errors.md
// differs from what the tests produce.
#ifndef DEEPTAM_TESTS_ERRORS_CATALOGUE_H_
#define DEEPTAM_TESTS_ERRORS_CATALOGUE_H_

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "deeptam/status.h"

/// expect_error(input, want, got, message, want_message, dir): asserts `got` == `want` and
/// `message` == `want_message` after every occurrence of `dir` (when not empty) in `message` has
/// been replaced by "<dir>", and records the case for the catalogue. `input` describes the bad
/// input in a few words. Header-only (tests/errors/*_test.cc are the only users).
namespace deeptam {
namespace test {

namespace catalogue_detail {

inline const char* status_name(Status s) {
  switch (s) {
    case Status::kOk:
      return "kOk";
    case Status::kInvalidArgument:
      return "kInvalidArgument";
    case Status::kUnsupported:
      return "kUnsupported";
    case Status::kArenaTooSmall:
      return "kArenaTooSmall";
    case Status::kMisaligned:
      return "kMisaligned";
    case Status::kModelCorrupt:
      return "kModelCorrupt";
    case Status::kModelVersion:
      return "kModelVersion";
    case Status::kDeviceError:
      return "kDeviceError";
    case Status::kTimeout:
      return "kTimeout";
    case Status::kInternal:
      return "kInternal";
  }
  return "?";
}

inline std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

}  // namespace catalogue_detail

inline void expect_error(const std::string& input, Status want, Status got,
                         const std::string& message, const std::string& want_message,
                         const std::string& dir = std::string()) {
  std::string m = message;
  if (!dir.empty()) {
    for (size_t at = m.find(dir); at != std::string::npos; at = m.find(dir, at + 5)) {
      m.replace(at, dir.size(), "<dir>");
    }
  }
  using catalogue_detail::json_string;
  using catalogue_detail::status_name;
  EXPECT_EQ(status_name(got), std::string(status_name(want))) << input;
  EXPECT_EQ(m, want_message) << input;
  const char* path = std::getenv("DEEPTAM_ERRORS_CATALOGUE");
  if (path == nullptr || path[0] == '\0') return;
  const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
  std::ofstream out(path, std::ios::app);
  out << "{\"test\": " << json_string(std::string(t->test_suite_name()) + "." + t->name())
      << ", \"input\": " << json_string(input) << ", \"status\": " << json_string(status_name(got))
      << ", \"message\": " << json_string(m)
      << ", \"ok\": " << (got == want && m == want_message ? "true" : "false") << "}\n";
}

inline std::string make_temp_dir() {
  const char* base = std::getenv("TMPDIR");
  std::string templ =
      std::string(base != nullptr && base[0] != '\0' ? base : "/tmp") + "/deeptam_errors_XXXXXX";
  if (mkdtemp(templ.data()) == nullptr) return std::string();
  return templ;
}

inline bool write_text(const std::string& path, const std::string& contents) {
  std::ofstream f(path, std::ios::binary);
  f << contents;
  return static_cast<bool>(f);
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_ERRORS_CATALOGUE_H_
