// What `deeptam run` leaves in its output folder, written as the run goes (docs/reliability.md,
// "Outputs"): trajectory.txt grows by one whole line per frame, each keyframe's files are
// written atomically when the keyframe is made, and summary.json is written atomically at the
// start ("running"), at the end ("complete") and on every early stop ("interrupted",
// "error: ..."). A run stopped in any way, SIGKILL and power cut included, leaves only whole
// files: a prefix of the trajectory and the keyframes made so far.
#ifndef DEEPTAM_CLI_RUN_OUTPUT_H_
#define DEEPTAM_CLI_RUN_OUTPUT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "host/dataset/trajectory.h"
#include "host/io/durable_file.h"
#include "host/io/json_out.h"

namespace deeptam {
namespace cli {

/// What a recorded sequence's unreadable or ill-fitting frame does (--on-bad-frame).
struct BadFramePolicy {
  bool stop = false;        ///< stop the run at the first bad frame (the run's error)
  double max_share = 0.10;  ///< skip, unless more than this share of the frames is bad
};

/// Counts the bad frames of a run and decides whether it goes on.
class BadFrames {
 public:
  /// `progress_line`: a progress line is being redrawn on stderr (a warning starts below it).
  BadFrames(const BadFramePolicy& policy, int64_t total_frames, bool progress_line)
      : policy_(policy), total_(total_frames), progress_line_(progress_line) {}
  /// A frame could not be read or does not fit: `why` names the file and the problem. True:
  /// skip it (a warning is printed); false: the run must stop (*error says why).
  bool skip(const std::string& why, std::string* error);
  int64_t count() const { return count_; }
  /// The first kMaxListed messages, for summary.json.
  const std::vector<std::string>& messages() const { return messages_; }
  static constexpr size_t kMaxListed = 20;

 private:
  BadFramePolicy policy_;
  int64_t total_ = 0;
  bool progress_line_ = false;
  int64_t count_ = 0;
  std::vector<std::string> messages_;
};

/// The run's output folder.
class RunOutput {
 public:
  /// Creates OUT (and OUT/keyframes when `keyframes`); opens OUT/trajectory.txt when
  /// `trajectory` (truncating a previous run's). Prints "deeptam run: ..." and returns false
  /// when the folder or the file cannot be made.
  bool open(const std::string& out, bool trajectory, bool keyframes);
  /// Appends one pose line (format_tum_line). kDeviceError with "PATH: reason" in *error.
  Status append_pose(const dataset::StampedPose& pose, std::string* error);
  /// Writes `summary` as OUT/summary.json (io::json_document), atomically. kDeviceError with
  /// "PATH: reason" in *error.
  Status write_summary(const io::Json& summary, std::string* error);
  /// Flushes and closes trajectory.txt. kDeviceError with "PATH: reason" in *error.
  Status close(std::string* error);
  const std::string& dir() const { return dir_; }
  const std::string& keyframe_dir() const { return keyframe_dir_; }

 private:
  std::string dir_, keyframe_dir_;
  io::LineAppender trajectory_;
};

/// The opening keys of every summary.json of `deeptam run`: "status" ("running",
/// "complete", "interrupted", "error: ..."), "frames_done", "bad_frames" and
/// "bad_frame_messages"; each mode adds its own keys after them.
io::Json summary_status_fields(const std::string& status, int64_t frames_done,
                               const BadFrames& bad);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_RUN_OUTPUT_H_
