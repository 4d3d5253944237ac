// TUM trajectory files (`timestamp tx ty tz qx qy qz qw`, camera-to-world) and the timestamp
// association of the TUM RGB-D tools (associate.py).
#ifndef DEEPTAM_HOST_DATASET_TRAJECTORY_H_
#define DEEPTAM_HOST_DATASET_TRAJECTORY_H_

#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/dataset/text_file.h"
#include "host/synthetic/heap_array.h"

namespace deeptam {
namespace dataset {

template <typename T>
using List = synthetic::SetupList<T>;

/// One pose of a TUM trajectory: camera-to-world, quaternion normalised (Hamilton, w >= 0 not
/// enforced).
struct StampedPose {
  double t = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();

  Eigen::Isometry3d T_c2w() const {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.linear() = q.toRotationMatrix();
    m.translation() = p;
    return m;
  }
};

/// Reads a TUM trajectory: '#' comments, then lines of 8 numbers separated by spaces, tabs or
/// commas. The result is sorted by timestamp. kInvalidArgument with "path:line: what" for a
/// line with another field count, a non-number, a zero quaternion or a duplicate timestamp.
Status read_tum_trajectory(TextFile* file, List<StampedPose>* out, std::string* error);
Status read_tum_trajectory(const std::string& path, List<StampedPose>* out, std::string* error);

/// One `timestamp tx ty tz qx qy qz qw` line with its newline (%.6f stamps, %.9f values,
/// qw >= 0): the format of write_tum_trajectory() and of `deeptam run`'s per-frame appends.
std::string format_tum_line(const StampedPose& pose);

/// Writes format_tum_line() lines atomically (io::write_file_atomic). kDeviceError with
/// "PATH: reason" when the file cannot be written.
Status write_tum_trajectory(const std::string& path, const StampedPose* poses, size_t n,
                            std::string* error);

/// An associated pair: indices into the two stamp arrays.
struct Match {
  size_t a = 0, b = 0;
};

/// TUM associate.py with offset 0: all pairs with |a - b| < max_difference, taken greedily in
/// ascending |a - b| (ties: smaller a, then smaller b), each stamp used once; the result is
/// sorted by a's stamp. Inputs need not be sorted. Allocates *out (setup time).
void associate(const double* a, size_t na, const double* b, size_t nb, double max_difference,
               List<Match>* out);

/// The TUM default max_difference (seconds).
constexpr double kTumMaxDifference = 0.02;

}  // namespace dataset
}  // namespace deeptam

#endif  // DEEPTAM_HOST_DATASET_TRAJECTORY_H_
