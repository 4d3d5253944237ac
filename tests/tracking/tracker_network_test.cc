// The Tracker's network path: model checks (a wrong model is rejected with a clear message), end
// to end on float graphs with random weights (width 0.125), determinism, arena sizing and zero
// heap allocations per frame.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/tracking/tracker.h"
#include "host/synthetic/synthetic_source.h"
#include "quant/deeptam_graphs.h"
#include "tests/support/alloc_counter.h"

namespace deeptam {
namespace tracking {
namespace {

using geometry::ImageFormat;
using geometry::ImageRef;
using geometry::Se3;

constexpr int kW = 320, kH = 240;
constexpr double kWidth = 0.125;

struct AlignedDeleter {
  void operator()(void* p) const { std::free(p); }
};
using Arena = std::unique_ptr<uint8_t, AlignedDeleter>;
Arena make_arena(size_t bytes) {
  return Arena(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64)));
}

struct Net {
  quant::ModelBlob blob;
  ModelView model;
};

void build(const std::string& arch, uint32_t seed, Net* out,
           void (*tweak)(quant::DtqWriter*) = nullptr) {
  quant::NetConfig cfg;
  cfg.arch = arch;
  cfg.width = kWidth;
  cfg.labels = 8;
  quant::DtqWriter w;
  std::string error;
  ASSERT_EQ(quant::build_network(cfg, quant::random_weights(seed), &w, &error), Status::kOk)
      << error;
  if (tweak != nullptr) tweak(&w);
  ASSERT_EQ(out->blob.assign(w, &error), Status::kOk) << error;
  ErrorInfo err;
  ASSERT_EQ(ModelView::parse(out->blob.data(), out->blob.size(), &out->model, &err), Status::kOk)
      << err.message();
}

struct Frames {
  std::vector<std::vector<uint8_t>> rgb;
  std::vector<std::vector<float>> inverse_depth;
  std::vector<Se3> pose;
};

class NetworkTrackerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    nets_ = new Net[3];
    for (int l = 0; l < 3; ++l) build("tracking" + std::to_string(l + 1), 7, &nets_[l]);
    frames_ = new Frames;
    synthetic::SyntheticConfig cfg;
    cfg.seed = 3;
    cfg.frames = kFrames;
    synthetic::SyntheticSource src;
    ASSERT_EQ(src.open(cfg), Status::kOk);
    std::vector<float> depth(kW * kH);
    for (int i = 0; i < kFrames; ++i) {
      frames_->rgb.emplace_back(kW * kH * 3);
      frames_->inverse_depth.emplace_back(kW * kH);
      synthetic::Frame f;
      f.rgb = frames_->rgb.back().data();
      f.depth = depth.data();
      ASSERT_EQ(src.render(0, i, &f), Status::kOk);
      geometry::depth_to_inverse(depth.data(), depth.size(), frames_->inverse_depth.back().data());
      Se3 p;
      p.R = f.T_w2c().linear();
      p.t = f.T_w2c().translation();
      frames_->pose.push_back(p);
    }
  }
  static void TearDownTestSuite() {
    delete[] nets_;
    delete frames_;
  }
  static void models(int a, int b, int c, ModelView* out) {
    out[0] = nets_[a].model;
    out[1] = nets_[b].model;
    out[2] = nets_[c].model;
  }
  // Runs the sequence driver over all frames; returns the poses.
  static void run_sequence(Tracker* tracker, std::vector<FrameResult>* results) {
    SequenceTracker st;
    SequenceOptions so;
    so.init_pose = frames_->pose[0];
    ASSERT_EQ(st.init(tracker, so), Status::kOk);
    results->resize(kFrames);
    for (int i = 0; i < kFrames; ++i) {
      const ImageRef im{frames_->rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH};
      ASSERT_EQ(st.feed_frame(im, frames_->inverse_depth[i].data(), &(*results)[i]), Status::kOk)
          << tracker->last_error().message();
    }
  }
  static constexpr int kFrames = 4;
  static Net* nets_;
  static Frames* frames_;
};
Net* NetworkTrackerTest::nets_ = nullptr;
Frames* NetworkTrackerTest::frames_ = nullptr;

TEST_F(NetworkTrackerTest, RunsEndToEndAndIsDeterministic) {
  ModelView m[3];
  models(0, 1, 2, m);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  ASSERT_EQ(Tracker::required_arena_bytes(m, k, k.runnable, {}, &bytes, &err), Status::kOk)
      << err.message();
  std::printf("tracker arena (width %.3f float graphs): %zu bytes\n", kWidth, bytes);
  std::vector<FrameResult> runs[2];
  for (int run = 0; run < 2; ++run) {
    Arena arena = make_arena(bytes);
    std::memset(arena.get(), run == 0 ? 0x00 : 0xA5, bytes);  // results must not read stale bytes
    Tracker tracker;
    ASSERT_EQ(tracker.init(m, k, ByteSpan{arena.get(), bytes}), Status::kOk)
        << tracker.last_error().message();
    ASSERT_NE(tracker.engine(3), nullptr);
    ASSERT_NO_FATAL_FAILURE(run_sequence(&tracker, &runs[run]));
  }
  for (int i = 1; i < kFrames; ++i) {
    const FrameResult& a = runs[0][i];
    const FrameResult& b = runs[1][i];
    ASSERT_TRUE(a.tracked);
    for (int l = 0; l < kNumLevels; ++l) {
      EXPECT_TRUE(a.track.levels[l].increment.r.allFinite());
      EXPECT_EQ(a.track.levels[l].increment.r, b.track.levels[l].increment.r) << i << " " << l;
      EXPECT_EQ(a.track.levels[l].increment.t, b.track.levels[l].increment.t) << i << " " << l;
      EXPECT_EQ(a.track.levels[l].covariance, b.track.levels[l].covariance);
      EXPECT_GT(a.track.levels[l].covariance.trace(), 0.0);  // random nets: hypotheses differ
    }
    EXPECT_EQ(a.world_to_camera.R, b.world_to_camera.R);
    EXPECT_EQ(a.world_to_camera.t, b.world_to_camera.t);
    EXPECT_EQ(a.new_keyframe, b.new_keyframe);
    EXPECT_EQ(a.track.failure_reasons, b.track.failure_reasons);
    EXPECT_EQ(a.track.quality, b.track.quality);
  }
}

TEST_F(NetworkTrackerTest, ZeroAllocationsPerFrame) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation counter inactive";
  ModelView m[3];
  models(0, 1, 2, m);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(m, k, k.runnable, {}, &bytes), Status::kOk);
  Arena arena = make_arena(bytes);
  Tracker tracker;
  ASSERT_EQ(tracker.init(m, k, ByteSpan{arena.get(), bytes}), Status::kOk);
  SequenceTracker st;
  SequenceOptions so;
  so.init_pose = frames_->pose[0];
  so.policy.distance_threshold_m = 0;  // a new keyframe at every frame: set_keyframe too
  ASSERT_EQ(st.init(&tracker, so), Status::kOk);
  FrameResult fr;
  int64_t before = 0;
  for (int i = 0; i < kFrames; ++i) {
    if (i == 1) before = test::allocation_count();
    const ImageRef im{frames_->rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH};
    ASSERT_EQ(st.feed_frame(im, frames_->inverse_depth[i].data(), &fr), Status::kOk);
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_EQ(st.keyframes(), kFrames);
}

TEST_F(NetworkTrackerTest, ArenaTooSmall) {
  ModelView m[3];
  models(0, 1, 2, m);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(m, k, k.runnable, {}, &bytes), Status::kOk);
  Arena arena = make_arena(bytes);
  Tracker tracker;
  EXPECT_EQ(tracker.init(m, k, ByteSpan{arena.get(), bytes - 1}), Status::kArenaTooSmall);
  EXPECT_EQ(tracker.init(m, k, ByteSpan{arena.get(), bytes}), Status::kOk);
}

// TrackerOptions::levels: a two-level tracker runs levels 1 and 2 exactly as the three-level one
// does, passes level 3 through, needs no level-3 model and a smaller arena; bad counts are errors.
TEST_F(NetworkTrackerTest, FewerLevelsSkipsTheFinestLevels) {
  const KernelTable& k = default_kernels();
  ModelView full[3];
  models(0, 1, 2, full);
  ModelView two[3];
  models(0, 1, 2, two);
  two[2] = ModelView{};  // not read with levels = 2
  TrackerOptions o3;
  o3.iterations = 1;  // with more passes, pass 2 starts from different level-3 results
  TrackerOptions o2 = o3;
  o2.levels = 2;
  size_t bytes3 = 0, bytes2 = 0;
  ErrorInfo err;
  ASSERT_EQ(Tracker::required_arena_bytes(full, k, k.runnable, o3, &bytes3, &err), Status::kOk);
  ASSERT_EQ(Tracker::required_arena_bytes(two, k, k.runnable, o2, &bytes2, &err), Status::kOk)
      << err.message();
  EXPECT_LT(bytes2, bytes3);
  Arena a3 = make_arena(bytes3), a2 = make_arena(bytes2);
  Tracker t3, t2;
  ASSERT_EQ(t3.init(full, k, ByteSpan{a3.get(), bytes3}, o3), Status::kOk);
  ASSERT_EQ(t2.init(two, k, ByteSpan{a2.get(), bytes2}, o2), Status::kOk)
      << t2.last_error().message();
  EXPECT_NE(t2.engine(2), nullptr);
  EXPECT_EQ(t2.engine(3), nullptr);
  const ImageRef key{frames_->rgb[0].data(), ImageFormat::kRgbU8Hwc, kW, kH};
  const ImageRef cur{frames_->rgb[1].data(), ImageFormat::kRgbU8Hwc, kW, kH};
  for (Tracker* t : {&t3, &t2}) {
    ASSERT_EQ(t->set_keyframe(key, frames_->inverse_depth[0].data(), frames_->pose[0]),
              Status::kOk);
  }
  TrackResult r3, r2;
  ASSERT_EQ(t3.track(cur, frames_->pose[0], &r3), Status::kOk);
  ASSERT_EQ(t2.track(cur, frames_->pose[0], &r2), Status::kOk);
  for (int l = 0; l < 2; ++l) {
    EXPECT_EQ(r2.levels[l].increment.r, r3.levels[l].increment.r) << l;
    EXPECT_EQ(r2.levels[l].increment.t, r3.levels[l].increment.t) << l;
  }
  EXPECT_EQ(r2.levels[2].result.r, r2.levels[1].result.r);  // level 3 passes through
  EXPECT_EQ(r2.levels[2].result.t, r2.levels[1].result.t);
  EXPECT_EQ(r2.covariance, r2.levels[1].covariance);
  EXPECT_GT(r2.rendered_pixels, 0);
  // levels outside 1..3
  for (int bad : {0, 4}) {
    TrackerOptions ob;
    ob.levels = bad;
    size_t b = 0;
    EXPECT_EQ(Tracker::required_arena_bytes(full, k, k.runnable, ob, &b, &err),
              Status::kInvalidArgument);
    EXPECT_NE(std::string(err.message()).find("levels"), std::string::npos) << err.message();
  }
}

// Expects init and required_arena_bytes to reject `m` with a message containing `needle`.
void expect_rejected(const ModelView* m, const char* needle, const TrackerOptions& opt = {}) {
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  EXPECT_EQ(Tracker::required_arena_bytes(m, k, k.runnable, opt, &bytes, &err),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(err.message()).find(needle), std::string::npos) << err.message();
  Arena arena = make_arena(1 << 20);
  Tracker tracker;
  EXPECT_EQ(tracker.init(m, k, ByteSpan{arena.get(), 1 << 20}, opt), Status::kInvalidArgument);
  EXPECT_NE(std::string(tracker.last_error().message()).find(needle), std::string::npos)
      << tracker.last_error().message();
  EXPECT_FALSE(tracker.ready());
}

TEST_F(NetworkTrackerTest, RejectsWrongModels) {
  ModelView m[3];
  // Level 2 graph passed as level 1.
  models(1, 1, 2, m);
  expect_rejected(m, "model for level 1 is arch 'tracking2', expected 'tracking1'");
  // Levels swapped at the end.
  models(0, 2, 1, m);
  expect_rejected(m, "model for level 2 is arch 'tracking3'");
  // A mapping graph.
  Net fb;
  ASSERT_NO_FATAL_FAILURE(build("mapping_fb", 1, &fb));
  models(0, 1, 2, m);
  m[2] = fb.model;
  expect_rejected(m, "model for level 3 has role 'mapping_fb'");
  // Frame size that does not match the models' resolution.
  models(0, 1, 2, m);
  TrackerOptions big;
  big.width = 640;
  big.height = 480;
  expect_rejected(m, "level-1 model has resolution '80x60', expected '160x120'", big);
  // Metadata says level 1 but the inputs have another shape (a tampered or foreign graph).
  Net liar;
  ASSERT_NO_FATAL_FAILURE(build("tracking2", 1, &liar, [](quant::DtqWriter* w) {
    w->set_meta("arch", "tracking1");
    w->set_meta("level", "1");
    w->set_meta("resolution", "80x60");
  }));
  models(0, 1, 2, m);
  m[0] = liar.model;
  expect_rejected(m, "level-1 flow_input is f32 [1,120,160,14]");
}

}  // namespace
}  // namespace tracking
}  // namespace deeptam
