// Capture from a libcamera camera (Raspberry Pi CSI sensors, UVC through libcamera), map every frame to the networks' canonical 320x240 camera and
// print a status line; writes the last canonical frame to last_frame.ppm. The loop a live
// tracker runs before its first network call.
//
//   example_live_libcamera CALIB [CAMERA_ID] [FRAMES]   (`cam --list` shows the ids)
//
// CALIB: one line `fx fy cx cy width height [k1 k2 p1 p2 k3]` for the camera at the size it
// should capture (docs/cameras.md).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "deeptam/geometry/resample.h"
#include "ports/capture/dataset/calibration_io.h"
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
  if (capture::dataset::read_intrinsics_file(argv[1], 1.0, &calib, &error) != Status::kOk) {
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
  // The canonical resampler (with the lens distortion, if the calibration has it).
  geometry::CameraCalibration src;
  src.fx = calib.fx, src.fy = calib.fy, src.cx = calib.cx, src.cy = calib.cy;
  src.width = calib.width, src.height = calib.height;
  if (calib.num_distortion > 0) {
    src.has_distortion = true;
    src.k1 = calib.distortion[0], src.k2 = calib.distortion[1], src.p1 = calib.distortion[2];
    src.p2 = calib.distortion[3], src.k3 = calib.distortion[4];
  }
  geometry::ResamplePlan plan;
  if (geometry::plan_canonical_resample(src, geometry::kCanonicalIntrinsics,
                                        geometry::kCanonicalWidth, geometry::kCanonicalHeight,
                                        &plan) != Status::kOk) {
    std::fprintf(stderr, "calibration cannot be mapped to the canonical camera\n");
    return 1;
  }
  // Every buffer is allocated here, once; the loop allocates nothing.
  const size_t rgb_bytes = cam.info().rgb_bytes();
  uint8_t* rgb = static_cast<uint8_t*>(std::aligned_alloc(64, (rgb_bytes + 63) / 64 * 64));
  std::vector<uint8_t> canonical(static_cast<size_t>(plan.out_width) * plan.out_height * 3);
  std::vector<uint64_t> scratch(geometry::resample_rgb_scratch_bytes(plan) / 8 + 1);
  capture::Frame frame;
  frame.rgb = rgb;
  frame.rgb_capacity = rgb_bytes;
  double t0 = -1;
  for (int i = 0; i < frames; ++i) {
    const Status s = cam.next(&frame);
    if (s != Status::kOk) {  // kTimeout, or kDeviceError when the camera was disconnected
      std::fprintf(stderr, "\n%s\n", cam.last_error());
      break;
    }
    if (geometry::resample_rgb_u8(plan, frame.rgb, static_cast<size_t>(frame.width) * 3,
                                  canonical.data(), scratch.data(),
                                  scratch.size() * 8) != Status::kOk) {
      return 1;
    }
    if (t0 < 0) t0 = frame.timestamp;
    const double dt = frame.timestamp - t0;
    std::fprintf(stderr, "\rframe %lld  t %.3f s  %.1f fps  dropped %lld   ",
                 static_cast<long long>(frame.index), frame.timestamp,
                 dt > 0 ? static_cast<double>(frame.index) / dt : 0.0,
                 static_cast<long long>(cam.dropped_frames()));
  }
  std::fprintf(stderr, "\n");
  if (FILE* f = std::fopen("last_frame.ppm", "wb")) {
    std::fprintf(f, "P6\n%d %d\n255\n", plan.out_width, plan.out_height);
    std::fwrite(canonical.data(), 1, canonical.size(), f);
    std::fclose(f);
  }
  cam.close();
  std::free(rgb);
  return 0;
}
