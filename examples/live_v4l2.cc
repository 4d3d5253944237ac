// Capture from a V4L2 camera, map every frame to the networks' canonical 320x240 camera and
// print a status line; writes the last canonical frame to last_frame.ppm. The loop a live
// tracker runs before its first network call.
//
//   example_live_v4l2 /dev/video0 CALIB [FRAMES]
//
// CALIB: one line `fx fy cx cy width height [k1 k2 p1 p2 k3]` for the camera at the size it
// should capture (docs/cameras.md).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "examples/live_loop.h"
#include "host/dataset/calibration_io.h"
#include "ports/capture/v4l2/v4l2_source.h"

using namespace deeptam;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s /dev/videoN CALIB [FRAMES]\n", argv[0]);
    return 2;
  }
  const int frames = argc > 3 ? std::atoi(argv[3]) : 300;
  capture::Calibration calib;
  std::string error;
  if (dataset::read_intrinsics_file(argv[2], 1.0, &calib, &error) != Status::kOk) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  // Open: format negotiation, mmap ring, STREAMON. Errors say what went wrong.
  capture::v4l2::V4l2Options opt;
  opt.device = argv[1];
  opt.calibration = calib;  // also the capture size
  capture::v4l2::V4l2Source cam;
  if (cam.open(opt) != Status::kOk) {
    std::fprintf(stderr, "%s\n", cam.last_error());
    return 1;
  }
  std::fprintf(stderr, "%s (%s): %s %dx%d, %d buffers\n", cam.card(), cam.driver(),
               capture::pixel_format_name(cam.layout().format), cam.layout().width,
               cam.layout().height, cam.buffer_count());
  return examples::run_live_loop(&cam, calib, frames);
}
