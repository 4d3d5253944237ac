#include "support/kernel_test_util.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "deeptam/dispatch.h"
#include "lib/kernels/reference_kernels.h"

namespace deeptam {
namespace test {

uint64_t test_seed() {
  static const uint64_t seed = [] {
    const char* env = std::getenv("DEEPTAM_TEST_SEED");
    if (env != nullptr && *env != '\0')
      return static_cast<uint64_t>(std::strtoull(env, nullptr, 0));
    std::random_device rd;
    return (static_cast<uint64_t>(rd()) << 32) ^ rd();
  }();
  return seed;
}

std::string seed_message(uint64_t seed) {
  std::ostringstream s;
  s << "seed " << seed << " (replay: DEEPTAM_TEST_SEED=" << seed << ")";
  return s.str();
}

int iterations(int base) {
  const char* env = std::getenv("DEEPTAM_TEST_ITERATIONS");
  const int scale = env != nullptr ? std::max(1, std::atoi(env)) : 1;
  return base * scale;
}

HostTensor::HostTensor(DType dtype, int32_t n, int32_t h, int32_t w, int32_t c,
                       int32_t pixel_stride) {
  view_.dtype = dtype;
  view_.n = n;
  view_.h = h;
  view_.w = w;
  view_.c = c;
  view_.pixel_stride = pixel_stride > 0 ? pixel_stride : c;
  const size_t bytes =
      static_cast<size_t>(int64_t{n} * h * w * view_.pixel_stride) * dtype_size(dtype) + 64;
  bytes_.assign(bytes, kCanary);
  view_.data = bytes_.data();
}

void HostTensor::set_quant(float scale, int32_t zero_point) {
  set_quant(std::vector<float>{scale}, std::vector<int32_t>{zero_point}, 0);
}

void HostTensor::set_quant(std::vector<float> scales, std::vector<int32_t> zero_points,
                           int32_t axis) {
  scales_ = std::move(scales);
  zero_points_ = std::move(zero_points);
  view_.quant.scale = scales_.data();
  view_.quant.zero_point = zero_points_.data();
  view_.quant.count = static_cast<int32_t>(scales_.size());
  view_.quant.axis = axis;
}

bool HostTensor::canaries_intact() const {
  const size_t es = dtype_size(view_.dtype);
  std::vector<bool> is_element(bytes_.size(), false);
  const int64_t pixels = int64_t{view_.n} * view_.h * view_.w;
  for (int64_t p = 0; p < pixels; ++p) {
    const size_t start = static_cast<size_t>(p * view_.pixel_stride) * es;
    for (size_t b = 0; b < static_cast<size_t>(view_.c) * es; ++b) is_element[start + b] = true;
  }
  for (size_t i = 0; i < bytes_.size(); ++i) {
    if (!is_element[i] && bytes_[i] != kCanary) return false;
  }
  return true;
}

KernelCall CallBuilder::plan_call(std::vector<TensorView>* in_storage,
                                  std::vector<TensorView>* out_storage,
                                  const std::vector<int>& keep_inputs) const {
  *in_storage = inputs;
  *out_storage = outputs;
  for (size_t i = 0; i < in_storage->size(); ++i) {
    if (std::find(keep_inputs.begin(), keep_inputs.end(), static_cast<int>(i)) ==
        keep_inputs.end()) {
      (*in_storage)[i].data = nullptr;
    }
  }
  for (TensorView& v : *out_storage) v.data = nullptr;
  KernelCall c = call();
  c.inputs = in_storage->data();
  c.outputs = out_storage->data();
  return c;
}

const KernelEntry& reference_entry(OpType op, KernelDomain domain) {
  const KernelList list = reference_kernels(op, domain);
  EXPECT_EQ(list.count, 1) << op_type_name(op);
  static const KernelEntry kNone = {"none", Isa::kReference, nullptr, nullptr, nullptr};
  return list.count >= 1 ? list.entries[0] : kNone;
}

std::vector<const KernelEntry*> runnable_ports(const KernelList& list) {
  std::vector<const KernelEntry*> out;
  for (int32_t i = 0; i < list.count; ++i) {
    const KernelEntry& e = list.entries[i];
    if (e.isa == Isa::kReference) continue;
    if (default_kernels().runnable.contains(e.isa)) {
      out.push_back(&e);
    } else {
      std::printf("[ NOT RUN  ] %s (host lacks %s)\n", e.name, isa_name(e.isa));
    }
  }
  return out;
}

}  // namespace test
}  // namespace deeptam
