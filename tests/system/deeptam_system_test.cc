// DeepTamSystem (issue 6): the full loop on short rendered sequences. Oracles in place of the
// networks (true pose increment; cost-volume argmin depth) check the plumbing: the bootstrap
// without depth, sensor-depth bootstrap, mapped keyframes, re-tracking against a previous
// keyframe, lost tracking and a new bootstrap, zero allocations per frame; random-weight float
// networks check that the real path runs end to end and deterministically.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/system/deeptam_system.h"
#include "host/synthetic/synthetic_source.h"
#include "quant/deeptam_graphs.h"
#include "tests/support/alloc_counter.h"

namespace deeptam {
namespace system {
namespace {

using geometry::Se3;

struct AlignedDeleter {
  void operator()(void* p) const { std::free(p); }
};
using Arena = std::unique_ptr<uint8_t, AlignedDeleter>;
Arena make_arena(size_t bytes) {
  return Arena(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64 + 64)));
}

struct Seq {
  int w = 0, h = 0;
  std::vector<std::vector<uint8_t>> rgb;
  std::vector<std::vector<float>> depth, inv;
  std::vector<Se3> pose;
};

Seq render(int w, int h, int n, uint64_t seed, double fps = 5.0) {
  Seq s;
  s.w = w;
  s.h = h;
  synthetic::SyntheticConfig cfg;
  cfg.seed = seed;
  cfg.frames = n;
  cfg.width = w;
  cfg.height = h;
  cfg.render = synthetic::clean_render_options();
  cfg.trajectory.exposure_variation = 0;
  cfg.trajectory.fps = fps;  // 5: larger motion per frame, several keyframes in a short sequence
  cfg.trajectory.kind = synthetic::TrajectoryKind::kHandheld;
  synthetic::SyntheticSource src;
  EXPECT_EQ(src.open(cfg), Status::kOk);
  for (int i = 0; i < n; ++i) {
    s.rgb.emplace_back(static_cast<size_t>(w * h * 3));
    s.depth.emplace_back(static_cast<size_t>(w * h));
    s.inv.emplace_back(static_cast<size_t>(w * h));
    synthetic::Frame f;
    f.rgb = s.rgb.back().data();
    f.depth = s.depth.back().data();
    EXPECT_EQ(src.render(0, i, &f), Status::kOk);
    geometry::depth_to_inverse(s.depth.back().data(), s.depth.back().size(), s.inv.back().data());
    Se3 p;
    p.R = f.T_w2c().linear();
    p.t = f.T_w2c().translation();
    s.pose.push_back(p);
  }
  return s;
}

// The true increment at level 1 (levels 2, 3 then add nothing); NaN while fail_calls > 0.
class OracleMotion final : public tracking::MotionEstimator {
 public:
  const DeepTamSystem* sys = nullptr;
  Se3 truth;
  int fail_calls = 0;  // level-1 calls (track attempts) that return NaN
  Status estimate(const tracking::LevelInputs& in, float* h) override {
    bool fail = false;
    if (in.level == 1 && fail_calls > 0) {
      --fail_calls;
      failing_ = true;
    } else if (in.level == 1) {
      failing_ = false;
    }
    fail = failing_;
    double m[6] = {0, 0, 0, 0, 0, 0};
    if (in.level == 1) {
      const Se3 key_to_true = geometry::relative_pose(sys->tracker().keyframe_pose(), truth);
      const Se3 delta = key_to_true * geometry::from_relative_pose(in.guess).inverse();
      const Eigen::Vector3d r = delta.angle_axis();
      for (int k = 0; k < 3; ++k) {
        m[k] = r[k];
        m[3 + k] = delta.t[k];
      }
    }
    for (int j = 0; j < tracking::kNumHypotheses; ++j) {
      for (int k = 0; k < 6; ++k) {
        h[6 * j + k] = fail ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(m[k]);
      }
    }
    return Status::kOk;
  }

 private:
  bool failing_ = false;
};

class ArgminDepth final : public mapping::DepthEstimator {
 public:
  int calls = 0;
  Status estimate(const mapping::DepthStageInputs& in, float* d) override {
    ++calls;
    const int32_t P = in.width * in.height;
    if (in.stage == mapping::DepthStage::kRefine) {
      std::memcpy(d, in.depth, static_cast<size_t>(P) * sizeof(float));
    } else {
      mapping::cost_volume_argmin_depth(in.cost, in.label_depth, in.labels, P, d);
    }
    return Status::kOk;
  }
};

SystemOptions oracle_options(int w, int h) {
  SystemOptions o;
  o.tracker.width = w;
  o.tracker.height = h;
  o.mapper.cost_volume.labels = 16;
  o.mapper.cost_volume.frames = 6;
  o.nb_iterations = 2;
  o.bootstrap_frames = 3;
  o.bootstrap_min_baseline_m = 0.01;
  o.policy.distance_threshold_m = 0.08;
  return o;
}

struct OracleRun {
  OracleMotion motion;
  ArgminDepth depth;
  Arena arena;
  DeepTamSystem sys;
  std::vector<SystemFrameResult> results;
};

void init_oracle(const SystemOptions& o, OracleRun* r) {
  size_t bytes = 0;
  ErrorInfo err;
  ASSERT_EQ(DeepTamSystem::required_arena_bytes(o, &bytes, &err), Status::kOk) << err.message();
  r->arena = make_arena(bytes);
  r->motion.sys = &r->sys;
  ASSERT_EQ(r->sys.init(&r->motion, &r->depth, {r->arena.get(), bytes}, o), Status::kOk)
      << r->sys.last_error().message();
}

double median_rel_error(const float* inv, const std::vector<float>& z, size_t n) {
  std::vector<double> e;
  for (size_t i = 0; i < n; ++i) {
    if (!(z[i] > 0.4f && z[i] < 20.0f) || !(inv[i] > 0)) continue;
    e.push_back(std::fabs(1.0 / inv[i] - z[i]) / z[i]);
  }
  if (e.empty()) return 1e9;
  std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

TEST(SystemOracle, BootstrapWithoutDepthThenMappedKeyframes) {
  const int W = 128, H = 96, N = 30;
  const Seq s = render(W, H, N, 3, 10.0);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  OracleRun r;
  init_oracle(o, &r);
  int mapped_keyframes = 0, bootstrap_done_at = -1;
  double max_t_err = 0;
  for (int i = 0; i < N; ++i) {
    r.motion.truth = s.pose[static_cast<size_t>(i)];
    SystemFrameResult fr;
    ASSERT_EQ(r.sys.feed_frame(s.rgb[static_cast<size_t>(i)].data(), nullptr, &fr), Status::kOk)
        << r.sys.last_error().message();
    if (i == 0) {
      EXPECT_TRUE(fr.new_keyframe);
      EXPECT_EQ(fr.state, SystemState::kBootstrapping);
      EXPECT_EQ(fr.depth_source, KeyframeDepthSource::kBootstrapPlane);
    }
    if (fr.bootstrap_completed) {
      bootstrap_done_at = i;
      EXPECT_EQ(fr.depth_source, KeyframeDepthSource::kMapped);
      EXPECT_EQ(fr.keyframe_id, 0);
      // The first keyframe's mapped depth against the truth of frame 0.
      const double e =
          median_rel_error(r.sys.keyframe_depth(), s.depth[0], static_cast<size_t>(W * H));
      std::printf("bootstrap keyframe mapped at frame %d from %d frames: median rel error %.4f\n",
                  i, fr.mapper_frames, e);
      EXPECT_LT(e, 0.15);
    }
    if (fr.new_keyframe && i > 0) {
      EXPECT_TRUE(fr.keyframe_mapped);
      EXPECT_EQ(fr.depth_source, KeyframeDepthSource::kMapped);
      EXPECT_EQ(fr.keyframe_frame, i);
      ++mapped_keyframes;
      const double e = median_rel_error(r.sys.keyframe_depth(), s.depth[static_cast<size_t>(i)],
                                        static_cast<size_t>(W * H));
      std::printf("keyframe %d at frame %d (%s), mapped from %d frames: median rel error %.4f\n",
                  fr.keyframe_id, i, tracking::keyframe_reason_name(fr.reason), fr.mapper_frames,
                  e);
      EXPECT_LT(e, 0.2);
    }
    EXPECT_FALSE(fr.lost) << "frame " << i << " failure bits " << fr.track.failure_reasons;
    max_t_err =
        std::max(max_t_err, (fr.world_to_camera.t - s.pose[static_cast<size_t>(i)].t).norm());
  }
  EXPECT_EQ(bootstrap_done_at, o.bootstrap_frames);
  EXPECT_GE(mapped_keyframes, 1);
  EXPECT_LT(max_t_err, 1e-3);
  EXPECT_EQ(r.sys.state(), SystemState::kTracking);
  std::printf("oracle loop: %d frames, %d keyframes, max translation error %.2e m\n", N,
              r.sys.keyframes(), max_t_err);
}

TEST(SystemOracle, SensorDepthBootstrapAndRefinement) {
  const int W = 128, H = 96, N = 12;
  const Seq s = render(W, H, N, 3, 10.0);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  o.refine_every = 2;
  OracleRun r;
  init_oracle(o, &r);
  int refinements = 0;
  for (int i = 0; i < N; ++i) {
    r.motion.truth = s.pose[static_cast<size_t>(i)];
    SystemFrameResult fr;
    ASSERT_EQ(r.sys.feed_frame(s.rgb[static_cast<size_t>(i)].data(),
                               s.inv[static_cast<size_t>(i)].data(), &fr),
              Status::kOk);
    if (i == 0) {
      EXPECT_EQ(fr.state, SystemState::kTracking);
      EXPECT_EQ(fr.depth_source, KeyframeDepthSource::kSensor);
    } else if (fr.new_keyframe) {
      EXPECT_EQ(fr.depth_source, KeyframeDepthSource::kMapped);  // later keyframes are mapped
    }
    if (fr.keyframe_mapped && !fr.new_keyframe) ++refinements;
  }
  // The sensor keyframe is not re-mapped; mapped keyframes are refined every 2 frames.
  std::printf("sensor bootstrap: %d keyframes, %d refinements\n", r.sys.keyframes(), refinements);
  EXPECT_GE(r.sys.keyframes(), 2);
  EXPECT_GE(refinements, 1);
}

TEST(SystemOracle, RetrackingAndLostTrackingAreReported) {
  const int W = 128, H = 96, N = 24;
  const Seq s = render(W, H, N, 3);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  OracleRun r;
  init_oracle(o, &r);
  int first_kf2 = -1, retracked_at = -1, lost_at = -1;
  for (int i = 0; i < N; ++i) {
    r.motion.truth = s.pose[static_cast<size_t>(i)];
    // Once a second keyframe exists: one failed attempt (re-tracking against keyframe 0 then
    // succeeds), and a few frames later every attempt fails (lost -> new bootstrap).
    if (first_kf2 >= 0 && i == first_kf2 + 2) r.motion.fail_calls = 1;
    if (first_kf2 >= 0 && i == first_kf2 + 5) r.motion.fail_calls = 100;
    SystemFrameResult fr;
    ASSERT_EQ(r.sys.feed_frame(s.rgb[static_cast<size_t>(i)].data(), nullptr, &fr), Status::kOk);
    if (fr.new_keyframe && fr.keyframe_id == 1 && first_kf2 < 0) first_kf2 = i;
    if (fr.retracked) {
      retracked_at = i;
      EXPECT_TRUE(fr.tracking_failed);
      EXPECT_EQ(fr.retracked_keyframe, 0);
      EXPECT_FALSE(fr.lost);
      EXPECT_LT((fr.world_to_camera.t - s.pose[static_cast<size_t>(i)].t).norm(), 1e-3);
    }
    if (fr.lost && lost_at < 0) {
      lost_at = i;
      EXPECT_TRUE(fr.tracking_failed);
      EXPECT_TRUE(fr.new_keyframe);
      EXPECT_EQ(fr.state, SystemState::kBootstrapping);
      EXPECT_EQ(fr.lost_count, 1);
      r.motion.fail_calls = 0;
    }
  }
  ASSERT_GE(first_kf2, 0) << "no second keyframe";
  EXPECT_EQ(retracked_at, first_kf2 + 2);
  EXPECT_EQ(lost_at, first_kf2 + 5);
  std::printf("second keyframe at %d, re-tracked at %d, lost at %d; %d keyframes\n", first_kf2,
              retracked_at, lost_at, r.sys.keyframes());
}

TEST(SystemOracle, ZeroAllocationsPerFrame) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation counter inactive";
  const int W = 128, H = 96, N = 16;
  const Seq s = render(W, H, N, 3);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  o.refine_every = 3;
  OracleRun r;
  init_oracle(o, &r);
  const int64_t before = test::allocation_count();
  for (int i = 0; i < N; ++i) {
    r.motion.truth = s.pose[static_cast<size_t>(i)];
    if (i == 10) r.motion.fail_calls = 100;  // a lost frame (new bootstrap) too
    if (i == 11) r.motion.fail_calls = 0;
    SystemFrameResult fr;
    ASSERT_EQ(r.sys.feed_frame(s.rgb[static_cast<size_t>(i)].data(), nullptr, &fr), Status::kOk);
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_GE(r.sys.keyframes(), 2);
}

// ---- background mapping --------------------------------------------------------------------

// A runner that runs its task only when asked (finish_now) or waited for: the latest a task can
// finish, so the tests see exactly what the system does while a mapping is in flight.
class DeferredRunner final : public BackgroundRunner {
 public:
  int started = 0;
  void start(Task task, void* ctx) override {
    ASSERT_TRUE(task_ == nullptr) << "a second task before the first was waited for";
    task_ = task;
    ctx_ = ctx;
    ++started;
  }
  bool finished() const override { return task_ == nullptr; }
  void wait() override { finish_now(); }
  void finish_now() {
    if (task_ == nullptr) return;
    Task t = task_;
    task_ = nullptr;
    t(ctx_);
  }

 private:
  Task task_ = nullptr;
  void* ctx_ = nullptr;
};

struct FrameLog {
  std::vector<SystemFrameResult> r;
  std::vector<std::vector<float>> kf_depth;  // the active keyframe's depth after each frame
};

void run_oracle(const Seq& s, const SystemOptions& o, FrameLog* log, OracleRun* r,
                const std::function<void(int, SystemFrameResult*)>& after = nullptr) {
  init_oracle(o, r);
  const size_t P = static_cast<size_t>(s.w * s.h);
  for (size_t i = 0; i < s.rgb.size(); ++i) {
    r->motion.truth = s.pose[i];
    SystemFrameResult fr;
    ASSERT_EQ(r->sys.feed_frame(s.rgb[i].data(), nullptr, &fr), Status::kOk)
        << r->sys.last_error().message();
    if (after) after(static_cast<int>(i), &fr);
    log->r.push_back(fr);
    const float* d = r->sys.keyframe_depth();
    log->kf_depth.emplace_back(d, d + P);
  }
}

// The oracle loop's options for `s` with `runner` and its activation rule.
SystemOptions background_options(const Seq& s, BackgroundRunner* runner, int32_t after) {
  SystemOptions o = oracle_options(s.w, s.h);
  o.init_pose = s.pose[0];
  o.mapping_runner = runner;
  o.activate_after_frames = after;
  return o;
}

TEST(SystemBackground, KeyframeActivatesAfterItsLagWithTheDepthMappedAtItsFrame) {
  const int W = 128, H = 96, N = 30, kLag = 3;
  const Seq s = render(W, H, N, 3, 10.0);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  DeferredRunner runner;  // declared first: it must outlive the systems
  FrameLog sync_log, bg_log;
  OracleRun sync_run, bg_run;
  run_oracle(s, o, &sync_log, &sync_run);
  o.mapping_runner = &runner;
  o.activate_after_frames = kLag;
  run_oracle(s, o, &bg_log, &bg_run);
  // The first keyframe after the bootstrap is made at the same frame in both runs (the poses are
  // the oracle's so far); sync maps and activates it there, background kLag frames later.
  int k = -1;
  for (int i = 0; i < N && k < 0; ++i) {
    if (sync_log.r[i].new_keyframe && sync_log.r[i].keyframe_id == 1) k = i;
  }
  ASSERT_GT(k, 0) << "no second keyframe in the sync run";
  ASSERT_LT(k + kLag, N);
  const SystemFrameResult& start = bg_log.r[static_cast<size_t>(k)];
  EXPECT_TRUE(start.mapping_started);
  EXPECT_FALSE(start.new_keyframe);
  EXPECT_FALSE(start.keyframe_mapped);
  EXPECT_EQ(start.mapping_keyframe, 1);
  EXPECT_EQ(start.keyframe_id, 0);  // tracking goes on against keyframe 0
  for (int i = k + 1; i < k + kLag; ++i) {
    const SystemFrameResult& fr = bg_log.r[static_cast<size_t>(i)];
    EXPECT_EQ(fr.keyframe_id, 0) << "frame " << i;
    EXPECT_EQ(fr.mapping_keyframe, 1) << "frame " << i;
    EXPECT_FALSE(fr.new_keyframe) << "frame " << i;  // no keyframe decision while mapping
    EXPECT_FALSE(fr.mapping_started) << "frame " << i;
  }
  const SystemFrameResult& act = bg_log.r[static_cast<size_t>(k + kLag)];
  EXPECT_TRUE(act.new_keyframe);
  EXPECT_TRUE(act.keyframe_mapped);
  EXPECT_TRUE(act.waited_for_mapping);  // the deferred runner had not run it
  EXPECT_EQ(act.keyframe_id, 1);
  EXPECT_EQ(act.keyframe_frame, k);
  EXPECT_NE(act.mapping_keyframe, 1);  // (the policy may start the next one at once)
  EXPECT_EQ(act.depth_source, KeyframeDepthSource::kMapped);
  // The depth is the one the sync run mapped from the same buffer at frame k, bit for bit: the
  // frames that arrived meanwhile waited in the queue.
  EXPECT_EQ(std::memcmp(bg_log.kf_depth[static_cast<size_t>(k + kLag)].data(),
                        sync_log.kf_depth[static_cast<size_t>(k)].data(),
                        static_cast<size_t>(W * H) * sizeof(float)),
            0);
  // ... and then entered the mapper in order: its buffer holds the sync run's frames.
  EXPECT_EQ(act.mapper_frames, sync_log.r[static_cast<size_t>(k + kLag)].mapper_frames);
  EXPECT_GE(runner.started, 2);
  double max_t_err = 0;
  for (int i = 0; i < N; ++i) {
    const SystemFrameResult& fr = bg_log.r[static_cast<size_t>(i)];
    EXPECT_FALSE(fr.lost) << "frame " << i;
    max_t_err =
        std::max(max_t_err, (fr.world_to_camera.t - s.pose[static_cast<size_t>(i)].t).norm());
  }
  EXPECT_LT(max_t_err, 1e-3);
  std::printf(
      "background mapping, lag %d: keyframe 1 made at frame %d, active at %d; %d "
      "keyframes (sync %d), %d mappings started\n",
      kLag, k, k + kLag, bg_run.sys.keyframes(), sync_run.sys.keyframes(), runner.started);
}

TEST(SystemBackground, ARealThreadGivesTheDeferredRunnersResults) {
  const int W = 128, H = 96, N = 30;
  const Seq s = render(W, H, N, 3, 10.0);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  o.refine_every = 4;
  o.activate_after_frames = 2;
  DeferredRunner deferred;
  BackgroundThread thread;  // both declared first: they must outlive the systems
  ASSERT_EQ(thread.start_thread(), Status::kOk);
  o.mapping_runner = &deferred;
  FrameLog a, b;
  OracleRun ra, rb;
  run_oracle(s, o, &a, &ra);
  o.mapping_runner = &thread;
  run_oracle(s, o, &b, &rb);
  int refinements = 0, waits = 0;
  for (size_t i = 0; i < a.r.size(); ++i) {
    EXPECT_EQ(a.r[i].world_to_camera.t, b.r[i].world_to_camera.t) << "frame " << i;
    EXPECT_EQ(a.r[i].world_to_camera.R, b.r[i].world_to_camera.R) << "frame " << i;
    EXPECT_EQ(a.r[i].keyframe_id, b.r[i].keyframe_id) << "frame " << i;
    EXPECT_EQ(a.r[i].mapping_keyframe, b.r[i].mapping_keyframe) << "frame " << i;
    EXPECT_EQ(a.r[i].mapper_frames, b.r[i].mapper_frames) << "frame " << i;
    EXPECT_EQ(a.kf_depth[i], b.kf_depth[i]) << "frame " << i;
    refinements += b.r[i].keyframe_mapped && !b.r[i].new_keyframe && !b.r[i].bootstrap_completed;
    waits += b.r[i].waited_for_mapping;
  }
  EXPECT_GE(refinements, 1);
  std::printf(
      "real thread = deferred runner over %d frames: %d keyframes, %d refinements, %d "
      "frames waited for the thread\n",
      N, rb.sys.keyframes(), refinements, waits);
}

TEST(SystemBackground, WithoutALagTheKeyframeIsUsedOnceItsMappingHasFinished) {
  const int W = 128, H = 96, N = 30;
  const Seq s = render(W, H, N, 3, 10.0);
  DeferredRunner runner;
  const SystemOptions o = background_options(s, &runner, 0);
  FrameLog log;
  OracleRun r;
  int started_at = -1, finish_at = -1, active_at = -1;
  run_oracle(s, o, &log, &r, [&](int i, SystemFrameResult* fr) {
    if (fr->mapping_started && started_at < 0) {
      started_at = i;
      finish_at = i + 6;  // the "thread" takes 6 frames
    }
    if (i == finish_at) runner.finish_now();
    if (fr->keyframe_mapped && started_at >= 0 && active_at < 0) active_at = i;
  });
  ASSERT_GE(started_at, 0);
  for (int i = started_at; i <= finish_at; ++i) {
    EXPECT_EQ(log.r[static_cast<size_t>(i)].mapping_keyframe, 1) << "frame " << i;
    EXPECT_FALSE(log.r[static_cast<size_t>(i)].waited_for_mapping);
  }
  EXPECT_EQ(active_at, finish_at + 1);  // the first frame that finds it finished
  EXPECT_EQ(log.r[static_cast<size_t>(active_at)].keyframe_id, 1);
}

TEST(SystemBackground, FailureWhileMappingFinishesItThenRetracksOrBootstraps) {
  const int W = 128, H = 96, N = 30;
  const Seq s = render(W, H, N, 3, 10.0);
  DeferredRunner runner;
  const SystemOptions o = background_options(s, &runner, 4);
  FrameLog log;
  OracleRun r;
  int started_at = -1, lost_at = -1;
  run_oracle(s, o, &log, &r, [&](int i, SystemFrameResult* fr) {
    if (fr->mapping_started && started_at < 0) {
      started_at = i;
      r.motion.fail_calls = 100;  // the next frames fail against every keyframe
    }
    if (fr->lost && lost_at < 0) {
      lost_at = i;
      r.motion.fail_calls = 0;
    }
  });
  ASSERT_GE(started_at, 0);
  EXPECT_EQ(lost_at, started_at + 1);
  const SystemFrameResult& fr = log.r[static_cast<size_t>(lost_at)];
  EXPECT_TRUE(fr.keyframe_mapped);  // the mapping was finished first ...
  EXPECT_EQ(fr.mapping_keyframe, -1);
  EXPECT_EQ(fr.state, SystemState::kBootstrapping);  // ... then a new bootstrap started
}

TEST(SystemBackground, BadOptionsAreNamed) {
  DeferredRunner runner;
  SystemOptions o = oracle_options(128, 96);
  o.mapping_runner = &runner;
  o.stored_keyframes = 1;
  size_t bytes = 0;
  ErrorInfo err;
  EXPECT_EQ(DeepTamSystem::required_arena_bytes(o, &bytes, &err), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(err.message(), "stored_keyframes >= 2"), nullptr) << err.message();
  o.stored_keyframes = 2;
  o.activate_after_frames = -1;
  EXPECT_EQ(DeepTamSystem::required_arena_bytes(o, &bytes, &err), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(err.message(), "activate_after_frames"), nullptr) << err.message();
  // The queue of frames is planned in the arena: exactly the mapper's capacity of images.
  o.activate_after_frames = 2;
  size_t with = 0, without = 0;
  ASSERT_EQ(DeepTamSystem::required_arena_bytes(o, &with, &err), Status::kOk);
  o.mapping_runner = nullptr;
  ASSERT_EQ(DeepTamSystem::required_arena_bytes(o, &without, &err), Status::kOk);
  EXPECT_EQ(with - without, static_cast<size_t>(o.mapper.cost_volume.frames) *
                                ((static_cast<size_t>(128 * 96 * 3) + 63) / 64 * 64));
}

TEST(SystemBackground, ZeroAllocationsPerFrameOnARealThread) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation counter inactive";
  const int W = 128, H = 96, N = 20;
  const Seq s = render(W, H, N, 3, 10.0);
  SystemOptions o = oracle_options(W, H);
  o.init_pose = s.pose[0];
  o.refine_every = 3;
  BackgroundThread thread;
  ASSERT_EQ(thread.start_thread(), Status::kOk);
  o.mapping_runner = &thread;
  o.activate_after_frames = 2;
  OracleRun r;
  init_oracle(o, &r);
  const int64_t before = test::allocation_count();
  int started = 0;
  for (int i = 0; i < N; ++i) {
    r.motion.truth = s.pose[static_cast<size_t>(i)];
    SystemFrameResult fr;
    ASSERT_EQ(r.sys.feed_frame(s.rgb[static_cast<size_t>(i)].data(), nullptr, &fr), Status::kOk);
    started += fr.mapping_started;
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_GE(started, 2);
}

// ---- random-weight float networks ----------------------------------------------------------

struct Models {
  quant::ModelBlob blob[6];
  ModelView track[3], map[3];
};

void build_models(Models* m) {
  const char* arch[6] = {"tracking1",  "tracking2",  "tracking3",
                         "mapping_fb", "mapping_nb", "mapping_refine"};
  for (int i = 0; i < 6; ++i) {
    quant::NetConfig c;
    c.arch = arch[i];
    c.width = 0.0625;
    c.labels = 8;
    quant::DtqWriter w;
    std::string error;
    ASSERT_EQ(quant::build_network(c, quant::random_weights(11), &w, &error), Status::kOk) << error;
    ASSERT_EQ(m->blob[i].assign(w, &error), Status::kOk) << error;
    ModelView* v = i < 3 ? &m->track[i] : &m->map[i - 3];
    ASSERT_EQ(ModelView::parse(m->blob[i].data(), m->blob[i].size(), v), Status::kOk);
  }
}

TEST(SystemNetworks, FullLoopRunsAndIsDeterministic) {
  const int N = 6;
  const Seq s = render(320, 240, N, 4);
  Models m;
  build_models(&m);
  SystemOptions o;
  o.mapper.cost_volume.labels = 8;
  o.mapper.cost_volume.frames = 4;
  o.nb_iterations = 1;
  o.bootstrap_frames = 2;
  o.bootstrap_min_baseline_m = 0;
  o.init_pose = s.pose[0];
  // Random weights give meaningless spreads: only the non-finite rule stays on.
  o.tracker.quality.max_translation_spread_m = 0;
  o.tracker.quality.max_rotation_spread_rad = 0;
  o.tracker.quality.min_rendered_fraction = 0;
  o.tracker.quality.max_frame_translation_m = 0;
  o.tracker.quality.max_frame_rotation_rad = 0;
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  ASSERT_EQ(DeepTamSystem::required_arena_bytes(m.track, m.map, k, k.runnable, o, &bytes, &err),
            Status::kOk)
      << err.message();
  Arena a1 = make_arena(bytes), a2 = make_arena(bytes);
  DeepTamSystem s1, s2;
  ASSERT_EQ(s1.init(m.track, m.map, k, {a1.get(), bytes}, o), Status::kOk)
      << s1.last_error().message();
  ASSERT_EQ(s2.init(m.track, m.map, k, {a2.get(), bytes}, o), Status::kOk);
  // Wrong order of the mapping models is a clear error.
  {
    const ModelView swapped[3] = {m.map[1], m.map[0], m.map[2]};
    DeepTamSystem bad;
    EXPECT_EQ(bad.init(m.track, swapped, k, {a2.get(), bytes}, o), Status::kInvalidArgument);
    EXPECT_NE(std::strstr(bad.last_error().message(), "mapping_fb"), nullptr)
        << bad.last_error().message();
    ASSERT_EQ(s2.init(m.track, m.map, k, {a2.get(), bytes}, o), Status::kOk);
  }
  int mapped = 0;
  const int64_t before = test::allocation_count();
  for (int i = 0; i < N; ++i) {
    SystemFrameResult r1, r2;
    ASSERT_EQ(s1.feed_frame(s.rgb[static_cast<size_t>(i)].data(), nullptr, &r1), Status::kOk)
        << s1.last_error().message();
    ASSERT_EQ(s2.feed_frame(s.rgb[static_cast<size_t>(i)].data(), nullptr, &r2), Status::kOk);
    EXPECT_EQ(r1.world_to_camera.t, r2.world_to_camera.t);
    EXPECT_EQ(r1.state, r2.state);
    mapped += r1.keyframe_mapped;
  }
  if (test::alloc_counter_active()) EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_GE(mapped, 1);
  EXPECT_EQ(std::memcmp(s1.keyframe_depth(), s2.keyframe_depth(), 320 * 240 * sizeof(float)), 0);
  std::printf(
      "network loop (random float weights, width 0.0625, 8 labels): arena %zu bytes, %d "
      "keyframes, %d mappings, state %s\n",
      bytes, s1.keyframes(), mapped, system_state_name(s1.state()));
}

}  // namespace
}  // namespace system
}  // namespace deeptam
