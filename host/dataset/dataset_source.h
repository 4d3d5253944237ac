// Playback of recorded RGB-D sequences as a FrameSource: the TUM RGB-D layout (rgb.txt,
// depth.txt, optional associations.txt and groundtruth.txt, intrinsics.txt) and the native
// 7-Scenes layout (frames/frame-NNNNNN.color.{png,jpg}, .depth.png, .pose.txt,
// camera-intrinsics.txt). docs/datasets.md describes both and their conventions.
#ifndef DEEPTAM_HOST_DATASET_DATASET_SOURCE_H_
#define DEEPTAM_HOST_DATASET_DATASET_SOURCE_H_

#include <cstdint>
#include <string>

#include <Eigen/Geometry>

#include "deeptam/status.h"
#include "host/dataset/text_file.h"
#include "host/dataset/trajectory.h"
#include "host/synthetic/heap_array.h"
#include "ports/capture/frame_source.h"

namespace deeptam {
namespace dataset {

using capture::Calibration;
using capture::Frame;
using capture::FrameSource;
using capture::SourceInfo;

enum class Layout : uint8_t {
  kAuto,         ///< TUM when rgb.txt or associations.txt exists, else 7-Scenes
  kTum,          ///< rgb.txt / depth.txt / associations.txt / groundtruth.txt / intrinsics.txt
  kSevenScenes,  ///< frames/frame-NNNNNN.{color.png|color.jpg, depth.png, pose.txt}
};

/// "auto", "tum", "7scenes". Returns false for another name.
bool parse_layout(const std::string& name, Layout* out);
const char* layout_name(Layout layout);

/// An inclusive range of frame indices (0-based, in rgb.txt / frame-number order).
struct FrameRange {
  int64_t first = 0;
  int64_t last = -1;  ///< -1: to the end of the sequence
};

/// Parses "A:B" (inclusive, A <= B), "A:" (to the end) or "" (everything).
bool parse_frame_range(const std::string& text, FrameRange* out, std::string* error);

struct DatasetOptions {
  Layout layout = Layout::kAuto;
  FrameRange range;
  /// Explicit calibration (`--intrinsics FILE`: fx fy cx cy width height [k1 k2 p1 p2 k3]).
  /// Required when the folder has no intrinsics.txt / camera-intrinsics.txt; overrides them
  /// otherwise.
  std::string intrinsics_file;
  /// Depth factor used with intrinsics_file. 0: the layout's (TUM 5000, 7-Scenes 1000).
  double depth_factor = 0;
  /// Timestamp association limit for rgb-depth and rgb-groundtruth (TUM default 0.02 s).
  double max_difference = kTumMaxDifference;
  /// A 7-Scenes frame whose pose file cannot be used (not a number, not finite, not a rotation)
  /// fails that frame's next() with the same message instead of open(), so that a caller which
  /// skips bad frames (`deeptam run --on-bad-frame skip`) loses that frame only.
  bool pose_errors_at_read = false;
};

/// One frame of the sequence index (setup-time table).
struct FrameEntry {
  double timestamp = 0;
  std::string rgb_path;    ///< absolute or relative to the working directory
  std::string depth_path;  ///< empty: no depth for this frame
  double depth_timestamp = 0;
  bool has_pose = false;
  Eigen::Isometry3d T_c2w = Eigen::Isometry3d::Identity();
  std::string pose_error;  ///< DatasetOptions::pose_errors_at_read: why the pose is unusable
};

/// One `timestamp filename` line of rgb.txt / depth.txt.
struct IndexLine {
  double t = 0;
  std::string file;
  int line = 0;  ///< 1-based line number
};

/// Parses rgb.txt / depth.txt from memory (`file`): '#' comments, then `timestamp filename`
/// lines, timestamps strictly increasing. kInvalidArgument with "path:line: what" otherwise.
Status read_index(TextFile* file, List<IndexLine>* out, std::string* error);

/// One `t_rgb rgb_file t_depth depth_file` line of associations.txt.
struct AssociationLine {
  double t_rgb = 0, t_depth = 0;
  std::string rgb_file, depth_file;
  int line = 0;
};

/// Parses associations.txt (4 fields per line, t_rgb strictly increasing). Errors as read_index.
Status read_associations(TextFile* file, List<AssociationLine>* out, std::string* error);

class DatasetSource final : public FrameSource {
 public:
  /// Parses the folder's index files and calibration and decodes the first frame of the range
  /// to learn the image size. Allocates. kInvalidArgument with last_error() = "file:line: what"
  /// for malformed files, a missing calibration or an out-of-range frame range.
  Status open(const std::string& dir, const DatasetOptions& options);

  const SourceInfo& info() const override { return info_; }
  /// The next frame of the range. A frame that cannot be read (kInvalidArgument, last_error()
  /// naming the file) is passed all the same: the following call reads the frame after it.
  Status next(Frame* frame) override;
  Status rewind() override;
  const char* last_error() const override { return error_.c_str(); }

  /// Random access within the range: frame `index` (a Frame::index value).
  Status read(int64_t index, Frame* frame);

  Layout layout() const { return layout_; }
  /// Frames in the whole sequence (before the range is applied).
  size_t sequence_size() const { return entries_.size(); }
  /// The index entry of frame `index` (0 <= index < sequence_size()).
  const FrameEntry& entry(size_t index) const { return entries_[index]; }

 private:
  Status open_tum(const std::string& dir, const DatasetOptions& o);
  Status open_7scenes(const std::string& dir, const DatasetOptions& o);
  Status fail(Status s, std::string message);

  Layout layout_ = Layout::kAuto;
  SourceInfo info_;
  List<FrameEntry> entries_;
  int64_t first_ = 0, last_ = -1, cursor_ = 0;
  synthetic::HeapArray<uint8_t> rgb_scratch_;
  synthetic::HeapArray<uint16_t> depth_scratch_;
  std::string error_;
};

}  // namespace dataset
}  // namespace deeptam

#endif  // DEEPTAM_HOST_DATASET_DATASET_SOURCE_H_
