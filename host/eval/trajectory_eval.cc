#include "host/eval/trajectory_eval.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

#include "host/synthetic/heap_array.h"

namespace deeptam {
namespace eval {

using dataset::associate;
using dataset::Match;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The RPE pairs of evaluate_rpe.py with --fixed_delta: for each i, j = the index closest to
// index[i] + delta, kept unless j is the last index (the TUM tool's rule, which also drops the
// final pair); then the pair's gt poses are the closest gt stamps, rejected when more than twice
// the median gt interval away.
void rpe(const List<StampedPose>& gt, const List<StampedPose>& est, const double* index,
         double delta, double gt_max_dt, const List<double>& gt_stamps, RpeResult* out) {
  const size_t n = est.size();
  for (size_t i = 0; i < n; ++i) {
    const size_t j = find_closest_index(index, n, index[i] + delta);
    if (j == n - 1) continue;
    const size_t g0 = find_closest_index(gt_stamps.data(), gt_stamps.size(), est[i].t);
    const size_t g1 = find_closest_index(gt_stamps.data(), gt_stamps.size(), est[j].t);
    if (std::abs(gt_stamps[g0] - est[i].t) > gt_max_dt ||
        std::abs(gt_stamps[g1] - est[j].t) > gt_max_dt) {
      continue;
    }
    const Eigen::Isometry3d de = est[j].T_c2w().inverse() * est[i].T_c2w();
    const Eigen::Isometry3d dg = gt[g1].T_c2w().inverse() * gt[g0].T_c2w();
    const Eigen::Isometry3d e = de.inverse() * dg;
    out->stamp.push_back(est[i].t);
    out->trans_err.push_back(e.translation().norm());
    out->rot_err_deg.push_back(rotation_angle(e.linear()) * 180.0 / kPi);
  }
  out->trans = error_stats(out->trans_err.data(), out->trans_err.size());
  out->rot_deg = error_stats(out->rot_err_deg.data(), out->rot_err_deg.size());
}

}  // namespace

size_t find_closest_index(const double* sorted, size_t n, double t) {
  size_t begin = 0, end = n, best = 0;
  double diff = std::abs(sorted[0] - t);
  while (begin < end) {
    const size_t mid = (begin + end) / 2;
    if (std::abs(sorted[mid] - t) < diff) {
      diff = std::abs(sorted[mid] - t);
      best = mid;
    }
    if (t == sorted[mid]) return mid;
    if (sorted[mid] > t) {
      end = mid;
    } else {
      begin = mid + 1;
    }
  }
  return best;
}

ErrorStats error_stats(const double* v, size_t n) {
  ErrorStats s;
  s.count = n;
  if (n == 0) return s;
  double sum = 0, sq = 0;
  s.min = v[0];
  s.max = v[0];
  for (size_t i = 0; i < n; ++i) {
    sum += v[i];
    sq += v[i] * v[i];
    s.min = std::min(s.min, v[i]);
    s.max = std::max(s.max, v[i]);
  }
  const double dn = static_cast<double>(n);
  s.mean = sum / dn;
  s.rmse = std::sqrt(sq / dn);
  double var = 0;
  for (size_t i = 0; i < n; ++i) var += (v[i] - s.mean) * (v[i] - s.mean);
  s.std = std::sqrt(var / dn);
  synthetic::HeapArray<double> sorted(n);
  std::copy(v, v + n, sorted.data());
  std::sort(sorted.begin(), sorted.end());
  s.median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  return s;
}

double rotation_angle(const Eigen::Matrix3d& r) {
  const Eigen::Vector3d w(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  return std::atan2(0.5 * w.norm(), 0.5 * (r.trace() - 1.0));
}

Status evaluate_trajectory(const List<StampedPose>& gt, const List<StampedPose>& est,
                           const EvalOptions& options, EvalResult* out, std::string* error) {
  *out = EvalResult();
  out->gt_poses = gt.size();
  out->est_poses = est.size();
  if (gt.size() < 2 || est.size() < 1) {
    *error = "need at least 2 ground-truth poses and 1 estimated pose";
    return Status::kInvalidArgument;
  }
  List<double> tg, te;
  for (size_t i = 0; i < gt.size(); ++i) tg.push_back(gt[i].t);
  for (size_t i = 0; i < est.size(); ++i) te.push_back(est[i].t);

  // ATE (evaluate_ate.py): associate, align est to gt (Horn / Umeyama without scale).
  List<Match> m;
  associate(tg.data(), tg.size(), te.data(), te.size(), options.max_difference, &m);
  if (m.size() == 0) {
    *error = "no estimated timestamp is within " + std::to_string(options.max_difference) +
             " s of a ground-truth timestamp";
    return Status::kInvalidArgument;
  }
  AteResult& ate = out->ate;
  Eigen::Vector3d mg = Eigen::Vector3d::Zero(), me = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < m.size(); ++k) {
    mg += gt[m[k].a].p;
    me += est[m[k].b].p;
  }
  mg /= static_cast<double>(m.size());
  me /= static_cast<double>(m.size());
  Eigen::Matrix3d w = Eigen::Matrix3d::Zero();  // sum (est - me)(gt - mg)^T
  for (size_t k = 0; k < m.size(); ++k) w += (est[m[k].b].p - me) * (gt[m[k].a].p - mg).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(w.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2, 2) = -1;
  ate.R = svd.matrixU() * s * svd.matrixV().transpose();
  ate.t = mg - ate.R * me;
  for (size_t k = 0; k < m.size(); ++k) {
    const Eigen::Vector3d a = ate.R * est[m[k].b].p + ate.t;
    ate.stamp.push_back(gt[m[k].a].t);
    ate.gt.push_back(gt[m[k].a].p);
    ate.est_aligned.push_back(a);
    ate.per_pair.push_back((a - gt[m[k].a].p).norm());
  }
  ate.error = error_stats(ate.per_pair.data(), ate.per_pair.size());

  // RPE (evaluate_rpe.py --fixed_delta).
  List<double> gaps;
  for (size_t i = 1; i < tg.size(); ++i) gaps.push_back(tg[i] - tg[i - 1]);
  const double gt_max_dt = 2.0 * error_stats(gaps.data(), gaps.size()).median;
  List<double> frame_index;
  for (size_t i = 0; i < est.size(); ++i) frame_index.push_back(static_cast<double>(i));
  rpe(gt, est, frame_index.data(), 1.0, gt_max_dt, tg, &out->rpe_frame);
  rpe(gt, est, te.data(), options.rpe_delta_s, gt_max_dt, tg, &out->rpe_second);
  out->drift_m_per_s = out->rpe_second.trans.rmse / options.rpe_delta_s;
  return Status::kOk;
}

}  // namespace eval
}  // namespace deeptam
