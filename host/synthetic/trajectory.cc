// Trajectory generation: Catmull-Rom splines through free-space control points (positions and
// yaw/pitch/roll), time-scaled so the path never exceeds the scene's speed limits.
#include "host/synthetic/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "host/synthetic/portable_math.h"
#include "host/synthetic/rng.h"
#include "host/synthetic/rotation.h"

namespace deeptam {
namespace synthetic {

using Eigen::Matrix3d;
using Eigen::Vector3d;

const char* trajectory_kind_name(TrajectoryKind k) {
  switch (k) {
    case TrajectoryKind::kMixed:
      return "mixed";
    case TrajectoryKind::kHandheld:
      return "handheld";
    case TrajectoryKind::kRotation:
      return "rotation";
    case TrajectoryKind::kForward:
      return "forward";
    case TrajectoryKind::kShake:
      return "shake";
    case TrajectoryKind::kStill:
      return "still";
  }
  return "?";
}

bool parse_trajectory_kind(const char* name, TrajectoryKind* out) {
  for (int i = 0; i <= static_cast<int>(TrajectoryKind::kStill); ++i) {
    const auto k = static_cast<TrajectoryKind>(i);
    if (!std::strcmp(name, trajectory_kind_name(k))) {
      *out = k;
      return true;
    }
  }
  return false;
}

namespace {

Vector3d catmull_rom(const Vector3d& p0, const Vector3d& p1, const Vector3d& p2, const Vector3d& p3,
                     double u) {
  const double u2 = u * u, u3 = u2 * u;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * u + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u3);
}

class Spline {
 public:
  void add(const Vector3d& p) { pts_.push_back(p); }
  int size() const { return static_cast<int>(pts_.size()); }
  const Vector3d& at(int i) const {
    return pts_[static_cast<size_t>(std::clamp(i, 0, size() - 1))];
  }
  Vector3d& last() { return pts_.back(); }
  // s in [0, size-1].
  Vector3d eval(double s) const {
    if (size() == 1) return at(0);
    int i = static_cast<int>(std::floor(s));
    i = std::clamp(i, 0, size() - 2);
    const double u = s - i;
    return catmull_rom(at(i - 1), at(i), at(i + 1), at(i + 2), u);
  }

 private:
  SetupList<Vector3d> pts_;
};

// Camera-to-world rotation looking along yaw/pitch (world z up), rolled about the view axis.
Matrix3d look_rotation(const Vector3d& ypr) {
  const double y = ypr.x(), p = ypr.y(), r = ypr.z();
  const Vector3d f(portable::cos(p) * portable::cos(y), portable::cos(p) * portable::sin(y),
                   portable::sin(p));
  const Vector3d right = f.cross(Vector3d::UnitZ()).normalized();
  const Vector3d down = f.cross(right);
  const double c = portable::cos(r), s = portable::sin(r);
  Matrix3d R;
  R.col(0) = c * right + s * down;
  R.col(1) = -s * right + c * down;
  R.col(2) = f;
  return R;
}

double angle_between(const Matrix3d& a, const Matrix3d& b) {
  const double tr = (a.transpose() * b).trace();
  return portable::acos(std::clamp((tr - 1.0) * 0.5, -1.0, 1.0));
}

struct Shake {
  double amp_rot[3][3] = {};  // [axis][component] radians
  double amp_pos[3][3] = {};  // metres
  double freq[3][3] = {};
  double phase[3][3] = {};
  Vector3d rot(double t) const {
    Vector3d w = Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < 3; ++k)
        w[a] += amp_rot[a][k] * portable::sin(2 * M_PI * freq[a][k] * t + phase[a][k]);
    return w;
  }
  Vector3d pos(double t) const {
    Vector3d w = Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < 3; ++k)
        w[a] += amp_pos[a][k] * portable::sin(2 * M_PI * freq[a][k] * t + phase[a][k] + 1.0);
    return w;
  }
};

}  // namespace

void generate_trajectory(uint64_t seed, const Scene& scene, const TrajectoryParams& params,
                         int frames, Trajectory* out) {
  Pcg32 rng(seed, 0x7A1Eu);
  TrajectoryKind kind = params.kind;
  if (kind == TrajectoryKind::kMixed) {
    const double r = rng.uniform();
    kind = r < 0.5     ? TrajectoryKind::kHandheld
           : r < 0.667 ? TrajectoryKind::kRotation
           : r < 0.833 ? TrajectoryKind::kForward
                       : TrajectoryKind::kShake;
  } else {
    rng.uniform();  // keep the stream aligned with kMixed
  }
  out->kind = kind;
  const double v_share = rng.uniform(0.05, 1.0), w_share = rng.uniform(0.05, 1.0);
  const double v_lim = params.max_speed * (params.exact_limits ? 1.0 : v_share);
  const double w_lim =
      params.max_angular_deg * M_PI / 180.0 * (params.exact_limits ? 1.0 : w_share);
  out->speed_limit = v_lim;
  out->angular_limit_deg = w_lim * 180.0 / M_PI;

  // Shake budget: a share of the limits goes to high-frequency shake, the rest to the path.
  Shake shake;
  const double share = std::min(0.5, params.shake * (kind == TrajectoryKind::kShake ? 0.5 : 0.12));
  const double w_shake = share * w_lim, v_shake = share * v_lim;
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < 3; ++k) {
      shake.freq[a][k] = rng.uniform(1.0, 9.0);
      shake.phase[a][k] = rng.uniform(0, 2 * M_PI);
      // Each term's peak rate is amp * 2 pi f; 9 terms bounded by budget / (3 sqrt 3) each keep
      // the norm of the total under the budget.
      const double omega = 2 * M_PI * shake.freq[a][k];
      shake.amp_rot[a][k] = rng.uniform(0.3, 1.0) * w_shake / (3 * std::sqrt(3.0)) / omega;
      shake.amp_pos[a][k] = rng.uniform(0.3, 1.0) * v_shake / (3 * std::sqrt(3.0)) / omega;
    }
  const double v_path = v_lim - v_shake, w_path = w_lim - w_shake;

  const Aabb& room = scene.room;
  const double zmax = std::max(0.6, std::min(2.0, room.hi.z() - 0.4));
  auto free_point = [&](Vector3d* p) {
    for (int t = 0; t < 200; ++t) {
      const double qz = rng.uniform(0.5, zmax);
      const double qy = rng.uniform(room.lo.y() + 0.4, room.hi.y() - 0.4);
      const double qx = rng.uniform(room.lo.x() + 0.4, room.hi.x() - 0.4);
      const Vector3d q(qx, qy, qz);
      if (scene.is_free(q, 0.35)) {
        *p = q;
        return;
      }
    }
    *p = 0.5 * (room.lo + room.hi);
  };

  Spline pos, ang;
  const double duration = std::max(1, frames) / params.fps;
  Vector3d p0;
  free_point(&p0);
  pos.add(p0);
  double yaw = rng.uniform(0, 2 * M_PI);
  auto next_angles = [&](double yaw_now) {
    const double pitch = rng.uniform(-0.7, 0.35);
    const double roll = 0.12 * rng.gauss() * (kind == TrajectoryKind::kForward ? 0.3 : 1.0);
    return Vector3d(yaw_now, pitch, roll);
  };
  // Handheld cameras look at things: an object (70 %) or a random point of the room.
  auto look_at = [&](const Vector3d& from, double yaw_prev) {
    Vector3d target;
    if (scene.obstacle_count() > 0 && rng.chance(0.7)) {
      const Aabb& b = scene.obstacle(rng.below(scene.obstacle_count()));
      target = 0.5 * (b.lo + b.hi);
    } else {
      const double tz = rng.uniform(0.0, room.hi.z());
      const double ty = rng.uniform(room.lo.y(), room.hi.y());
      const double tx = rng.uniform(room.lo.x(), room.hi.x());
      target = Vector3d(tx, ty, tz);
    }
    const Vector3d d = target - from;
    const double horiz = std::max(0.3, portable::hypot(d.x(), d.y()));
    double y = portable::atan2(d.y(), d.x()) + 0.2 * rng.gauss();
    while (y - yaw_prev > M_PI) y -= 2 * M_PI;
    while (y - yaw_prev < -M_PI) y += 2 * M_PI;
    const double pitch = std::clamp(portable::atan2(d.z(), horiz) + 0.15 * rng.gauss(), -1.0, 0.5);
    return Vector3d(y, pitch, 0.1 * rng.gauss());
  };
  {
    const Vector3d a0 = look_at(p0, yaw);
    yaw = a0.x();
    ang.add(a0);
  }

  double rate = 1.0;
  for (int round = 0; round < 12; ++round) {
    // Extend until the path is long enough at the current rate.
    const int target = std::max(4, round == 0 ? 6 : pos.size() * 2);
    while (pos.size() < target && pos.size() < 4000) {
      Vector3d p = pos.last();
      if (kind != TrajectoryKind::kRotation) {
        for (int tries = 0; tries < 30; ++tries) {
          Vector3d q;
          if (kind == TrajectoryKind::kForward) {
            // Step ~0.6-1.5 m along the current heading, turning gently.
            const double h = yaw + 0.5 * rng.gauss();
            const double step = rng.uniform(0.6, 1.5);
            q = pos.last() + step * Vector3d(portable::cos(h), portable::sin(h), 0.1 * rng.gauss());
            q.z() = std::clamp(q.z(), 0.5, zmax);
            if (!scene.is_free(q, 0.35)) {
              const double turn = rng.uniform(0.8, 2.5);
              yaw += turn * (rng.chance(0.5) ? 1 : -1);
              continue;
            }
          } else {
            free_point(&q);
            if ((q - pos.last()).norm() > 3.0) q = pos.last() + (q - pos.last()).normalized() * 3.0;
          }
          bool ok = true;
          for (int k = 1; k <= 10 && ok; ++k)
            ok = scene.is_free(pos.last() + (q - pos.last()) * (k / 10.0), 0.3);
          if (ok || tries == 29) {
            p = q;
            break;
          }
        }
      }
      if (kind == TrajectoryKind::kForward) {
        const Vector3d d = p - pos.last();
        double h = portable::atan2(d.y(), d.x());
        while (h - yaw > M_PI) h -= 2 * M_PI;
        while (h - yaw < -M_PI) h += 2 * M_PI;
        yaw = h;
        Vector3d a = next_angles(yaw + 0.15 * rng.gauss());
        a.y() = 0.15 * rng.gauss();
        ang.add(a);
      } else {
        const Vector3d a = look_at(p, yaw);
        yaw = a.x();
        ang.add(a);
      }
      pos.add(p);
    }
    // Speed along the spline parameter; the rate (parameter units per second) keeps the fastest
    // point under the limits.
    double vmax = 1e-9, wmax = 1e-9;
    const int per = 24;
    const double ds = 1.0 / per;
    for (int i = 0; i < (pos.size() - 1) * per; ++i) {
      const double s = i * ds;
      vmax = std::max(vmax, (pos.eval(s + ds) - pos.eval(s)).norm() / ds);
      wmax = std::max(
          wmax, angle_between(look_rotation(ang.eval(s)), look_rotation(ang.eval(s + ds))) / ds);
    }
    rate = std::min(v_path / vmax, w_path / wmax);
    if ((pos.size() - 1) / rate >= duration || pos.size() >= 4000) break;
  }

  // Auto-exposure: a slow, smooth gain wander.
  double ef[3], ep[3], ea[3];
  for (int k = 0; k < 3; ++k) {
    ef[k] = rng.uniform(0.05, 0.5);
    ep[k] = rng.uniform(0, 2 * M_PI);
    ea[k] = params.exposure_variation * rng.uniform(0.3, 1.0) / std::sqrt(1.5);
  }
  const double gain0 = portable::exp(params.exposure_variation * rng.gauss());

  out->c2w.resize(static_cast<size_t>(frames));
  out->timestamp.resize(static_cast<size_t>(frames));
  out->exposure.resize(static_cast<size_t>(frames));
  const bool still = kind == TrajectoryKind::kStill;  // the first pose, without shake
  for (int i = 0; i < frames; ++i) {
    const double t = i / params.fps;
    const double s = still ? 0.0 : std::min(t * rate, pos.size() - 1.0);
    const Vector3d sr = still ? Vector3d::Zero() : Vector3d(shake.rot(t));
    const double th = sr.norm();
    Matrix3d R = look_rotation(ang.eval(s));
    if (th > 0) R = R * rotation_about(th, sr / th);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() =
        pos.eval(s) +
        (kind == TrajectoryKind::kRotation || still ? Vector3d::Zero() : Vector3d(shake.pos(t)));
    out->c2w[static_cast<size_t>(i)] = T;
    out->timestamp[static_cast<size_t>(i)] = t;
    double e = 0;
    for (int k = 0; k < 3; ++k) e += ea[k] * portable::sin(2 * M_PI * ef[k] * t + ep[k]);
    out->exposure[static_cast<size_t>(i)] = static_cast<float>(gain0 * portable::exp(e));
  }
}

}  // namespace synthetic
}  // namespace deeptam
