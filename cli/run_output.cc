#include "cli/run_output.h"

#include <cstdio>

#include "cli/cli_util.h"

namespace deeptam {
namespace cli {

bool BadFrames::skip(const std::string& why, std::string* error) {
  ++count_;
  if (messages_.size() < kMaxListed) messages_.push_back(why);
  if (policy_.stop) {
    *error = why;
    return false;
  }
  if (static_cast<double>(count_) > policy_.max_share * static_cast<double>(total_)) {
    char share[64];
    std::snprintf(share, sizeof share, "%lld of %lld frames are bad (more than %g %%)",
                  static_cast<long long>(count_), static_cast<long long>(total_),
                  policy_.max_share * 100.0);
    *error = std::string(share) + "; the last: " + why;
    return false;
  }
  std::fprintf(stderr, "%sdeeptam run: warning: skipping a bad frame: %s\n",
               progress_line_ ? "\n" : "", why.c_str());
  return true;
}

bool RunOutput::open(const std::string& out, bool trajectory, bool keyframes) {
  dir_ = out;
  keyframe_dir_ = out + "/keyframes";
  if (!make_output_dir("deeptam run", out)) return false;
  if (keyframes && !make_output_dir("deeptam run", keyframe_dir_)) return false;
  // A previous run's summary would describe other results: this run's replaces it at once.
  std::remove((out + "/summary.json").c_str());
  if (!trajectory) return true;
  std::string error;
  if (trajectory_.open(out + "/trajectory.txt", &error) != Status::kOk) {
    std::fprintf(stderr, "deeptam run: output: %s\n", error.c_str());
    return false;
  }
  return true;
}

Status RunOutput::append_pose(const dataset::StampedPose& pose, std::string* error) {
  return trajectory_.append(dataset::format_tum_line(pose), error);
}

Status RunOutput::write_summary(const io::Json& summary, std::string* error) {
  const std::string text = io::json_document(summary);
  return io::write_file_atomic(dir_ + "/summary.json", text.data(), text.size(), error);
}

Status RunOutput::close(std::string* error) { return trajectory_.close(error); }

io::Json summary_status_fields(const std::string& status, int64_t frames_done,
                               const BadFrames& bad) {
  io::Json js;
  js["status"] = status;
  js["frames_done"] = frames_done;
  js["bad_frames"] = bad.count();
  js["bad_frame_messages"] = bad.messages();
  return js;
}

}  // namespace cli
}  // namespace deeptam
