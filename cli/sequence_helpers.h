// Helpers shared by the commands that drive the pipeline over a recorded sequence
// (`deeptam run`, `deeptam simulate`): aligned frame buffers, the canonical resampling of a
// source's frames, trajectory entries, model metadata and the DEEPTAM_ISA / --isa engine
// options.
#ifndef DEEPTAM_CLI_SEQUENCE_HELPERS_H_
#define DEEPTAM_CLI_SEQUENCE_HELPERS_H_

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "cli/status_exit.h"
#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/model.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace cli {

struct AlignedFree {
  void operator()(void* p) const { std::free(p); }
};
/// n elements of T, 64-byte aligned (the arena and the frame buffers).
template <typename T>
std::unique_ptr<T, AlignedFree> aligned_array(size_t n) {
  const size_t bytes = (n * sizeof(T) + 63) / 64 * 64;
  return std::unique_ptr<T, AlignedFree>(static_cast<T*>(std::aligned_alloc(64, bytes)));
}

using SteadyClock = std::chrono::steady_clock;
inline double ms_since(SteadyClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - t0).count();
}

inline void bind_frame_buffers(const capture::SourceInfo& info, uint8_t* rgb, float* depth,
                               capture::Frame* frame) {
  frame->rgb = rgb;
  frame->rgb_capacity = info.rgb_bytes();
  frame->depth_m = depth;
  frame->depth_capacity = info.depth_elements();
}

/// A trajectory entry: camera-to-world at time t.
inline dataset::StampedPose stamped_pose(double t, const geometry::Se3& world_to_camera) {
  dataset::StampedPose sp;
  sp.t = t;
  const geometry::Se3 c2w = world_to_camera.inverse();
  sp.p = c2w.t;
  sp.q = Eigen::Quaterniond(c2w.R).normalized();
  return sp;
}

/// --frames, --layout, --intrinsics and --depth-factor into *dopt. Errors are printed as
/// "TOOL: --frames: ..." / "TOOL: --layout: ...".
inline Status dataset_options(const char* tool, const std::string& frames,
                              const std::string& layout, const std::string& intrinsics,
                              double depth_factor, dataset::DatasetOptions* dopt) {
  std::string error;
  if (!dataset::parse_frame_range(frames, &dopt->range, &error)) {
    return fail(tool, "--frames", error);
  }
  if (!dataset::parse_layout(layout, &dopt->layout)) {
    return fail(tool, "--layout", "unknown layout '" + layout + "' (auto, tum, 7scenes)");
  }
  dopt->intrinsics_file = intrinsics;
  dopt->depth_factor = depth_factor;
  return Status::kOk;
}

/// The integer metadata `key` of a model, `fallback` when it has none.
inline int meta_int(const ModelView& m, const char* key, int fallback) {
  const char* v = m.meta(key);
  return v != nullptr ? std::atoi(v) : fallback;
}

/// DEEPTAM_ISA, then `isa` (a --isa value, empty = none), into *engine. false with *error.
inline bool engine_isa_from(const std::string& isa, EngineOptions* engine, std::string* error) {
  char why[256] = {0};
  if (isa_options_from_env(engine, why, sizeof why) != Status::kOk) {
    *error = std::string("DEEPTAM_ISA: ") + why;
    return false;
  }
  if (!isa.empty()) {
    Isa parsed;
    if (!parse_isa(isa.c_str(), &parsed)) {
      *error = "--isa: unknown path '" + isa + "'";
      return false;
    }
    engine->force_isa = true;
    engine->forced = parsed;
  }
  return true;
}

/// The source's frames resampled to the networks' canonical W×H camera. Errors are printed as
/// "<tool>: what: message".
struct CanonicalFrames {
  const char* tool = "deeptam";
  geometry::ResamplePlan plan;
  size_t pixels = 0;
  std::vector<uint8_t> rgb;
  std::vector<float> depth, inv_depth;
  std::vector<uint64_t> rgb_scratch, depth_scratch;  // resampler scratch: 8-byte aligned

  // kOk, or an error after printing it.
  Status init(const geometry::CameraCalibration& cam, const geometry::NormalizedIntrinsics& k,
              int W, int H) {
    if (geometry::plan_canonical_resample(cam, k, W, H, &plan) != Status::kOk) {
      return cli::fail(tool, "calibration", "cannot map the camera to the canonical intrinsics");
    }
    pixels = static_cast<size_t>(W) * static_cast<size_t>(H);
    rgb.resize(pixels * 3);
    depth.resize(pixels);
    inv_depth.resize(pixels);
    rgb_scratch.resize(geometry::resample_rgb_scratch_bytes(plan) / 8 + 1);
    depth_scratch.resize(geometry::resample_depth_scratch_bytes(plan) / 8 + 1);
    return Status::kOk;
  }

  // Resamples f's colour into rgb and, when f has depth and use_depth, its depth into inv_depth
  // (*inv = inv_depth.data(); nullptr otherwise). kOk, or an error after printing it.
  Status resample(const capture::Frame& f, bool use_depth, const float** inv) {
    *inv = nullptr;
    if (geometry::resample_rgb_u8(plan, f.rgb, static_cast<size_t>(f.width) * 3, rgb.data(),
                                  rgb_scratch.data(), rgb_scratch.size() * 8) != Status::kOk) {
      return cli::fail(tool, "resample", "rgb resampling failed");
    }
    if (f.has_depth && use_depth) {
      if (geometry::resample_depth(plan, f.depth_m, depth.data(), depth_scratch.data(),
                                   depth_scratch.size() * 8) != Status::kOk) {
        return cli::fail(tool, "resample", "depth resampling failed");
      }
      geometry::depth_to_inverse(depth.data(), pixels, inv_depth.data());
      *inv = inv_depth.data();
    }
    return Status::kOk;
  }
};

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_SEQUENCE_HELPERS_H_
