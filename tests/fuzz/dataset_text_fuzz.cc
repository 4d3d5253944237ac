// libFuzzer target: the text parsers of host/dataset on arbitrary bytes: TUM rgb.txt /
// depth.txt (read_index), associations.txt (read_associations), groundtruth.txt
// (read_tum_trajectory), intrinsics.txt (read_tum_intrinsics), the --intrinsics file
// (read_intrinsics_file), 7-Scenes camera-intrinsics.txt (read_camera_matrix) and
// frame-NNNNNN.pose.txt (read_pose_matrix), plus the --frames range parser. Every input is fed
// to every parser. Nothing may crash or read out of bounds; a rejection names the file (and
// line); an accepted result satisfies the parser's contract (sorted, finite, valid rotations).
// Built with DEEPTAM_BUILD_FUZZERS=ON (clang).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "host/dataset/calibration_io.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/text_file.h"
#include "host/dataset/trajectory.h"

namespace dataset = deeptam::dataset;
using deeptam::Status;

namespace {

const char kPath[] = "fuzz.txt";

void check_error(Status s, const std::string& error) {
  if (s == Status::kOk) return;
  if (s != Status::kInvalidArgument || error.compare(0, sizeof kPath - 1, kPath) != 0) std::abort();
}

bool is_rotation(const Eigen::Matrix3d& r) {
  return r.allFinite() &&
         (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 &&
         r.determinant() > 0;
}

void check_calibration(const deeptam::capture::Calibration& c) {
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.cx)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  dataset::TextFile f;
  std::string error;

  {
    f.assign(kPath, text);
    dataset::List<dataset::IndexLine> index;
    const Status s = dataset::read_index(&f, &index, &error);
    check_error(s, error);
    if (s == Status::kOk) {
      for (size_t i = 1; i < index.size(); ++i) {
        if (!(index[i].t > index[i - 1].t) || index[i].file.empty()) std::abort();
      }
    }
  }
  {
    f.assign(kPath, text);
    dataset::List<dataset::AssociationLine> assoc;
    const Status s = dataset::read_associations(&f, &assoc, &error);
    check_error(s, error);
    if (s == Status::kOk) {
      for (size_t i = 1; i < assoc.size(); ++i) {
        if (!(assoc[i].t_rgb > assoc[i - 1].t_rgb)) std::abort();
      }
    }
  }
  {
    f.assign(kPath, text);
    dataset::List<dataset::StampedPose> traj;
    const Status s = dataset::read_tum_trajectory(&f, &traj, &error);
    check_error(s, error);
    if (s == Status::kOk) {
      for (size_t i = 0; i < traj.size(); ++i) {
        if (i > 0 && !(traj[i].t > traj[i - 1].t)) std::abort();
        if (!traj[i].p.allFinite() || !(std::abs(traj[i].q.norm() - 1) < 1e-9)) std::abort();
        if (!is_rotation(traj[i].T_c2w().linear())) std::abort();
      }
      if (traj.size() > 1) {
        dataset::List<double> stamps;
        for (size_t i = 0; i < traj.size(); ++i) stamps.push_back(traj[i].t);
        dataset::List<dataset::Match> m;
        dataset::associate(stamps.data(), stamps.size(), stamps.data() + 1, stamps.size() - 1,
                           dataset::kTumMaxDifference, &m);
        if (m.size() > stamps.size() - 1) std::abort();
      }
    }
  }
  {
    f.assign(kPath, text);
    deeptam::capture::Calibration c;
    bool has_size = false;
    const Status s = dataset::read_tum_intrinsics(&f, &c, &has_size, &error);
    check_error(s, error);
    if (s == Status::kOk) {
      check_calibration(c);
      if (!(c.depth_factor > 0) || has_size != (c.width > 0 && c.height > 0)) std::abort();
    }
  }
  {
    f.assign(kPath, text);
    deeptam::capture::Calibration c;
    const Status s = dataset::read_intrinsics_file(&f, 5000.0, &c, &error);
    check_error(s, error);
    if (s == Status::kOk) {
      check_calibration(c);
      if (!c.valid() || c.num_distortion < 0 || c.num_distortion > 5) std::abort();
    }
  }
  {
    f.assign(kPath, text);
    deeptam::capture::Calibration c;
    const Status s = dataset::read_camera_matrix(&f, &c, &error);
    check_error(s, error);
    if (s == Status::kOk) check_calibration(c);
  }
  {
    f.assign(kPath, text);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    const Status s = dataset::read_pose_matrix(&f, &T, &error);
    check_error(s, error);
    if (s == Status::kOk && (!is_rotation(T.linear()) || !T.translation().allFinite())) {
      std::abort();
    }
  }
  if (size < 64) {
    dataset::FrameRange r;
    if (dataset::parse_frame_range(text, &r, &error)) {
      if (r.first < 0 || (r.last != -1 && r.last < r.first)) std::abort();
    }
  }
  return 0;
}
