// Helpers of the geometry tests: the shared/deeptam/fixtures .npz files and exact comparison.
#ifndef DEEPTAM_TESTS_GEOMETRY_FIXTURE_UTIL_H_
#define DEEPTAM_TESTS_GEOMETRY_FIXTURE_UTIL_H_

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "quant/npz_reader.h"

namespace deeptam {
namespace test {

inline std::string geometry_fixture_dir() {
  return std::string(DEEPTAM_SOURCE_DIR) + "/../shared/deeptam/fixtures";
}

struct Fixture {
  quant::NpzFile npz;
  bool ok = false;
  std::vector<float> f(const std::string& name, std::vector<int64_t>* shape = nullptr) const {
    std::vector<float> v;
    std::vector<int64_t> s;
    std::string err;
    EXPECT_EQ(npz.get_float(name, &v, &s, &err), Status::kOk) << name << ": " << err;
    if (shape != nullptr) *shape = s;
    return v;
  }
  bool flag(const std::string& name) const {
    const quant::NpyArray* a = npz.find(name);
    EXPECT_NE(a, nullptr) << name;
    return a != nullptr && !a->bytes.empty() && a->bytes[0] != 0;
  }
  std::string str(const std::string& name) const {
    const quant::NpyArray* a = npz.find(name);
    if (a == nullptr) return "";
    std::string s(a->bytes.begin(), a->bytes.end());
    return s.substr(0, s.find('\0'));
  }
};

/// Loads fixture `name` (without .npz); GTEST_SKIP in the caller when absent.
inline bool load_fixture(const std::string& name, Fixture* fx) {
  const std::string path = geometry_fixture_dir() + "/" + name + ".npz";
  if (!std::filesystem::exists(path)) return false;
  std::string err;
  const Status s = quant::read_npz(path, &fx->npz, &err);
  EXPECT_EQ(s, Status::kOk) << path << ": " << err;
  fx->ok = s == Status::kOk;
  return true;
}

/// Exact float32 equality as the fixtures README defines it, strengthened to bitwise: any NaN
/// matches any NaN, everything else (signed zeros and infinities included) must be identical.
struct ExactReport {
  size_t mismatches = 0, first = 0;
  float max_abs = 0;
};
inline ExactReport compare_exact(const float* want, const float* got, size_t n) {
  ExactReport r;
  for (size_t i = 0; i < n; ++i) {
    if (std::isnan(want[i]) && std::isnan(got[i])) continue;
    uint32_t a, b;
    std::memcpy(&a, &want[i], 4);
    std::memcpy(&b, &got[i], 4);
    if (a == b) continue;
    if (r.mismatches++ == 0) r.first = i;
    const float d = std::fabs(want[i] - got[i]);
    if (!(d <= r.max_abs)) r.max_abs = d;
  }
  return r;
}

#define DEEPTAM_EXPECT_EXACT(want, got, n, what)                                    \
  do {                                                                              \
    const auto r_ = ::deeptam::test::compare_exact((want), (got), (n));             \
    EXPECT_EQ(r_.mismatches, 0u) << (what) << ": first at " << r_.first << " want " \
                                 << (want)[r_.first] << " got " << (got)[r_.first]  \
                                 << ", max |diff| " << r_.max_abs;                  \
  } while (0)

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_GEOMETRY_FIXTURE_UTIL_H_
