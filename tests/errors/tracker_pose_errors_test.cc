// Bad-input catalogue: poses handed to the Tracker (set_keyframe, track): NaN / Inf entries,
// rotations off orthonormal beyond geometry::kRotationTolerance (1e-3) and reflections are
// rejected; rotations within the tolerance are re-orthonormalized. Exact messages
// (tests/errors/catalogue.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include "deeptam/geometry/se3.h"
#include "deeptam/tracking/tracker.h"
#include "tests/errors/catalogue.h"

namespace deeptam {
namespace {

using test::expect_error;

class ZeroEstimator : public tracking::MotionEstimator {
 public:
  Status estimate(const tracking::LevelInputs&, float* h) override {
    std::memset(h, 0, sizeof(float) * 6 * tracking::kNumHypotheses);
    return Status::kOk;
  }
};

class TrackerPoses : public ::testing::Test {
 protected:
  void SetUp() override {
    size_t bytes = 0;
    ASSERT_EQ(tracking::Tracker::required_arena_bytes(tracking::TrackerOptions{}, &bytes),
              Status::kOk);
    ASSERT_EQ(posix_memalign(&arena_, 64, bytes), 0);
    ASSERT_EQ(tracker_.init(&estimator_, ByteSpan{arena_, bytes}), Status::kOk);
    const tracking::TrackerOptions& o = tracker_.options();
    rgb_.assign(static_cast<size_t>(o.width * o.height * 3), 128);
    depth_.assign(static_cast<size_t>(o.width * o.height), 0.5f);
    image_ = geometry::ImageRef{rgb_.data(), geometry::ImageFormat::kRgbU8Hwc, o.width, o.height};
  }
  void TearDown() override { std::free(arena_); }

  Status set_key(const geometry::Se3& pose) {
    return tracker_.set_keyframe(image_, depth_.data(), pose);
  }
  Status track(const geometry::Se3& guess) {
    tracking::TrackResult r;
    return tracker_.track(image_, guess, &r);
  }

  void* arena_ = nullptr;
  ZeroEstimator estimator_;
  tracking::Tracker tracker_;
  std::vector<uint8_t> rgb_;
  std::vector<float> depth_;
  geometry::ImageRef image_;
};

TEST_F(TrackerPoses, KeyframePoseWithNaN) {
  geometry::Se3 p;
  p.t.x() = std::numeric_limits<double>::quiet_NaN();
  const Status s = set_key(p);
  expect_error("Tracker::set_keyframe with a NaN translation", Status::kInvalidArgument, s,
               tracker_.last_error().message(),
               "tracker: keyframe pose rejected: a rotation or translation entry is NaN or Inf");
  EXPECT_FALSE(tracker_.has_keyframe());
}

TEST_F(TrackerPoses, KeyframePoseWithInf) {
  geometry::Se3 p;
  p.R(1, 2) = std::numeric_limits<double>::infinity();
  const Status s = set_key(p);
  expect_error("Tracker::set_keyframe with an Inf rotation entry", Status::kInvalidArgument, s,
               tracker_.last_error().message(),
               "tracker: keyframe pose rejected: a rotation or translation entry is NaN or Inf");
}

TEST_F(TrackerPoses, KeyframeRotationNotOrthonormal) {
  geometry::Se3 p;
  p.R *= 1.002;  // |R^T R - I| = 4e-3
  const Status s = set_key(p);
  expect_error(
      "Tracker::set_keyframe with a rotation off orthonormal by 4e-3", Status::kInvalidArgument, s,
      tracker_.last_error().message(),
      "tracker: keyframe pose rejected: the rotation is not orthonormal (|R^T R - I| > 1e-3)");
}

TEST_F(TrackerPoses, KeyframeRotationIsAReflection) {
  geometry::Se3 p;
  p.R(0, 0) = -1;
  const Status s = set_key(p);
  expect_error("Tracker::set_keyframe with a reflection (det -1)", Status::kInvalidArgument, s,
               tracker_.last_error().message(),
               "tracker: keyframe pose rejected: the rotation has det <= 0 (a reflection)");
}

TEST_F(TrackerPoses, GuessPoseWithNaN) {
  ASSERT_EQ(set_key(geometry::Se3{}), Status::kOk) << tracker_.last_error().message();
  geometry::Se3 g;
  g.R(2, 2) = std::numeric_limits<double>::quiet_NaN();
  const Status s = track(g);
  expect_error("Tracker::track with a NaN guess pose", Status::kInvalidArgument, s,
               tracker_.last_error().message(),
               "tracker: guess pose rejected: a rotation or translation entry is NaN or Inf");
}

TEST_F(TrackerPoses, GuessRotationNotOrthonormal) {
  ASSERT_EQ(set_key(geometry::Se3{}), Status::kOk) << tracker_.last_error().message();
  geometry::Se3 g;
  g.R(0, 1) = 0.01;
  const Status s = track(g);
  expect_error(
      "Tracker::track with a guess rotation off orthonormal by 1e-2", Status::kInvalidArgument, s,
      tracker_.last_error().message(),
      "tracker: guess pose rejected: the rotation is not orthonormal (|R^T R - I| > 1e-3)");
}

// Within 1e-3 the pose is accepted and its rotation re-orthonormalized.
TEST_F(TrackerPoses, RotationWithinToleranceIsReorthonormalized) {
  geometry::Se3 p =
      geometry::Se3::from_angle_axis(Eigen::Vector3d(0.1, -0.2, 0.05), Eigen::Vector3d(0.5, 0, 1));
  p.R *= 1.0004;  // |R^T R - I| = 8e-4
  ASSERT_EQ(set_key(p), Status::kOk) << tracker_.last_error().message();
  const Eigen::Matrix3d& R = tracker_.keyframe_pose().R;
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((R - p.R / 1.0004).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(track(p), Status::kOk) << tracker_.last_error().message();
}

// An exact rotation is left bit-identical (no SVD round trip).
TEST(PoseSanitize, ExactRotationUntouched) {
  geometry::Se3 p =
      geometry::Se3::from_angle_axis(Eigen::Vector3d(0.3, 0.2, -0.1), Eigen::Vector3d(1, 2, 3));
  const geometry::Se3 before = p;
  ASSERT_EQ(geometry::sanitize_pose(&p), geometry::PoseError::kNone);
  EXPECT_EQ(std::memcmp(p.R.data(), before.R.data(), sizeof(double) * 9), 0);
}

}  // namespace
}  // namespace deeptam
