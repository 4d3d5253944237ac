#include "host/eval/eval_json.h"

namespace deeptam {
namespace eval {

using io::json_number;

io::Json error_stats_json(const ErrorStats& s) {
  const bool any = s.count > 0;
  const auto v = [any](double x) { return any ? json_number(x) : io::Json(nullptr); };
  return {{"count", s.count}, {"rmse", v(s.rmse)}, {"mean", v(s.mean)}, {"median", v(s.median)},
          {"std", v(s.std)},  {"min", v(s.min)},   {"max", v(s.max)}};
}

io::Json rpe_json(const RpeResult& r) {
  return {{"pairs", r.trans.count},
          {"trans_m", error_stats_json(r.trans)},
          {"rot_deg", error_stats_json(r.rot_deg)}};
}

io::Json trajectory_json(const EvalResult& r, const EvalOptions& options) {
  io::Json rot = io::Json::array();
  for (int i = 0; i < 9; ++i) rot.push_back(json_number(r.ate.R(i / 3, i % 3)));
  io::Json ate = {
      {"pairs", r.ate.error.count},
      {"trans_m", error_stats_json(r.ate.error)},
      {"R", std::move(rot)},
      {"t", {json_number(r.ate.t.x()), json_number(r.ate.t.y()), json_number(r.ate.t.z())}}};
  return {{"gt_poses", r.gt_poses},
          {"est_poses", r.est_poses},
          {"max_difference_s", json_number(options.max_difference)},
          {"ate", std::move(ate)},
          {"rpe_1frame", rpe_json(r.rpe_frame)},
          {"rpe_delta_s", json_number(options.rpe_delta_s)},
          {"rpe_1s", rpe_json(r.rpe_second)},
          {"drift_m_per_s",
           r.rpe_second.trans.count ? json_number(r.drift_m_per_s) : io::Json(nullptr)}};
}

io::Json depth_metrics_json(const DepthMetrics& m) {
  return {{"pixels", m.count},
          {"sc_inv", json_number(m.sc_inv)},
          {"l1_rel", json_number(m.l1_rel)},
          {"l1_inv", json_number(m.l1_inv)},
          {"l1", json_number(m.l1)},
          {"rmse", json_number(m.rmse)},
          {"rmse_log", json_number(m.rmse_log)},
          {"sq_rel", json_number(m.sq_rel)},
          {"log10", json_number(m.log10)},
          {"delta1", json_number(m.delta1)},
          {"delta2", json_number(m.delta2)},
          {"delta3", json_number(m.delta3)}};
}

}  // namespace eval
}  // namespace deeptam
