// Trajectory evaluation with the TUM RGB-D benchmark definitions (evaluate_ate.py,
// evaluate_rpe.py; docs/design.md 10.1). docs/datasets.md gives the formulas.
#ifndef DEEPTAM_HOST_EVAL_TRAJECTORY_EVAL_H_
#define DEEPTAM_HOST_EVAL_TRAJECTORY_EVAL_H_

#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/dataset/trajectory.h"

namespace deeptam {
namespace eval {

using dataset::List;
using dataset::StampedPose;

struct EvalOptions {
  double max_difference =
      dataset::kTumMaxDifference;  ///< ATE association limit, seconds (strict <)
  double rpe_delta_s = 1.0;        ///< the time delta of the "per second" RPE
};

/// Summary statistics of a set of errors (numpy conventions: median of an even count is the
/// mean of the two middle values, std is the population std).
struct ErrorStats {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
};

/// ATE: positions of associated (gt, est) pairs, est rigidly aligned to gt (Horn, no scale).
struct AteResult {
  ErrorStats error;                                 ///< metres
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< est -> gt alignment
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  List<double> stamp;                     ///< gt stamp of each pair
  List<Eigen::Vector3d> gt, est_aligned;  ///< positions of each pair
  List<double> per_pair;                  ///< |R est + t - gt|
};

/// RPE over pairs (i, j) of estimated frames; E = (P_j^-1 P_i)^-1 (Q_j^-1 Q_i).
struct RpeResult {
  ErrorStats trans;    ///< metres
  ErrorStats rot_deg;  ///< degrees
  List<double> stamp;  ///< est stamp i of each pair
  List<double> trans_err, rot_err_deg;
};

struct EvalResult {
  size_t gt_poses = 0, est_poses = 0;
  AteResult ate;
  RpeResult rpe_frame;   ///< 1-frame delta
  RpeResult rpe_second;  ///< rpe_delta_s delta by timestamps
  /// DeepTAM's "drift per second" (docs/design.md 10.1): the translational RMSE of rpe_second
  /// divided by rpe_delta_s, m/s (for the default 1 s, exactly that RMSE).
  double drift_m_per_s = 0;
};

/// Evaluates `est` against `gt` (both camera-to-world, sorted by stamp, as read by
/// read_tum_trajectory). kInvalidArgument with *error when fewer than 2 gt poses or no
/// timestamps associate. RPE sets with no pair have count 0.
Status evaluate_trajectory(const List<StampedPose>& gt, const List<StampedPose>& est,
                           const EvalOptions& options, EvalResult* out, std::string* error);

/// TUM evaluate_rpe.py find_closest_index (binary search; the first strictly closer element
/// met on the search path wins). `sorted` must be ascending and non-empty.
size_t find_closest_index(const double* sorted, size_t n, double t);

/// Statistics of n values (count 0 -> all zero).
ErrorStats error_stats(const double* v, size_t n);

/// Rotation angle of R in radians, atan2(|vee(R - R^T)| / 2, (trace R - 1) / 2): the TUM
/// arccos((trace R - 1) / 2), without its loss of precision near 0.
double rotation_angle(const Eigen::Matrix3d& r);

}  // namespace eval
}  // namespace deeptam

#endif  // DEEPTAM_HOST_EVAL_TRAJECTORY_EVAL_H_
