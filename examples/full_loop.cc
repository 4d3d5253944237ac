// The full DeepTAM loop: frames from a recorded sequence or a V4L2 camera, tracking and mapping in
// DeepTamSystem, the camera trajectory and the keyframe depth maps on disk.
//
//   example_full_loop SEQUENCE_DIR MODEL_DIR OUT_DIR [A:B]          (TUM or 7-Scenes folder)
//   example_full_loop /dev/videoN CALIB MODEL_DIR OUT_DIR [FRAMES]  (V4L2; CALIB: docs/cameras.md)
//
// MODEL_DIR: tracking1..3.dtq and mapping_fb.dtq (+ mapping_nb.dtq, mapping_refine.dtq), e.g.
// models/deeptam-edge/int8. Writes OUT_DIR/trajectory.txt (TUM lines, camera-to-world, one per
// frame) and OUT_DIR/keyframes/NNNNNN.depth.png (u16 mm, NNNNNN = the keyframe's frame index):
// on a recording, the bytes `deeptam run --model MODEL_DIR` writes. For libcamera, open a
// LibcameraSource as examples/live_libcamera.cc does; the rest stays the same.
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/system/deeptam_system.h"
#include "host/dataset/calibration_io.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "host/io/image_io.h"
#include "ports/capture/calibration.h"
#include "ports/capture/v4l2/v4l2_source.h"

using namespace deeptam;

// 64-byte aligned bytes (models, frame buffers and the arena need the alignment).
using Buffer = std::unique_ptr<uint8_t[], void (*)(void*)>;
static Buffer aligned(size_t n) {
  return Buffer(static_cast<uint8_t*>(std::aligned_alloc(64, (n + 63) / 64 * 64)), std::free);
}

static int fail(const std::string& message) {
  std::fprintf(stderr, "%s\n", message.c_str());
  return 1;
}

// MODEL_DIR/NAME.dtq into *blob, parsed in place into *model (the blob must outlive it).
static bool load(const std::string& dir, const char* name, Buffer* blob, ModelView* model) {
  FILE* f = std::fopen((dir + "/" + name + ".dtq").c_str(), "rb");
  if (f == nullptr) return false;
  std::fseek(f, 0, SEEK_END);
  const size_t n = static_cast<size_t>(std::ftell(f));
  std::fseek(f, 0, SEEK_SET);
  *blob = aligned(n);
  const bool read = std::fread(blob->get(), 1, n, f) == n;
  std::fclose(f);
  ErrorInfo err;
  if (read && ModelView::parse(blob->get(), n, model, &err) == Status::kOk) return true;
  std::fprintf(stderr, "%s/%s.dtq: %s\n", dir.c_str(), name, read ? err.message() : "unreadable");
  return false;
}

int main(int argc, char** argv) {
  const bool camera = argc > 1 && std::string(argv[1]).compare(0, 5, "/dev/") == 0;
  const int m = camera ? 3 : 2;  // argv[m] = MODEL_DIR
  if (argc < m + 2)
    return fail(
        "usage: example_full_loop SEQUENCE_DIR MODEL_DIR OUT_DIR [A:B]\n"
        "       example_full_loop /dev/videoN CALIB MODEL_DIR OUT_DIR [FRAMES]");
  const std::string model_dir = argv[m], out = argv[m + 1];
  const char* last_arg = argc > m + 2 ? argv[m + 2] : nullptr;

  // 1. The source: both kinds are a capture::FrameSource, so one loop serves either.
  dataset::DatasetSource recording;
  capture::v4l2::V4l2Source v4l2;
  capture::FrameSource* src = &recording;
  std::string error;
  int64_t max_frames = -1;  // a recording runs to its end
  if (camera) {
    capture::v4l2::V4l2Options o;
    o.device = argv[1];
    if (dataset::read_intrinsics_file(argv[2], 1.0, &o.calibration, &error) != Status::kOk)
      return fail(error);
    if (v4l2.open(o) != Status::kOk) return fail(v4l2.last_error());
    src = &v4l2;
    max_frames = last_arg != nullptr ? std::atoll(last_arg) : 300;
  } else {
    dataset::DatasetOptions o;
    if (last_arg != nullptr && !dataset::parse_frame_range(last_arg, &o.range, &error))
      return fail(error);
    if (recording.open(argv[1], o) != Status::kOk) return fail(recording.last_error());
  }
  const capture::SourceInfo& info = src->info();

  // 2. The networks. Without mapping_nb.dtq the fixed-band network alone maps.
  static const char* const kNames[6] = {"tracking1",  "tracking2",  "tracking3",
                                        "mapping_fb", "mapping_nb", "mapping_refine"};
  std::vector<Buffer> blobs;
  ModelView models[6];
  system::SystemOptions opt;
  struct stat st;
  opt.mapper.fixed_band_only = ::stat((model_dir + "/mapping_nb.dtq").c_str(), &st) != 0;
  if (opt.mapper.fixed_band_only) opt.nb_iterations = 0;
  for (int i = 0; i < (opt.mapper.fixed_band_only ? 4 : 6); ++i) {
    blobs.emplace_back(nullptr, std::free);
    if (!load(model_dir, kNames[i], &blobs.back(), &models[i])) return 1;
  }
  // The cost volume the fixed-band network was built for: its labels, full or half resolution;
  // the mapper buffers as many frames as the reference. All else at the defaults (the paper's).
  mapping::CostVolumeConfig& cv = opt.mapper.cost_volume;
  if (const char* labels = models[3].meta("labels")) cv.labels = std::atoi(labels);
  mapping::CostVolumeConfig half = cv;
  half.resolution = mapping::CostVolumeResolution::kHalf;
  int mw = 0, mh = 0;
  if (const char* res = models[3].meta("resolution")) std::sscanf(res, "%dx%d", &mw, &mh);
  if (mw == half.net_width() && mh == half.net_height()) cv.resolution = half.resolution;
  cv.frames = mapping::kReferenceKeepFrames;

  // 3. Buffers, all allocated here. Every frame is resampled to the networks' canonical camera
  //    (320x240, fixed intrinsics), its depth (if any) to inverse depth.
  const int W = opt.tracker.width, H = opt.tracker.height;
  const size_t P = static_cast<size_t>(W) * static_cast<size_t>(H);
  geometry::ResamplePlan plan;
  if (geometry::plan_canonical_resample(capture::camera_calibration(info.calibration),
                                        opt.tracker.intrinsics, W, H, &plan) != Status::kOk) {
    return fail("the calibration cannot be mapped to the canonical camera");
  }
  Buffer frame_rgb = aligned(info.rgb_bytes()), frame_depth = aligned(info.depth_elements() * 4);
  capture::Frame frame;
  frame.rgb = frame_rgb.get();
  frame.rgb_capacity = info.rgb_bytes();
  frame.depth_m = reinterpret_cast<float*>(frame_depth.get());
  frame.depth_capacity = info.depth_elements();
  const size_t scratch_bytes =
      geometry::resample_rgb_scratch_bytes(plan) + geometry::resample_depth_scratch_bytes(plan);
  std::vector<uint64_t> scratch(scratch_bytes / 8 + 1);  // 8-byte aligned
  std::vector<uint8_t> rgb(P * 3);
  std::vector<float> depth(P), inv_depth(P);
  std::vector<uint16_t> mm(P);
  Buffer arena(nullptr, std::free);
  system::DeepTamSystem sys;
  ::mkdir(out.c_str(), 0755);
  ::mkdir((out + "/keyframes").c_str(), 0755);
  FILE* trajectory = std::fopen((out + "/trajectory.txt").c_str(), "w");
  if (trajectory == nullptr) return fail("cannot write " + out + "/trajectory.txt");

  // 4. The loop: read, resample, feed the system; a trajectory line per frame.
  for (int64_t n = 0; n != max_frames; ++n) {
    if (src->next(&frame) != Status::kOk) return fail(src->last_error());  // bad file, camera gone
    if (frame.end_of_stream) break;
    if (!sys.ready()) {
      // Start in the first frame's ground-truth pose, if any (the trajectory is then in its
      // frame); size the arena for these models and options, build the system in it.
      if (frame.has_pose) {
        opt.init_pose.R = frame.T_w2c.linear();
        opt.init_pose.t = frame.T_w2c.translation();
      }
      const KernelTable& kernels = default_kernels();
      size_t bytes = 0;
      ErrorInfo err;
      if (system::DeepTamSystem::required_arena_bytes(models, models + 3, kernels, kernels.runnable,
                                                      opt, &bytes, &err) != Status::kOk) {
        return fail(err.message());
      }
      arena = aligned(bytes);
      if (sys.init(models, models + 3, kernels, ByteSpan{arena.get(), bytes}, opt) != Status::kOk) {
        return fail(sys.last_error().message());
      }
    }
    const float* sensor = nullptr;  // inverse depth (m^-1), when the frame has depth
    const size_t stride = static_cast<size_t>(frame.width) * 3, sb = scratch.size() * 8;
    if (geometry::resample_rgb_u8(plan, frame.rgb, stride, rgb.data(), scratch.data(), sb) !=
            Status::kOk ||
        (frame.has_depth && geometry::resample_depth(plan, frame.depth_m, depth.data(),
                                                     scratch.data(), sb) != Status::kOk)) {
      return fail("frame " + std::to_string(frame.index) + " cannot be resampled");
    }
    if (frame.has_depth) {
      geometry::depth_to_inverse(depth.data(), P, inv_depth.data());
      sensor = inv_depth.data();
    }
    system::SystemFrameResult fr;
    if (sys.feed_frame(rgb.data(), sensor, &fr) != Status::kOk)
      return fail(sys.last_error().message());

    // The trajectory entry: camera-to-world, as TUM files store poses.
    dataset::StampedPose pose;
    const geometry::Se3 c2w = fr.world_to_camera.inverse();
    pose.t = frame.timestamp;
    pose.p = c2w.t;
    pose.q = Eigen::Quaterniond(c2w.R).normalized();
    std::fputs(dataset::format_tum_line(pose).c_str(), trajectory);

    // A new keyframe, or new depth for the active one (the mapper refined it): its depth in
    // millimetres, 0 where there is none or it lies beyond 65.535 m.
    if (fr.new_keyframe || fr.keyframe_mapped) {
      const float* inv = sys.keyframe_depth();
      for (size_t i = 0; i < P; ++i) {
        const double d =
            inv[i] > 0 && std::isfinite(inv[i]) ? 1000.0 / static_cast<double>(inv[i]) : 0;
        mm[i] = d >= 0.5 && d <= 65535.0 ? static_cast<uint16_t>(std::lround(d)) : 0;
      }
      char name[40];
      std::snprintf(name, sizeof name, "/keyframes/%06lld.depth.png",
                    static_cast<long long>(info.first_index + fr.keyframe_frame));
      if (synthetic::write_png_gray16((out + name).c_str(), mm.data(), W, H, 3, &error) !=
          Status::kOk) {
        return fail(error);
      }
    }
  }
  std::fclose(trajectory);
  std::fprintf(stderr, "%lld frames, %d keyframes\n", static_cast<long long>(sys.frames()),
               sys.keyframes());
  return 0;
}
