// The capture loop both live examples run (live_v4l2.cc, live_libcamera.cc): every frame mapped
// to the networks' canonical 320x240 camera, a status line per frame, and the last canonical
// frame written to last_frame.ppm. The loop a live tracker runs before its first network call.
#ifndef DEEPTAM_EXAMPLES_LIVE_LOOP_H_
#define DEEPTAM_EXAMPLES_LIVE_LOOP_H_

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "deeptam/geometry/resample.h"
#include "ports/capture/calibration.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace examples {

/// `Camera`: an opened V4l2Source or LibcameraSource (FrameSource plus dropped_frames(), close()).
template <typename Camera>
int run_live_loop(Camera* cam, const capture::Calibration& calib, int frames) {
  // The canonical resampler (with the lens distortion, if the calibration has it).
  geometry::ResamplePlan plan;
  if (geometry::plan_canonical_resample(capture::camera_calibration(calib),
                                        geometry::kCanonicalIntrinsics, geometry::kCanonicalWidth,
                                        geometry::kCanonicalHeight, &plan) != Status::kOk) {
    std::fprintf(stderr, "calibration cannot be mapped to the canonical camera\n");
    return 1;
  }
  // Every buffer is allocated here, once; the loop allocates nothing.
  const size_t rgb_bytes = cam->info().rgb_bytes();
  uint8_t* rgb = static_cast<uint8_t*>(std::aligned_alloc(64, (rgb_bytes + 63) / 64 * 64));
  std::vector<uint8_t> canonical(static_cast<size_t>(plan.out_width) * plan.out_height * 3);
  std::vector<uint64_t> scratch(geometry::resample_rgb_scratch_bytes(plan) / 8 + 1);
  capture::Frame frame;
  frame.rgb = rgb;
  frame.rgb_capacity = rgb_bytes;
  double t0 = -1;
  int rc = 0;
  for (int i = 0; i < frames; ++i) {
    const Status s = cam->next(&frame);
    if (s != Status::kOk) {  // kTimeout, or kDeviceError when the camera was unplugged
      std::fprintf(stderr, "\n%s\n", cam->last_error());
      break;
    }
    if (geometry::resample_rgb_u8(plan, frame.rgb, static_cast<size_t>(frame.width) * 3,
                                  canonical.data(), scratch.data(),
                                  scratch.size() * 8) != Status::kOk) {
      rc = 1;
      break;
    }
    if (t0 < 0) t0 = frame.timestamp;
    const double dt = frame.timestamp - t0;
    std::fprintf(stderr, "\rframe %lld  t %.3f s  %.1f fps  dropped %lld   ",
                 static_cast<long long>(frame.index), frame.timestamp,
                 dt > 0 ? static_cast<double>(frame.index) / dt : 0.0,
                 static_cast<long long>(cam->dropped_frames()));
  }
  std::fprintf(stderr, "\n");
  if (FILE* f = std::fopen("last_frame.ppm", "wb")) {
    std::fprintf(f, "P6\n%d %d\n255\n", plan.out_width, plan.out_height);
    std::fwrite(canonical.data(), 1, canonical.size(), f);
    std::fclose(f);
  }
  cam->close();
  std::free(rgb);
  return rc;
}

}  // namespace examples
}  // namespace deeptam

#endif  // DEEPTAM_EXAMPLES_LIVE_LOOP_H_
