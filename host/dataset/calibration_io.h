// Readers of calibration and pose files: TUM-layout intrinsics.txt, the explicit intrinsics
// file of `--intrinsics`, 7-Scenes camera-intrinsics.txt and frame-NNNNNN.pose.txt.
#ifndef DEEPTAM_HOST_DATASET_CALIBRATION_IO_H_
#define DEEPTAM_HOST_DATASET_CALIBRATION_IO_H_

#include <string>

#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/dataset/text_file.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace dataset {

using capture::Calibration;

/// TUM-layout intrinsics.txt: comment lines, then one line `fx fy cx cy depth_factor
/// [width height]`. *has_size says whether width/height were given (else they are 0).
/// kInvalidArgument with "path:line: what" for a malformed or missing line.
Status read_tum_intrinsics(TextFile* file, Calibration* out, bool* has_size, std::string* error);
Status read_tum_intrinsics(const std::string& path, Calibration* out, bool* has_size,
                           std::string* error);

/// Explicit intrinsics file (`--intrinsics FILE`): comment lines, then one line
/// `fx fy cx cy width height [k1 [k2 [p1 [p2 [k3]]]]]`. depth_factor is set to `depth_factor`.
Status read_intrinsics_file(TextFile* file, double depth_factor, Calibration* out,
                            std::string* error);
Status read_intrinsics_file(const std::string& path, double depth_factor, Calibration* out,
                            std::string* error);

/// 7-Scenes camera-intrinsics.txt: the 3x3 matrix K, three rows of three numbers. Width and
/// height are left 0 (the images give them). Rejects skew and a last row other than 0 0 1.
Status read_camera_matrix(TextFile* file, Calibration* out, std::string* error);
Status read_camera_matrix(const std::string& path, Calibration* out, std::string* error);

/// 7-Scenes pose file: a 4x4 camera-to-world matrix (rows of 4 numbers; the last row 0 0 0 1
/// may be omitted). The rotation is re-orthonormalised (7-Scenes matrices have det ~0.9996).
/// Rejects a matrix that is far from a rigid motion (|R^T R - I| > geometry::kRotationTolerance
/// = 1e-3, or det <= 0).
Status read_pose_matrix(TextFile* file, Eigen::Isometry3d* T_c2w, std::string* error);
Status read_pose_matrix(const std::string& path, Eigen::Isometry3d* T_c2w, std::string* error);

/// The rotation nearest to m in the Frobenius norm (SVD; det = +1).
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m);

}  // namespace dataset
}  // namespace deeptam

#endif  // DEEPTAM_HOST_DATASET_CALIBRATION_IO_H_
