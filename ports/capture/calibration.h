// A camera's calibration (FrameSource::calibration) as the geometry library's camera model.
#ifndef DEEPTAM_PORTS_CAPTURE_CALIBRATION_H_
#define DEEPTAM_PORTS_CAPTURE_CALIBRATION_H_

#include "deeptam/geometry/resample.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace capture {

inline geometry::CameraCalibration camera_calibration(const Calibration& c) {
  geometry::CameraCalibration cam;
  cam.fx = c.fx;
  cam.fy = c.fy;
  cam.cx = c.cx;
  cam.cy = c.cy;
  cam.width = c.width;
  cam.height = c.height;
  if (c.num_distortion > 0) {
    cam.has_distortion = true;
    cam.k1 = c.distortion[0];
    cam.k2 = c.distortion[1];
    cam.p1 = c.distortion[2];
    cam.p2 = c.distortion[3];
    cam.k3 = c.distortion[4];
  }
  return cam;
}

}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_CALIBRATION_H_
