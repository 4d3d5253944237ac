// The JSON of the evaluation results (`deeptam eval traj --json`, `deeptam eval depth --json`):
// full double precision, null for a figure without pairs or not finite.
#ifndef DEEPTAM_HOST_EVAL_EVAL_JSON_H_
#define DEEPTAM_HOST_EVAL_EVAL_JSON_H_

#include "host/eval/depth_eval.h"
#include "host/eval/trajectory_eval.h"
#include "host/io/json_out.h"

namespace deeptam {
namespace eval {

/// {"count", "rmse", "mean", "median", "std", "min", "max"}; all but count null when count is 0.
io::Json error_stats_json(const ErrorStats& s);

/// {"pairs", "trans_m": error_stats_json, "rot_deg": error_stats_json}.
io::Json rpe_json(const RpeResult& r);

/// The document of `deeptam eval traj --json`: pose counts, ATE (with the alignment R, t), the
/// two RPEs and the drift (null without 1-second pairs).
io::Json trajectory_json(const EvalResult& r, const EvalOptions& options);

/// {"pixels", "sc_inv", "l1_rel", "l1_inv", "l1", "rmse", "rmse_log", "sq_rel", "log10",
/// "delta1", "delta2", "delta3"}.
io::Json depth_metrics_json(const DepthMetrics& m);

}  // namespace eval
}  // namespace deeptam

#endif  // DEEPTAM_HOST_EVAL_EVAL_JSON_H_
