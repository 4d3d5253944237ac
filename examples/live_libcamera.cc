// Capture from a libcamera camera (Raspberry Pi CSI sensors, UVC through libcamera), map every
// frame to the networks' canonical 320x240 camera and print a status line; writes the last
// canonical frame to last_frame.ppm. The loop a live tracker runs before its first network call.
//
//   example_live_libcamera CALIB [CAMERA_ID] [FRAMES]   (`cam --list` shows the ids)
//
// CALIB: one line `fx fy cx cy width height [k1 k2 p1 p2 k3]` for the camera at the size it
// should capture (docs/cameras.md).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "examples/live_loop.h"
#include "host/dataset/calibration_io.h"
#include "ports/capture/libcamera/libcamera_source.h"

using namespace deeptam;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CALIB [CAMERA_ID] [FRAMES]\n", argv[0]);
    return 2;
  }
  const int frames = argc > 3 ? std::atoi(argv[3]) : 300;
  capture::Calibration calib;
  std::string error;
  if (dataset::read_intrinsics_file(argv[1], 1.0, &calib, &error) != Status::kOk) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  // Open: camera manager, stream configuration, buffers, requests. With no camera connected
  // this says "libcamera: no cameras found".
  capture::libcam::LibcameraOptions opt;
  opt.camera_id = argc > 2 ? argv[2] : nullptr;
  opt.calibration = calib;  // also the stream size
  capture::libcam::LibcameraSource cam;
  if (cam.open(opt) != Status::kOk) {
    std::fprintf(stderr, "%s\n", cam.last_error());
    return 1;
  }
  std::fprintf(stderr, "%s %dx%d\n", capture::pixel_format_name(cam.layout().format),
               cam.layout().width, cam.layout().height);
  return examples::run_live_loop(&cam, calib, frames);
}
