// Map one keyframe: depth from the keyframe and the frames after it (ground-truth poses), with
// the three mapping networks, compared with the sequence's depth.
//
//   example_map_keyframe SEQUENCE_DIR MODEL_DIR [KEYFRAME_INDEX]
//
// MODEL_DIR holds mapping_fb.dtq, mapping_nb.dtq, mapping_refine.dtq. The sequence needs poses
// (TUM groundtruth.txt or 7-Scenes pose files) and depth.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/mapping/mapper.h"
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
    std::fprintf(stderr, "usage: %s SEQUENCE_DIR MODEL_DIR [KEYFRAME_INDEX]\n", argv[0]);
    return 2;
  }
  const char* names[mapping::kMapperNets] = {"mapping_fb", "mapping_nb", "mapping_refine"};
  Blob blobs[mapping::kMapperNets];
  ModelView nets[mapping::kMapperNets];
  for (int i = 0; i < mapping::kMapperNets; ++i) {
    const std::string path = std::string(argv[2]) + "/" + names[i] + ".dtq";
    blobs[i] = read_file(path);
    ErrorInfo err;
    if (ModelView::parse(blobs[i].data.get(), blobs[i].size, &nets[i], &err) != Status::kOk) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(), err.message());
      return 1;
    }
  }
  mapping::MapperOptions opt;
  const KernelTable& kernels = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  if (mapping::Mapper::required_arena_bytes(nets, kernels, kernels.runnable, opt, &bytes, &err) !=
      Status::kOk) {
    std::fprintf(stderr, "models: %s\n", err.message());
    return 1;
  }
  void* arena = std::aligned_alloc(64, (bytes + 63) / 64 * 64);
  mapping::Mapper mapper;
  if (mapper.init(nets, kernels, ByteSpan{static_cast<uint8_t*>(arena), bytes}, opt) !=
      Status::kOk) {
    std::fprintf(stderr, "mapper: init failed\n");
    return 1;
  }
  // Keyframe K and the opt.cost_volume.frames frames after it, every 2nd frame.
  const int64_t key = argc > 3 ? std::atoll(argv[3]) : 0;
  dataset::DatasetOptions dopt;
  dopt.range.first = key;
  dopt.range.last = key + 2 * opt.cost_volume.frames;
  dataset::DatasetSource src;
  if (src.open(argv[1], dopt) != Status::kOk) {
    std::fprintf(stderr, "%s\n", src.last_error());
    return 1;
  }
  const capture::Calibration& c = src.info().calibration;
  geometry::CameraCalibration cam;
  cam.fx = c.fx, cam.fy = c.fy, cam.cx = c.cx, cam.cy = c.cy, cam.width = c.width,
  cam.height = c.height;
  const int W = opt.cost_volume.width, H = opt.cost_volume.height;
  geometry::ResamplePlan plan;
  if (geometry::plan_canonical_resample(cam, opt.intrinsics, W, H, &plan) != Status::kOk) return 1;
  const size_t P = static_cast<size_t>(W) * H;
  std::vector<uint8_t> rgb(P * 3);
  std::vector<float> gt(P),
      est(static_cast<size_t>(opt.cost_volume.cv_width()) * opt.cost_volume.cv_height());
  std::vector<uint64_t> scratch(
      (geometry::resample_rgb_scratch_bytes(plan) + geometry::resample_depth_scratch_bytes(plan)) /
          8 +
      2);
  std::vector<uint8_t> frame_rgb(src.info().rgb_bytes() + 64);
  std::vector<float> frame_depth(src.info().depth_elements() + 16);
  capture::Frame f;
  f.rgb = reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(frame_rgb.data()) + 63) &
                                     ~uintptr_t{63});
  f.rgb_capacity = src.info().rgb_bytes();
  f.depth_m = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(frame_depth.data()) + 63) &
                                       ~uintptr_t{63});
  f.depth_capacity = src.info().depth_elements();
  for (int n = 0; src.next(&f) == Status::kOk && !f.end_of_stream; ++n) {
    if (!f.has_pose) {
      std::fprintf(stderr, "frame %lld has no pose\n", static_cast<long long>(f.index));
      return 1;
    }
    geometry::Se3 pose;
    pose.R = f.T_w2c.linear();
    pose.t = f.T_w2c.translation();
    Status s = geometry::resample_rgb_u8(plan, f.rgb, static_cast<size_t>(f.width) * 3, rgb.data(),
                                         scratch.data(), scratch.size() * 8);
    if (s == Status::kOk && n == 0) {
      s = mapper.set_keyframe(rgb.data(), pose);
      if (s == Status::kOk && f.has_depth) {
        s = geometry::resample_depth(plan, f.depth_m, gt.data(), scratch.data(),
                                     scratch.size() * 8);
      }
    } else if (s == Status::kOk && n % 2 == 0) {
      s = mapper.add_frame(rgb.data(), pose);
    }
    if (s != Status::kOk) {
      std::fprintf(stderr, "frame %lld: %s\n", static_cast<long long>(f.index), status_string(s));
      return 1;
    }
  }
  if (mapper.compute_depth(mapping::kDefaultNarrowBandIterations, est.data()) != Status::kOk) {
    std::fprintf(stderr, "compute_depth failed\n");
    return 1;
  }
  // Compare at full resolution: median |1/D - z| / z over valid ground-truth pixels.
  std::vector<double> rel;
  const int cw = opt.cost_volume.cv_width(), s = W / cw;
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const float z = gt[static_cast<size_t>(y) * W + x], d = est[(y / s) * cw + x / s];
      if (std::isfinite(z) && z > 0 && d > 0) rel.push_back(std::fabs(1.0 / d - z) / z);
    }
  }
  std::sort(rel.begin(), rel.end());
  std::printf("keyframe %lld, %d frames: median relative depth error %.3f over %zu pixels\n",
              static_cast<long long>(key), mapper.num_frames(),
              rel.empty() ? NAN : rel[rel.size() / 2], rel.size());
  std::free(arena);
  return 0;
}
