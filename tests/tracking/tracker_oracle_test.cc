// Tracker plumbing with the networks replaced by an oracle (issue 5, acceptance 2): on a rendered
// sequence with known poses, an oracle that returns the true increment (imperfectly at the coarse
// levels) must make the sequence loop reproduce the true trajectory; composition order, frames,
// the previous-pose guess, keyframe switching and the hypothesis covariance are checked, and the
// per-frame loop allocates nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/tracking/tracker.h"
#include "host/synthetic/synthetic_source.h"
#include "tests/support/alloc_counter.h"

namespace deeptam {
namespace tracking {
namespace {

using geometry::ImageFormat;
using geometry::ImageRef;
using geometry::RelativePose;
using geometry::Se3;

constexpr int kW = 320, kH = 240;

struct AlignedDeleter {
  void operator()(void* p) const { std::free(p); }
};
using Arena = std::unique_ptr<uint8_t, AlignedDeleter>;
Arena make_arena(size_t bytes) {
  return Arena(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64)));
}

Se3 to_se3(const Eigen::Isometry3d& T) {
  Se3 p;
  p.R = T.linear();
  p.t = T.translation();
  return p;
}

double rotation_error_rad(const Se3& a, const Se3& b) {
  // Accurate also for tiny angles (the angle-axis conversion returns 0 below 1e-6 rad).
  return Eigen::Quaterniond(a.R).angularDistance(Eigen::Quaterniond(b.R));
}

struct Sequence {
  std::vector<std::vector<uint8_t>> rgb;
  std::vector<std::vector<float>> inverse_depth;
  std::vector<Se3> world_to_camera;
};

// Renders `frames` frames of one synthetic scene at 320x240 (canonical intrinsics).
void render_sequence(uint64_t seed, int frames, Sequence* seq) {
  synthetic::SyntheticConfig cfg;
  cfg.seed = seed;
  cfg.frames = frames;
  cfg.width = kW;
  cfg.height = kH;
  cfg.trajectory.fps = 10.0;  // larger motion per frame: several keyframes in a short sequence
  cfg.trajectory.kind = synthetic::TrajectoryKind::kHandheld;
  synthetic::SyntheticSource src;
  ASSERT_EQ(src.open(cfg), Status::kOk);
  std::vector<float> depth(kW * kH);
  for (int i = 0; i < frames; ++i) {
    seq->rgb.emplace_back(kW * kH * 3);
    seq->inverse_depth.emplace_back(kW * kH);
    synthetic::Frame f;
    f.rgb = seq->rgb.back().data();
    f.depth = depth.data();
    ASSERT_EQ(src.render(0, i, &f), Status::kOk);
    geometry::depth_to_inverse(depth.data(), depth.size(), seq->inverse_depth.back().data());
    seq->world_to_camera.push_back(to_se3(f.T_w2c()));
  }
}

// Returns the true increment of each level. Level l returns fraction[l-1] of the true remaining
// motion (angle-axis and translation scaled), so the coarse levels are imperfect and only the
// composition of all three reproduces the truth. The 64 hypotheses are the mean ± a fixed
// pattern, so their covariance is known.
class Oracle final : public MotionEstimator {
 public:
  const Tracker* tracker = nullptr;
  Se3 truth;                     // world-to-camera of the frame being tracked
  const uint8_t* rgb = nullptr;  // its image
  RelativePose expected_guess;   // level-1 input guess the tracker must use
  double fraction[kNumLevels] = {0.5, 0.75, 1.0};
  double noise = 1e-3;
  int calls = 0;
  int next_level = 1;
  double max_guess_error = 0;
  int64_t image_mismatches = 0;

  static void pattern(int j, double s, double out[6]) {
    for (int k = 0; k < 6; ++k) out[k] = s * std::sin(0.7 * (j + 1) * (k + 1) + 0.3 * k);
  }

  Status estimate(const LevelInputs& in, float* h) override {
    ++calls;
    if (in.level != next_level) return Status::kInternal;  // levels must run 1, 2, 3
    next_level = next_level % kNumLevels + 1;
    const int steps = 3 - in.level;
    if (in.width != kW >> steps || in.height != kH >> steps) return Status::kInternal;
    // The current image enters channels 11-13 (decimated: full-res pixel (x<<steps, y<<steps)).
    for (int y = 0; y < in.height; ++y) {
      for (int x = 0; x < in.width; ++x) {
        const float* px = in.flow_input + 14 * (y * in.width + x);
        const uint8_t* src = rgb + 3 * ((y << steps) * kW + (x << steps));
        for (int c = 0; c < 3; ++c) {
          if (px[11 + c] != geometry::u8_to_unit(src[c])) ++image_mismatches;
        }
      }
    }
    if (in.level == 1) {
      max_guess_error =
          std::max(max_guess_error, static_cast<double>((in.guess.r - expected_guess.r).norm() +
                                                        (in.guess.t - expected_guess.t).norm()));
    }
    const Se3 key_to_true = geometry::relative_pose(tracker->keyframe_pose(), truth);
    const Se3 guess = geometry::from_relative_pose(in.guess);
    const Se3 delta = key_to_true * guess.inverse();  // δ ∘ guess = truth (left increment)
    const double f = fraction[in.level - 1];
    const Eigen::Vector3d r = f * delta.angle_axis();
    const Eigen::Vector3d t = f * delta.t;
    const double mean[6] = {r[0], r[1], r[2], t[0], t[1], t[2]};
    for (int j = 0; j < kNumHypotheses / 2; ++j) {
      double p[6];
      pattern(j, noise, p);
      for (int k = 0; k < 6; ++k) {
        h[6 * j + k] = static_cast<float>(mean[k] + p[k]);
        h[6 * (j + 32) + k] = static_cast<float>(mean[k] - p[k]);
      }
    }
    return Status::kOk;
  }

  Matrix6d expected_covariance() const {
    Matrix6d c = Matrix6d::Zero();
    for (int j = 0; j < kNumHypotheses / 2; ++j) {
      double p[6];
      pattern(j, noise, p);
      const Eigen::Map<const Vector6d> v(p);
      c += 2.0 * v * v.transpose();
    }
    return c / kNumHypotheses;
  }
};

class OracleTrackerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    seq_ = new Sequence;
    render_sequence(11, kFrames, seq_);
  }
  static void TearDownTestSuite() {
    delete seq_;
    seq_ = nullptr;
  }
  static constexpr int kFrames = 40;
  static Sequence* seq_;
};
Sequence* OracleTrackerTest::seq_ = nullptr;

TEST_F(OracleTrackerTest, ReproducesTrueTrajectoryWithKeyframeSwitching) {
  ASSERT_EQ(static_cast<int>(seq_->rgb.size()), kFrames);
  Oracle oracle;
  TrackerOptions opt;
  opt.iterations = 1;                       // the oracle scripts the guesses of one pass
  opt.quality.max_frame_translation_m = 0;  // the oracle is exact: only check the plumbing
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(opt, &bytes), Status::kOk);
  Arena arena = make_arena(bytes);
  Tracker tracker;
  ASSERT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes}, opt), Status::kOk)
      << tracker.last_error().message();
  oracle.tracker = &tracker;

  SequenceOptions so;
  so.init_pose = seq_->world_to_camera[0];
  so.policy.valid_pixel_ratio = 0;  // distance/angle rules only: expected switches from GT poses
  SequenceTracker st;
  ASSERT_EQ(st.init(&tracker, so), Status::kOk);

  // Keyframes the policy must select on the true trajectory.
  const KeyframePolicy policy(so.policy);
  std::vector<int> expected_keyframes{0};
  Se3 key = seq_->world_to_camera[0];
  for (int i = 1; i < kFrames; ++i) {
    if (policy.evaluate(key, seq_->world_to_camera[i], 0, 0) != KeyframeReason::kNone) {
      expected_keyframes.push_back(i);
      key = seq_->world_to_camera[i];
    }
  }
  ASSERT_GE(expected_keyframes.size(), 3u) << "sequence too slow to exercise keyframe switching";

  std::vector<int> keyframes;
  double max_t = 0, max_r = 0;
  const Matrix6d cov = oracle.expected_covariance();
  for (int i = 0; i < kFrames; ++i) {
    oracle.truth = seq_->world_to_camera[i];
    oracle.rgb = seq_->rgb[i].data();
    if (tracker.has_keyframe()) {
      oracle.expected_guess = geometry::to_relative_pose(
          geometry::relative_pose(tracker.keyframe_pose(), st.last_pose()));
    }
    FrameResult fr;
    const ImageRef im{seq_->rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH};
    ASSERT_EQ(st.feed_frame(im, seq_->inverse_depth[i].data(), &fr), Status::kOk)
        << tracker.last_error().message();
    if (fr.new_keyframe) keyframes.push_back(i);
    const Se3& est = fr.world_to_camera;
    const Se3& gt = seq_->world_to_camera[i];
    const double et = (est.camera_centre() - gt.camera_centre()).norm();
    const double er = rotation_error_rad(est, gt);
    max_t = std::max(max_t, et);
    max_r = std::max(max_r, er);
    if (i == 0) {
      EXPECT_FALSE(fr.tracked);
      continue;
    }
    ASSERT_TRUE(fr.tracked);
    const TrackResult& r = fr.track;
    // Each level's guess is the previous level's result.
    EXPECT_EQ(r.levels[1].guess.r, r.levels[0].result.r);
    EXPECT_EQ(r.levels[2].guess.t, r.levels[1].result.t);
    // Covariance without the epsilon, identical at every level.
    for (int l = 0; l < kNumLevels; ++l) {
      EXPECT_LT((r.levels[l].covariance - cov).cwiseAbs().maxCoeff(), 1e-9) << "level " << l + 1;
    }
    EXPECT_NEAR(r.levels[2].translation_spread_m, std::sqrt(cov.bottomRightCorner<3, 3>().trace()),
                1e-6);
    EXPECT_FALSE(r.failed) << "reasons " << r.failure_reasons;
    // Quality sums the normalized spreads of all three levels (reference spreads 0.01).
    const double spreads = std::sqrt(cov.bottomRightCorner<3, 3>().trace()) / 0.01 +
                           std::sqrt(cov.topLeftCorner<3, 3>().trace()) / 0.01;
    EXPECT_NEAR(r.quality, 1.0 / (1.0 + 3.0 * spreads), 1e-6);  // Σ matches to 1e-9, /0.01
    EXPECT_GT(r.rendered_pixels, 0);
    EXPECT_EQ(r.key_valid_pixels, tracker.keyframe_valid_pixels());
  }
  std::printf(
      "oracle: %d frames, %zu keyframes, max position error %.3g m, max rotation error "
      "%.3g rad\n",
      kFrames, keyframes.size(), max_t, max_r);
  // float32 composition: ~1e-8 observed. A right-multiplied increment (guess ∘ δ) gives ~4e-5.
  EXPECT_LT(max_t, 1e-6);
  EXPECT_LT(max_r, 1e-6);
  EXPECT_EQ(keyframes, expected_keyframes);
  EXPECT_EQ(oracle.calls, 3 * (kFrames - 1));
  EXPECT_EQ(oracle.image_mismatches, 0);
  EXPECT_LT(oracle.max_guess_error, 1e-6);
}

// One frame from a guess that is neither the keyframe nor the truth, with coarse levels that
// return half of the remaining motion: only δ ∘ guess composition (left increment, §4.6) in the
// order 1, 2, 3 reproduces the truth.
TEST_F(OracleTrackerTest, SingleFrameLeftComposition) {
  Oracle oracle;
  oracle.fraction[0] = 0.5;
  oracle.fraction[1] = 0.5;
  TrackerOptions opt;
  opt.iterations = 1;  // the oracle scripts the guesses of one pass
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(opt, &bytes), Status::kOk);
  Arena arena = make_arena(bytes);
  Tracker tracker;
  ASSERT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes}, opt), Status::kOk);
  oracle.tracker = &tracker;
  const ImageRef key{seq_->rgb[0].data(), ImageFormat::kRgbU8Hwc, kW, kH};
  ASSERT_EQ(tracker.set_keyframe(key, seq_->inverse_depth[0].data(), seq_->world_to_camera[0]),
            Status::kOk);
  const int i = 6;
  oracle.truth = seq_->world_to_camera[i];
  oracle.rgb = seq_->rgb[i].data();
  const Se3 guess = seq_->world_to_camera[2];
  oracle.expected_guess =
      geometry::to_relative_pose(geometry::relative_pose(seq_->world_to_camera[0], guess));
  TrackResult r;
  const ImageRef im{seq_->rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH};
  ASSERT_EQ(tracker.track(im, guess, &r), Status::kOk);
  EXPECT_LT(oracle.max_guess_error, 1e-6);
  EXPECT_LT((r.world_to_current.camera_centre() - oracle.truth.camera_centre()).norm(), 1e-6);
  EXPECT_LT(rotation_error_rad(r.world_to_current, oracle.truth), 1e-6);
  // key_to_current is T_C ∘ T_K⁻¹.
  const Se3 rel = geometry::relative_pose(seq_->world_to_camera[0], oracle.truth);
  EXPECT_LT((r.key_to_current.t - rel.t).norm(), 1e-6);
  // Each level's result is compose_increment(guess, increment), and feeds the next level.
  for (int l = 0; l < kNumLevels; ++l) {
    const RelativePose c = geometry::compose_increment(r.levels[l].guess, r.levels[l].increment);
    EXPECT_EQ(c.r, r.levels[l].result.r);
    EXPECT_EQ(c.t, r.levels[l].result.t);
  }
  EXPECT_GT(r.levels[0].increment.t.norm(), 1e-4f);  // the coarse levels did move
}

TEST_F(OracleTrackerTest, ZeroAllocationsPerFrame) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation counter inactive";
  Oracle oracle;
  TrackerOptions opt;
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(opt, &bytes), Status::kOk);
  Arena arena = make_arena(bytes);
  Tracker tracker;
  ASSERT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes}, opt), Status::kOk);
  oracle.tracker = &tracker;
  SequenceOptions so;
  so.init_pose = seq_->world_to_camera[0];
  SequenceTracker st;
  ASSERT_EQ(st.init(&tracker, so), Status::kOk);
  FrameResult fr;
  int64_t before = 0;
  for (int i = 0; i < kFrames; ++i) {
    if (i == 1) before = test::allocation_count();
    oracle.truth = seq_->world_to_camera[i];
    oracle.rgb = seq_->rgb[i].data();
    const ImageRef im{seq_->rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH};
    ASSERT_EQ(st.feed_frame(im, seq_->inverse_depth[i].data(), &fr), Status::kOk);
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_GE(st.keyframes(), 2);
}

TEST_F(OracleTrackerTest, FloatKeyframeImageMatchesU8) {
  Oracle oracle;
  TrackerOptions opt;
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(opt, &bytes), Status::kOk);
  Arena arena = make_arena(bytes);
  Tracker tracker;
  ASSERT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes}, opt), Status::kOk);
  oracle.tracker = &tracker;
  std::vector<float> chw(3 * kW * kH);
  for (int p = 0; p < kW * kH; ++p) {
    for (int c = 0; c < 3; ++c)
      chw[c * kW * kH + p] = geometry::u8_to_unit(seq_->rgb[0][3 * p + c]);
  }
  TrackResult a, b;
  const int i = 3;
  oracle.truth = seq_->world_to_camera[i];
  oracle.rgb = seq_->rgb[i].data();
  const ImageRef im{seq_->rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH};
  ASSERT_EQ(tracker.set_keyframe(ImageRef{seq_->rgb[0].data(), ImageFormat::kRgbU8Hwc, kW, kH},
                                 seq_->inverse_depth[0].data(), seq_->world_to_camera[0]),
            Status::kOk);
  ASSERT_EQ(tracker.track(im, seq_->world_to_camera[0], &a), Status::kOk);
  ASSERT_EQ(tracker.set_keyframe(ImageRef{chw.data(), ImageFormat::kRgbF32Chw, kW, kH},
                                 seq_->inverse_depth[0].data(), seq_->world_to_camera[0]),
            Status::kOk);
  ASSERT_EQ(tracker.track(im, seq_->world_to_camera[0], &b), Status::kOk);
  EXPECT_EQ(a.rendered_pixels, b.rendered_pixels);
  EXPECT_EQ(a.key_to_current.t, b.key_to_current.t);
}

TEST(TrackerArgs, Errors) {
  Oracle oracle;
  TrackerOptions opt;
  size_t bytes = 0;
  ASSERT_EQ(Tracker::required_arena_bytes(opt, &bytes), Status::kOk);
  Arena arena = make_arena(bytes + 64);
  Tracker tracker;
  EXPECT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes - 1}, opt), Status::kArenaTooSmall);
  EXPECT_NE(std::string(tracker.last_error().message()).find("1 missing"), std::string::npos)
      << tracker.last_error().message();
  EXPECT_EQ(tracker.init(&oracle, ByteSpan{arena.get() + 1, bytes}, opt), Status::kMisaligned);
  TrackerOptions bad = opt;
  bad.width = 321;
  EXPECT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes}, bad), Status::kInvalidArgument);
  ASSERT_EQ(tracker.init(&oracle, ByteSpan{arena.get(), bytes}, opt), Status::kOk);
  std::vector<uint8_t> rgb(kW * kH * 3, 100);
  TrackResult r;
  EXPECT_EQ(tracker.track(ImageRef{rgb.data(), ImageFormat::kRgbU8Hwc, kW, kH}, Se3{}, &r),
            Status::kInvalidArgument);  // no keyframe
  std::vector<float> d(kW * kH, 0.5f);
  EXPECT_EQ(
      tracker.set_keyframe(ImageRef{rgb.data(), ImageFormat::kRgbU8Hwc, 160, 120}, d.data(), Se3{}),
      Status::kInvalidArgument);
  EXPECT_EQ(
      tracker.set_keyframe(ImageRef{rgb.data(), ImageFormat::kRgbU8Hwc, kW, kH}, d.data(), Se3{}),
      Status::kOk);
  EXPECT_EQ(tracker.keyframe_valid_pixels(), kW * kH);
}

}  // namespace
}  // namespace tracking
}  // namespace deeptam
