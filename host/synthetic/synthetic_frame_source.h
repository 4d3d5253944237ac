// SyntheticFrameSource: the renderer's SyntheticSource seen through the FrameSource interface.
// A thin adapter: it renders into the caller's buffers and converts the pose and depth.
#ifndef DEEPTAM_HOST_SYNTHETIC_SYNTHETIC_FRAME_SOURCE_H_
#define DEEPTAM_HOST_SYNTHETIC_SYNTHETIC_FRAME_SOURCE_H_

#include <string>

#include "deeptam/status.h"
#include "host/synthetic/heap_array.h"
#include "host/synthetic/synthetic_source.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace capture {

class SyntheticFrameSource final : public FrameSource {
 public:
  /// Wraps an opened SyntheticSource, which must outlive the adapter. Delivers all frames of
  /// all scenes in scene-major order (Frame::index counts frames over all scenes). The
  /// calibration is the renderer's (0.5-centred principal point, docs/renderer.md) with the
  /// TUM depth factor 5000 for u16 depth. Allocates one depth scratch buffer.
  /// kInvalidArgument when `source` is null or not open.
  Status open(synthetic::SyntheticSource* source);

  const SourceInfo& info() const override { return info_; }
  /// Renders the next frame. Depth is exact metres in depth_m (0 = invalid) and
  /// round(metres * 5000) in depth_u16 (0 where invalid or above 13.1 m).
  Status next(Frame* frame) override;
  Status rewind() override;
  const char* last_error() const override { return error_.c_str(); }

 private:
  synthetic::SyntheticSource* src_ = nullptr;
  SourceInfo info_;
  int scene_ = 0, index_ = 0;
  int64_t count_ = 0;
  synthetic::HeapArray<float> depth_scratch_;
  std::string error_;
};

}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_SYNTHETIC_FRAME_SOURCE_H_
