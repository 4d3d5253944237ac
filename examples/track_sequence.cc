// Track a recorded RGB-D sequence (TUM or 7-Scenes folder) with the int8 tracker, keyframe depth
// taken from the sequence, and print the camera trajectory (TUM format, camera-to-world).
//
//   example_track_sequence SEQUENCE_DIR MODEL_DIR [A:B]
//
// MODEL_DIR holds tracking1.dtq .. tracking3.dtq (`deeptam convert` + `deeptam quantize`).
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/tracking/tracker.h"
#include "host/dataset/dataset_source.h"

using namespace deeptam;

// The whole file in a 64-byte aligned buffer (ModelView::parse needs the alignment).
struct Blob {
  std::unique_ptr<char, void (*)(void*)> data{nullptr, std::free};
  size_t size = 0;
};
static Blob read_file(const std::string& path) {
  Blob b;
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    std::fseek(f, 0, SEEK_END);
    b.size = static_cast<size_t>(std::ftell(f));
    std::fseek(f, 0, SEEK_SET);
    b.data.reset(static_cast<char*>(std::aligned_alloc(64, (b.size + 63) / 64 * 64 + 64)));
    if (std::fread(b.data.get(), 1, b.size, f) != b.size) b.size = 0;
    std::fclose(f);
  }
  return b;
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SEQUENCE_DIR MODEL_DIR [A:B]\n", argv[0]);
    return 2;
  }
  // 1. Models: three .dtq blobs, parsed in place (the blobs must outlive the tracker).
  Blob blobs[tracking::kNumLevels];
  ModelView models[tracking::kNumLevels];
  for (int l = 0; l < tracking::kNumLevels; ++l) {
    const std::string path = std::string(argv[2]) + "/tracking" + std::to_string(l + 1) + ".dtq";
    blobs[l] = read_file(path);
    ErrorInfo err;
    if (ModelView::parse(blobs[l].data.get(), blobs[l].size, &models[l], &err) != Status::kOk) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(), err.message());
      return 1;
    }
  }
  // 2. One arena, sized before init.
  tracking::TrackerOptions topt;
  const KernelTable& kernels = default_kernels();
  size_t arena_bytes = 0;
  if (tracking::Tracker::required_arena_bytes(models, kernels, kernels.runnable, topt,
                                              &arena_bytes) != Status::kOk) {
    return 1;
  }
  void* arena = std::aligned_alloc(64, (arena_bytes + 63) / 64 * 64);
  tracking::Tracker tracker;
  if (tracker.init(models, kernels, ByteSpan{static_cast<uint8_t*>(arena), arena_bytes}, topt) !=
      Status::kOk) {
    std::fprintf(stderr, "tracker: %s\n", tracker.last_error().message());
    return 1;
  }
  std::fprintf(stderr, "arena: %zu bytes\n", arena_bytes);
  // 3. The sequence, and the canonical resampling of its camera to 320x240.
  dataset::DatasetOptions dopt;
  std::string error;
  if (argc > 3 && !dataset::parse_frame_range(argv[3], &dopt.range, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 2;
  }
  dataset::DatasetSource src;
  if (src.open(argv[1], dopt) != Status::kOk) {
    std::fprintf(stderr, "%s\n", src.last_error());
    return 1;
  }
  const capture::Calibration& c = src.info().calibration;
  geometry::CameraCalibration cam;
  cam.fx = c.fx, cam.fy = c.fy, cam.cx = c.cx, cam.cy = c.cy, cam.width = c.width,
  cam.height = c.height;
  geometry::ResamplePlan plan;
  if (geometry::plan_canonical_resample(cam, topt.intrinsics, topt.width, topt.height, &plan) !=
      Status::kOk) {
    return 1;
  }
  const size_t P = static_cast<size_t>(topt.width) * static_cast<size_t>(topt.height);
  std::vector<uint8_t> rgb(P * 3);
  std::vector<float> depth(P), inv_depth(P);
  std::vector<uint64_t> scratch(
      (geometry::resample_rgb_scratch_bytes(plan) + geometry::resample_depth_scratch_bytes(plan)) /
          8 +
      2);
  uint8_t* src_rgb =
      static_cast<uint8_t*>(std::aligned_alloc(64, (src.info().rgb_bytes() + 63) / 64 * 64));
  float* src_depth =
      static_cast<float*>(std::aligned_alloc(64, (src.info().depth_elements() * 4 + 63) / 64 * 64));
  // 4. Track.
  tracking::SequenceTracker seq;
  tracking::SequenceOptions sopt;
  capture::Frame frame;
  frame.rgb = src_rgb;
  frame.rgb_capacity = src.info().rgb_bytes();
  frame.depth_m = src_depth;
  frame.depth_capacity = src.info().depth_elements();
  bool initialised = false;
  while (src.next(&frame) == Status::kOk && !frame.end_of_stream) {
    if (!initialised) {  // start in the ground-truth frame when there is one
      if (frame.has_pose) {
        sopt.init_pose.R = frame.T_w2c.linear();
        sopt.init_pose.t = frame.T_w2c.translation();
      }
      if (seq.init(&tracker, sopt) != Status::kOk) return 1;
      initialised = true;
    }
    if (geometry::resample_rgb_u8(plan, frame.rgb, static_cast<size_t>(frame.width) * 3, rgb.data(),
                                  scratch.data(), scratch.size() * 8) != Status::kOk) {
      return 1;
    }
    const float* key_depth = nullptr;
    if (frame.has_depth &&
        geometry::resample_depth(plan, frame.depth_m, depth.data(), scratch.data(),
                                 scratch.size() * 8) == Status::kOk) {
      geometry::depth_to_inverse(depth.data(), P, inv_depth.data());
      key_depth = inv_depth.data();
    }
    tracking::FrameResult fr;
    const geometry::ImageRef im{rgb.data(), geometry::ImageFormat::kRgbU8Hwc, topt.width,
                                topt.height};
    if (seq.feed_frame(im, key_depth, &fr) != Status::kOk) {
      std::fprintf(stderr, "track: %s\n", tracker.last_error().message());
      return 1;
    }
    const geometry::Se3 c2w = fr.world_to_camera.inverse();
    const Eigen::Quaterniond q(c2w.R);
    std::printf("%.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n", frame.timestamp, c2w.t.x(), c2w.t.y(),
                c2w.t.z(), q.x(), q.y(), q.z(), q.w());
  }
  std::fprintf(stderr, "%d keyframes\n", seq.keyframes());
  std::free(src_rgb);
  std::free(src_depth);
  std::free(arena);
  return 0;
}
