// Shared helpers of the kernel tests: seeded random numbers (DEEPTAM_TEST_SEED), owning host
// tensors with padded pixels and canaries, and a KernelCall builder.
#ifndef DEEPTAM_TESTS_SUPPORT_KERNEL_TEST_UTIL_H_
#define DEEPTAM_TESTS_SUPPORT_KERNEL_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "deeptam/kernel_abi.h"
#include "deeptam/tensor.h"

namespace deeptam {
namespace test {

/// The seed of this test process: DEEPTAM_TEST_SEED when set, else a fresh random one.
uint64_t test_seed();
/// "seed N (replay: DEEPTAM_TEST_SEED=N)".
std::string seed_message(uint64_t seed);
/// Iteration count scale: DEEPTAM_TEST_ITERATIONS (default 1) multiplies the per-test counts.
int iterations(int base);

/// Adds the seed to every failure message of the enclosing scope.
#define DEEPTAM_TRACE_SEED(seed) SCOPED_TRACE(::deeptam::test::seed_message(seed))

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  /// Uniform integer in [lo, hi].
  int32_t uniform(int32_t lo, int32_t hi) {
    return std::uniform_int_distribution<int32_t>(lo, hi)(engine_);
  }
  int64_t uniform64(int64_t lo, int64_t hi) {
    return std::uniform_int_distribution<int64_t>(lo, hi)(engine_);
  }
  double real(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(engine_);
  }
  bool chance(double p) { return real(0.0, 1.0) < p; }
  template <typename T>
  T pick(const std::vector<T>& values) {
    return values[static_cast<size_t>(uniform(0, static_cast<int32_t>(values.size()) - 1))];
  }
  /// Sizes 1..9 and a few primes above (docs/style.md 2.7).
  int32_t size(int32_t max = 13) {
    static const std::vector<int32_t> kSizes = {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 13, 17, 31};
    int32_t s = 0;
    do s = pick(kSizes);
    while (s > max);
    return s;
  }

 private:
  std::mt19937_64 engine_;
};

/// An owning NHWC tensor whose view may have pixel_stride > c. The whole buffer (including the
/// gaps between pixels and a 64-byte tail) starts filled with kCanary so tests can check that
/// kernels write only their elements. Movable, not copyable (the view points into it).
class HostTensor {
 public:
  static constexpr uint8_t kCanary = 0xA5;
  HostTensor() = default;
  HostTensor(DType dtype, int32_t n, int32_t h, int32_t w, int32_t c, int32_t pixel_stride = 0);
  HostTensor(HostTensor&&) = default;
  HostTensor& operator=(HostTensor&&) = default;
  HostTensor(const HostTensor&) = delete;
  HostTensor& operator=(const HostTensor&) = delete;

  const TensorView& view() const { return view_; }
  TensorView& view() { return view_; }

  template <typename T>
  T& at(int32_t b, int32_t y, int32_t x, int32_t c) {
    return view_.pixel<T>(b, y, x)[c];
  }
  template <typename T>
  T at(int32_t b, int32_t y, int32_t x, int32_t c) const {
    return view_.pixel<const T>(b, y, x)[c];
  }
  /// Element k in logical NHWC order.
  template <typename T>
  T& flat(int64_t k) {
    const int64_t px = k / view_.c;
    return static_cast<T*>(view_.data)[px * view_.pixel_stride + k % view_.c];
  }
  /// Per-tensor quantization.
  void set_quant(float scale, int32_t zero_point);
  /// Quantization per index of `axis` (3 for activations, 0 for weights).
  void set_quant(std::vector<float> scales, std::vector<int32_t> zero_points, int32_t axis);
  /// True when every byte outside the elements still holds kCanary.
  bool canaries_intact() const;
  /// Fills elements from a dense logical-order vector.
  template <typename T>
  void assign(const std::vector<T>& values) {
    for (int64_t k = 0; k < view_.elements(); ++k) flat<T>(k) = values[static_cast<size_t>(k)];
  }
  template <typename T>
  std::vector<T> to_vector() {
    std::vector<T> out(static_cast<size_t>(view_.elements()));
    for (int64_t k = 0; k < view_.elements(); ++k) out[static_cast<size_t>(k)] = flat<T>(k);
    return out;
  }

 private:
  std::vector<uint8_t> bytes_;
  std::vector<float> scales_;
  std::vector<int32_t> zero_points_;
  TensorView view_;
};

/// Builds a KernelCall over host tensors (pointers must outlive the call).
struct CallBuilder {
  std::vector<TensorView> inputs, outputs;
  std::array<int32_t, kMaxOpAttrs> attrs{};
  CallBuilder& in(const HostTensor& t) {
    inputs.push_back(t.view());
    return *this;
  }
  CallBuilder& out(const HostTensor& t) {
    outputs.push_back(t.view());
    return *this;
  }
  CallBuilder& attr(int index, int32_t value) {
    attrs[static_cast<size_t>(index)] = value;
    return *this;
  }
  CallBuilder& attr_float(int index, float value) {
    std::memcpy(&attrs[static_cast<size_t>(index)], &value, sizeof value);
    return *this;
  }
  KernelCall call() const {
    KernelCall c;
    c.inputs = inputs.data();
    c.num_inputs = static_cast<int32_t>(inputs.size());
    c.outputs = outputs.data();
    c.num_outputs = static_cast<int32_t>(outputs.size());
    c.attrs = attrs.data();
    return c;
  }
  /// The same call with every activation data pointer cleared, as the planner queries it
  /// (constants listed in `keep_inputs` keep their data).
  KernelCall plan_call(std::vector<TensorView>* in_storage, std::vector<TensorView>* out_storage,
                       const std::vector<int>& keep_inputs = {}) const;
};

/// The single reference entry of (op, domain); fails the test when absent.
const KernelEntry& reference_entry(OpType op, KernelDomain domain);

/// The port (non-reference) entries of `list` this host runs, in preference order; the others
/// are printed by name as "[ NOT RUN  ]" (not gtest's SKIPPED marker, which ctest reads as a
/// skip of the whole test).
std::vector<const KernelEntry*> runnable_ports(const KernelList& list);

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_KERNEL_TEST_UTIL_H_
