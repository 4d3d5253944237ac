#include "support/naive_conv.h"

#include <sstream>

namespace deeptam {
namespace test {

std::string ConvShape::describe() const {
  std::ostringstream s;
  s << (transposed ? "tconv" : "conv") << " n" << n << " in " << in_h << "x" << in_w << "x" << in_c
    << " k " << k_h << "x" << k_w << " s " << s_h << "x" << s_w << " pads t" << pad_top << " b"
    << pad_bottom << " l" << pad_left << " r" << pad_right << " out " << out_h << "x" << out_w
    << "x" << out_c;
  return s.str();
}

void tf_same_padding(int in, int k, int s, int* out, int* before, int* after) {
  *out = (in + s - 1) / s;
  int total = (*out - 1) * s + k - in;
  if (total < 0) total = 0;
  *before = total / 2;
  *after = total - *before;
}

namespace {

// Visits every (output index, input index, weight index) triple of the op.
template <typename F>
void for_each_tap(const ConvShape& s, F&& f) {
  for (int b = 0; b < s.n; ++b) {
    for (int o = 0; o < s.out_c; ++o) {
      for (int u = 0; u < s.k_h; ++u) {
        for (int v = 0; v < s.k_w; ++v) {
          if (!s.transposed) {
            for (int oy = 0; oy < s.out_h; ++oy) {
              for (int ox = 0; ox < s.out_w; ++ox) {
                const int iy = oy * s.s_h + u - s.pad_top, ix = ox * s.s_w + v - s.pad_left;
                if (iy < 0 || iy >= s.in_h || ix < 0 || ix >= s.in_w) continue;
                for (int c = 0; c < s.in_c; ++c) {
                  f(((static_cast<size_t>(b) * s.out_h + oy) * s.out_w + ox) * s.out_c + o,
                    ((static_cast<size_t>(b) * s.in_h + iy) * s.in_w + ix) * s.in_c + c,
                    ((static_cast<size_t>(o) * s.k_h + u) * s.k_w + v) * s.in_c + c, c);
                }
              }
            }
          } else {
            // Scatter: input (i, j) feeds output (s*i + u - pad_top, s*j + v - pad_left).
            for (int i = 0; i < s.in_h; ++i) {
              for (int j = 0; j < s.in_w; ++j) {
                const int oy = s.s_h * i + u - s.pad_top, ox = s.s_w * j + v - s.pad_left;
                if (oy < 0 || oy >= s.out_h || ox < 0 || ox >= s.out_w) continue;
                for (int c = 0; c < s.in_c; ++c) {
                  f(((static_cast<size_t>(b) * s.out_h + oy) * s.out_w + ox) * s.out_c + o,
                    ((static_cast<size_t>(b) * s.in_h + i) * s.in_w + j) * s.in_c + c,
                    ((static_cast<size_t>(o) * s.k_h + u) * s.k_w + v) * s.in_c + c, c);
                }
              }
            }
          }
        }
      }
    }
  }
}

}  // namespace

// bias, then y += w * x in for_each_tap's order, in T.
template <typename T>
std::vector<T> naive_conv_in(const ConvShape& s, const std::vector<T>& x, const std::vector<T>& w,
                             const std::vector<T>& b) {
  std::vector<T> y(static_cast<size_t>(s.n) * s.out_h * s.out_w * s.out_c);
  for (size_t i = 0; i < y.size(); ++i) y[i] = b[i % static_cast<size_t>(s.out_c)];
  for_each_tap(s, [&](size_t yi, size_t xi, size_t wi, int) { y[yi] += w[wi] * x[xi]; });
  return y;
}

std::vector<double> naive_conv_f64(const ConvShape& s, const std::vector<double>& x,
                                   const std::vector<double>& w, const std::vector<double>& b) {
  return naive_conv_in(s, x, w, b);
}

std::vector<float> naive_conv_f32_ordered(const ConvShape& s, const std::vector<float>& x,
                                          const std::vector<float>& w,
                                          const std::vector<float>& b) {
  return naive_conv_in(s, x, w, b);
}

std::vector<int64_t> naive_conv_acc(const ConvShape& s, const std::vector<int32_t>& x,
                                    const std::vector<int32_t>& zp_in,
                                    const std::vector<int32_t>& w,
                                    const std::vector<int64_t>& bias) {
  std::vector<int64_t> y(static_cast<size_t>(s.n) * s.out_h * s.out_w * s.out_c);
  for (size_t i = 0; i < y.size(); ++i) y[i] = bias[i % static_cast<size_t>(s.out_c)];
  for_each_tap(s, [&](size_t yi, size_t xi, size_t wi, int c) {
    y[yi] += int64_t{w[wi]} * (x[xi] - zp_in[static_cast<size_t>(c)]);
  });
  return y;
}

int64_t naive_round(int64_t acc, int32_t mult, int32_t shift) {
  // value = acc * mult / 2^total; result = floor(value + 1/2) = floor((2 acc mult + 2^total) /
  // 2^(total + 1)), with floor division of a possibly negative numerator.
  const int total = 31 - shift;
#if defined(__SIZEOF_INT128__)
  const __int128 num = static_cast<__int128>(acc) * mult * 2 + (static_cast<__int128>(1) << total);
  const __int128 den = static_cast<__int128>(1) << (total + 1);
  __int128 q = num / den;
  if ((num % den) != 0 && num < 0) q -= 1;
  return static_cast<int64_t>(q);
#else
  // 32-bit targets (armhf) have no __int128: the same floor division, halved, in int64
  // (|acc| < 2^31 and mult < 2^31, so acc * mult + 2^(total-1) stays below 2^63).
  const int64_t num = acc * mult + (int64_t{1} << (total - 1));
  const int64_t den = int64_t{1} << total;
  int64_t q = num / den;
  if ((num % den) != 0 && num < 0) q -= 1;
  return q;
#endif
}

int32_t naive_requant(int64_t acc, int32_t mult, int32_t shift, int32_t zp, int32_t qmin,
                      int32_t qmax) {
  int64_t q = naive_round(acc, mult, shift) + zp;
  if (q < qmin) q = qmin;
  if (q > qmax) q = qmax;
  return static_cast<int32_t>(q);
}

}  // namespace test
}  // namespace deeptam
