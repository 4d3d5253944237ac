// Keyframe policy (docs/design.md §6.4, §12.14, §12.15). docs/tracking.md explains the fix of
// the reference's valid-pixel rule.
#include <algorithm>
#include <cmath>

#include "deeptam/tracking/tracker.h"

namespace deeptam {
namespace tracking {

const char* keyframe_reason_name(KeyframeReason r) {
  switch (r) {
    case KeyframeReason::kNone:
      return "none";
    case KeyframeReason::kDistance:
      return "distance";
    case KeyframeReason::kAngle:
      return "angle";
    case KeyframeReason::kValidPixels:
      return "valid_pixels";
  }
  return "?";
}

double KeyframePolicy::centre_distance(const geometry::Se3& key, const geometry::Se3& current) {
  return (key.R.transpose() * key.t - current.R.transpose() * current.t).norm();
}

double KeyframePolicy::optical_axis_angle_deg(const geometry::Se3& key,
                                              const geometry::Se3& current) {
  const double c = std::min(1.0, std::max(0.0, key.R.row(2).dot(current.R.row(2))));
  return std::acos(c) * (180.0 / 3.14159265358979323846);
}

KeyframeReason KeyframePolicy::evaluate(const geometry::Se3& key, const geometry::Se3& current,
                                        int64_t rendered_pixels, int64_t key_valid_pixels) const {
  if (centre_distance(key, current) > options_.distance_threshold_m) {
    return KeyframeReason::kDistance;
  }
  if (optical_axis_angle_deg(key, current) > options_.angle_threshold_deg) {
    return KeyframeReason::kAngle;
  }
  if (options_.valid_pixel_ratio > 0 &&
      static_cast<double>(rendered_pixels) <
          options_.valid_pixel_ratio * static_cast<double>(key_valid_pixels)) {
    return KeyframeReason::kValidPixels;
  }
  return KeyframeReason::kNone;
}

}  // namespace tracking
}  // namespace deeptam
