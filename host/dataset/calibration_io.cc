#include "host/dataset/calibration_io.h"

#include <cmath>

#include <Eigen/SVD>

#include "deeptam/geometry/se3.h"

namespace deeptam {
namespace dataset {

namespace {

bool positive_int(double v, int* out) {
  if (!(v >= 1 && v <= 1 << 20) || v != std::floor(v)) return false;
  *out = static_cast<int>(v);
  return true;
}

// The single data line of an intrinsics file; an error when there is none or more than one.
bool single_line(TextFile* file, TextLine* line, const char* layout, std::string* error) {
  if (!file->next(line)) {
    *error = file->path() + ": no data line (expected `" + layout + "`)";
    return false;
  }
  TextLine extra;
  if (file->next(&extra)) {
    *error =
        file->error_at(extra.number, std::string("unexpected second data line (expected one `") +
                                         layout + "` line)");
    return false;
  }
  return true;
}

bool check_focal(const TextFile& file, const TextLine& line, const Calibration& c,
                 std::string* error) {
  if (!(c.fx > 0) || !(c.fy > 0)) {
    *error = file.error_at(line.number, "focal lengths must be positive");
    return false;
  }
  return true;
}

}  // namespace

Status read_tum_intrinsics(TextFile* file, Calibration* out, bool* has_size, std::string* error) {
  static const char kLayout[] = "fx fy cx cy depth_factor [width height]";
  TextLine line;
  if (!single_line(file, &line, kLayout, error)) return Status::kInvalidArgument;
  if (line.count != 5 && line.count != 7) {
    *error = file->error_at(line.number, "expected 5 or 7 fields (" + std::string(kLayout) +
                                             "), found " + std::to_string(line.count));
    return Status::kInvalidArgument;
  }
  double v[7] = {0, 0, 0, 0, 0, 0, 0};
  if (!parse_doubles(*file, line, 0, line.count, v, error)) return Status::kInvalidArgument;
  Calibration c;
  c.fx = v[0];
  c.fy = v[1];
  c.cx = v[2];
  c.cy = v[3];
  c.depth_factor = v[4];
  if (!check_focal(*file, line, c, error)) return Status::kInvalidArgument;
  if (!(c.depth_factor > 0)) {
    *error = file->error_at(line.number, "depth_factor must be positive");
    return Status::kInvalidArgument;
  }
  *has_size = line.count == 7;
  if (*has_size && (!positive_int(v[5], &c.width) || !positive_int(v[6], &c.height))) {
    *error = file->error_at(line.number, "width and height must be positive integers");
    return Status::kInvalidArgument;
  }
  *out = c;
  return Status::kOk;
}

Status read_tum_intrinsics(const std::string& path, Calibration* out, bool* has_size,
                           std::string* error) {
  TextFile f;
  DEEPTAM_RETURN_IF_ERROR(f.open(path, error));
  return read_tum_intrinsics(&f, out, has_size, error);
}

Status read_intrinsics_file(TextFile* file, double depth_factor, Calibration* out,
                            std::string* error) {
  static const char kLayout[] = "fx fy cx cy width height [k1 k2 p1 p2 k3]";
  TextLine line;
  if (!single_line(file, &line, kLayout, error)) return Status::kInvalidArgument;
  if (line.count < 6 || line.count > 11) {
    *error = file->error_at(line.number, "expected 6 to 11 fields (" + std::string(kLayout) +
                                             "), found " + std::to_string(line.count));
    return Status::kInvalidArgument;
  }
  double v[11] = {};
  if (!parse_doubles(*file, line, 0, line.count, v, error)) return Status::kInvalidArgument;
  Calibration c;
  c.fx = v[0];
  c.fy = v[1];
  c.cx = v[2];
  c.cy = v[3];
  if (!check_focal(*file, line, c, error)) return Status::kInvalidArgument;
  if (!positive_int(v[4], &c.width) || !positive_int(v[5], &c.height)) {
    *error = file->error_at(line.number, "width and height must be positive integers");
    return Status::kInvalidArgument;
  }
  c.num_distortion = line.count - 6;
  for (int i = 0; i < c.num_distortion; ++i) c.distortion[i] = v[6 + i];
  if (!(depth_factor > 0)) {
    *error = file->path() + ": depth factor must be positive";
    return Status::kInvalidArgument;
  }
  c.depth_factor = depth_factor;
  *out = c;
  return Status::kOk;
}

Status read_intrinsics_file(const std::string& path, double depth_factor, Calibration* out,
                            std::string* error) {
  TextFile f;
  DEEPTAM_RETURN_IF_ERROR(f.open(path, error));
  return read_intrinsics_file(&f, depth_factor, out, error);
}

Status read_camera_matrix(TextFile* file, Calibration* out, std::string* error) {
  double k[9];
  TextLine line;
  int row_line[3] = {0, 0, 0};
  for (int r = 0; r < 3; ++r) {
    if (!file->next(&line)) {
      *error = file->path() + ": expected 3 rows of 3 numbers (the 3x3 camera matrix), found " +
               std::to_string(r);
      return Status::kInvalidArgument;
    }
    if (line.count != 3) {
      *error =
          file->error_at(line.number, "expected 3 numbers, found " + std::to_string(line.count));
      return Status::kInvalidArgument;
    }
    if (!parse_doubles(*file, line, 0, 3, &k[3 * r], error)) return Status::kInvalidArgument;
    row_line[r] = line.number;
  }
  if (file->next(&line)) {
    *error = file->error_at(line.number, "unexpected data after the 3x3 camera matrix");
    return Status::kInvalidArgument;
  }
  if (k[1] != 0 || k[3] != 0) {
    *error =
        file->error_at(row_line[k[1] != 0 ? 0 : 1], "skew / off-diagonal terms are not supported");
    return Status::kInvalidArgument;
  }
  if (k[6] != 0 || k[7] != 0 || k[8] != 1) {
    *error = file->error_at(row_line[2], "the last row must be 0 0 1");
    return Status::kInvalidArgument;
  }
  Calibration c;
  c.fx = k[0];
  c.cx = k[2];
  c.fy = k[4];
  c.cy = k[5];
  if (!(c.fx > 0) || !(c.fy > 0)) {
    *error = file->path() + ": focal lengths must be positive";
    return Status::kInvalidArgument;
  }
  *out = c;
  return Status::kOk;
}

Status read_camera_matrix(const std::string& path, Calibration* out, std::string* error) {
  TextFile f;
  DEEPTAM_RETURN_IF_ERROR(f.open(path, error));
  return read_camera_matrix(&f, out, error);
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Status read_pose_matrix(TextFile* file, Eigen::Isometry3d* T_c2w, std::string* error) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  TextLine line;
  int rows = 0;
  int last = 0;
  while (file->next(&line)) {
    if (rows == 4) {
      *error = file->error_at(line.number, "unexpected data after the 4x4 pose matrix");
      return Status::kInvalidArgument;
    }
    if (line.count != 4) {
      *error =
          file->error_at(line.number, "expected 4 numbers, found " + std::to_string(line.count));
      return Status::kInvalidArgument;
    }
    double v[4];
    if (!parse_doubles(*file, line, 0, 4, v, error)) return Status::kInvalidArgument;
    for (int c = 0; c < 4; ++c) m(rows, c) = v[c];
    ++rows;
    last = line.number;
  }
  if (rows < 3) {
    *error = file->path() + ": expected a 4x4 matrix (4 rows of 4 numbers), found " +
             std::to_string(rows) + " rows";
    return Status::kInvalidArgument;
  }
  if (rows == 4 && (std::abs(m(3, 0)) > 1e-9 || std::abs(m(3, 1)) > 1e-9 ||
                    std::abs(m(3, 2)) > 1e-9 || std::abs(m(3, 3) - 1) > 1e-9)) {
    *error = file->error_at(last, "the last row must be 0 0 0 1");
    return Status::kInvalidArgument;
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  Eigen::Matrix3d checked = r;
  const geometry::PoseError pose_error = geometry::sanitize_rotation(&checked);
  if (pose_error != geometry::PoseError::kNone) {
    *error = file->path() +
             ": the rotation part is not a rotation: " + geometry::pose_error_message(pose_error);
    return Status::kInvalidArgument;
  }
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = nearest_rotation(r);
  t.translation() = m.topRightCorner<3, 1>();
  *T_c2w = t;
  return Status::kOk;
}

Status read_pose_matrix(const std::string& path, Eigen::Isometry3d* T_c2w, std::string* error) {
  TextFile f;
  DEEPTAM_RETURN_IF_ERROR(f.open(path, error));
  return read_pose_matrix(&f, T_c2w, error);
}

}  // namespace dataset
}  // namespace deeptam
