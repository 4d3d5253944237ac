#include "host/eval/depth_eval.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace deeptam {
namespace eval {

DepthMetrics compute_depth_metrics(const float* depth, const float* depth_gt, size_t n) {
  DepthMetrics m;
  double se = 0, se2 = 0;
  for (size_t i = 0; i < n; ++i) {
    const double d = depth[i], g = depth_gt[i];
    if (!(std::isfinite(d) && std::isfinite(g) && d > 0 && g > 0)) continue;
    ++m.count;
    const double e = std::log(d) - std::log(g);
    se += e;
    se2 += e * e;
    m.l1_rel += std::fabs(d - g) / g;
    m.l1_inv += std::fabs(1.0 / d - 1.0 / g);
    m.l1 += std::fabs(d - g);
    m.rmse += (d - g) * (d - g);
    m.sq_rel += (d - g) * (d - g) / g;
    m.log10 += std::fabs(std::log10(d) - std::log10(g));
    const double r = std::max(d / g, g / d);
    m.delta1 += r < 1.25;
    m.delta2 += r < 1.25 * 1.25;
    m.delta3 += r < 1.25 * 1.25 * 1.25;
  }
  if (m.count == 0) return DepthMetrics{};
  const double c = static_cast<double>(m.count);
  m.sc_inv = std::sqrt(std::max(0.0, se2 / c - (se / c) * (se / c)));
  m.rmse_log = std::sqrt(se2 / c);
  m.l1_rel /= c;
  m.l1_inv /= c;
  m.l1 /= c;
  m.rmse = std::sqrt(m.rmse / c);
  m.sq_rel /= c;
  m.log10 /= c;
  m.delta1 /= c;
  m.delta2 /= c;
  m.delta3 /= c;
  return m;
}

DepthMetrics compute_inverse_depth_metrics(const float* inverse_depth,
                                           const float* inverse_depth_gt, size_t n) {
  std::vector<float> d(n), g(n);
  for (size_t p = 0; p < n; ++p) {  // metric depth; invalid -> 0 (skipped)
    const float a = inverse_depth[p], b = inverse_depth_gt[p];
    d[p] = std::isfinite(a) && a > 0 ? 1.0f / a : 0.0f;
    g[p] = std::isfinite(b) && b > 0 ? 1.0f / b : 0.0f;
  }
  return compute_depth_metrics(d.data(), g.data(), n);
}

DepthMetrics mean_depth_metrics(const DepthMetrics* maps, size_t n, int* used) {
  static constexpr double DepthMetrics::*kFields[] = {
      &DepthMetrics::sc_inv, &DepthMetrics::l1_rel,   &DepthMetrics::l1_inv, &DepthMetrics::l1,
      &DepthMetrics::rmse,   &DepthMetrics::rmse_log, &DepthMetrics::sq_rel, &DepthMetrics::log10,
      &DepthMetrics::delta1, &DepthMetrics::delta2,   &DepthMetrics::delta3};
  DepthMetrics mean;
  *used = 0;
  for (size_t i = 0; i < n; ++i) {
    if (maps[i].count == 0) continue;
    ++*used;
    mean.count += maps[i].count;
    for (double DepthMetrics::*f : kFields) mean.*f += maps[i].*f;
  }
  if (*used == 0) return mean;
  for (double DepthMetrics::*f : kFields) mean.*f /= *used;
  return mean;
}

}  // namespace eval
}  // namespace deeptam
