// Naive, independent references for the conv-family kernel tests: double-precision conv2d,
// tconv2d (scatter form) and fc, exact integer accumulators, and the requantization rule
// re-derived with 128-bit floor division (no code shared with lib/kernels).
#ifndef DEEPTAM_TESTS_SUPPORT_NAIVE_CONV_H_
#define DEEPTAM_TESTS_SUPPORT_NAIVE_CONV_H_

#include <cstdint>
#include <string>
#include <vector>

namespace deeptam {
namespace test {

/// Geometry of a conv2d / tconv2d test case. Tensors are dense vectors in logical order:
/// x [n, in_h, in_w, in_c], w [out_c, k_h, k_w, in_c], y [n, out_h, out_w, out_c].
struct ConvShape {
  int n = 1, in_h = 1, in_w = 1, in_c = 1, out_c = 1;
  int k_h = 1, k_w = 1, s_h = 1, s_w = 1;
  int pad_top = 0, pad_bottom = 0, pad_left = 0, pad_right = 0;
  int out_h = 1, out_w = 1;
  bool transposed = false;
  std::string describe() const;
};

/// TF "SAME" on one axis (docs/design.md §3.1): out = ceil(in / s), p_total = max((out - 1) s
/// + k - in, 0), before = floor(p_total / 2), after = the rest.
void tf_same_padding(int in, int k, int s, int* out, int* before, int* after);

/// Pre-activation outputs in double (bias added). Transposed shapes use the scatter formula.
std::vector<double> naive_conv_f64(const ConvShape& s, const std::vector<double>& x,
                                   const std::vector<double>& w, const std::vector<double>& b);
/// The f32 reference kernels' documented sum, serially in float: bias, then for each output
/// the taps u, v, c ascending (for_each_tap visits them so); no activation.
std::vector<float> naive_conv_f32_ordered(const ConvShape& s, const std::vector<float>& x,
                                          const std::vector<float>& w, const std::vector<float>& b);

/// Exact accumulators: bias[o] + sum w * (x - zp_in[c]) (zp_in has in_c entries).
std::vector<int64_t> naive_conv_acc(const ConvShape& s, const std::vector<int32_t>& x,
                                    const std::vector<int32_t>& zp_in,
                                    const std::vector<int32_t>& w,
                                    const std::vector<int64_t>& bias);

/// floor(acc * mult / 2^(31 - shift) + 1/2), computed with 128-bit integers and floor division.
int64_t naive_round(int64_t acc, int32_t mult, int32_t shift);
/// naive_round + zp, clamped to [qmin, qmax].
int32_t naive_requant(int64_t acc, int32_t mult, int32_t shift, int32_t zp, int32_t qmin,
                      int32_t qmax);

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_NAIVE_CONV_H_
