// Random conv2d / tconv2d cases for the kernel tests (docs/style.md 2.7 generator coverage) and
// runners that execute a KernelEntry on them and compare against tests/support/naive_conv.h.
#ifndef DEEPTAM_TESTS_SUPPORT_CONV_CASE_H_
#define DEEPTAM_TESTS_SUPPORT_CONV_CASE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "deeptam/kernel_abi.h"
#include "support/kernel_test_util.h"
#include "support/naive_conv.h"

namespace deeptam {
namespace test {

/// A random conv2d shape: sizes 1..9 and primes, k x 1 / 1 x k / k x k up to 9 (also larger
/// than the input), strides 1, 2, 4 per axis, TF SAME (asymmetric), VALID or random explicit
/// pads up to k - 1.
ConvShape random_conv_shape(Rng& rng, int max_channels = 17);
/// A random tconv2d shape: k up to 5, strides 1, 2, 4, pad_top/left up to k - 1, output sizes
/// around s * in (including the DeepTAM k4 s2 pad 1 out = 2 in case).
ConvShape random_tconv_shape(Rng& rng, int max_channels = 17);

/// Integer values of an s8 conv case, dense in logical order.
struct ConvS8Case {
  ConvShape shape;
  DType x_dtype = DType::kS8;
  bool zp_per_channel = false;
  std::vector<int32_t> zp_in;  ///< in_c entries (all equal when per tensor)
  std::vector<int32_t> x, w;
  std::vector<int64_t> bias;
  std::vector<int32_t> requant;  ///< out_c rows of (mult_pos, shift_pos, mult_neg, shift_neg)
  int32_t zp_out = 0;
  Activation activation = Activation::kNone;
  int32_t x_pixel_stride = 1, y_pixel_stride = 1;
  std::string describe() const;
};

/// Values covering zero points -128 / 127 (0 / 255 for u8), all-min / all-max inputs and
/// weights, multipliers at the range ends with shifts -31 and 30, dead channels, and biases that
/// bring the accumulators next to the int32 limits (without overflowing).
ConvS8Case random_conv_s8_case(Rng& rng, const ConvShape& shape);

/// The host tensors of a case and a call over them (conv2d_s8 / tconv2d_s8 contract: x, w,
/// bias, requant -> y; y starts as canaries). Not movable: the call points into the tensors.
struct ConvS8Tensors {
  explicit ConvS8Tensors(const ConvS8Case& c);
  ConvS8Tensors(const ConvS8Tensors&) = delete;
  ConvS8Tensors& operator=(const ConvS8Tensors&) = delete;
  HostTensor x, w, b, rq, y;
  CallBuilder cb;
};

/// Runs `kernel` (conv2d_s8 or tconv2d_s8 contract) on the case; every output byte must equal
/// the naive exact model; gaps between output pixels must stay untouched.
void check_conv_s8(const KernelEntry& kernel, const ConvS8Case& c);

/// Float case: random values, activation, leaky alpha; compared with the double model.
void check_conv_f32(const KernelEntry& kernel, Rng& rng, const ConvShape& shape);

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_CONV_CASE_H_
