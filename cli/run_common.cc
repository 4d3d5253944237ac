#include "cli/run_common.h"

#include <cstdio>
#include <string>

#include "cli/camera_source.h"
#include "cli/sequence_helpers.h"
#include "cli/stop_signal.h"
#include "cli/threads_option.h"

namespace deeptam {
namespace cli {
namespace {

// A random-weight float graph of `arch` at --random-width (mapping graphs: random_labels and
// the --random-resolution cost volume) into *blob; *desc says what it is.
Status random_model(const RunOptions& o, const std::string& arch, const int* random_labels,
                    quant::ModelBlob* blob, std::string* desc) {
  quant::NetConfig cfg;
  cfg.arch = arch;
  cfg.width = o.random_width;
  if (random_labels != nullptr && arch.compare(0, 7, "mapping") == 0) {
    cfg.labels = *random_labels;
    // The cost volume of the canonical input at --random-resolution; the networks at its
    // padded size (160x120 -> 160x128, CostVolumeConfig::net_width/net_height).
    mapping::CostVolumeConfig cv;
    if (o.random_resolution == "half") cv.resolution = mapping::CostVolumeResolution::kHalf;
    cfg.width_px = cv.net_width();
    cfg.height_px = cv.net_height();
  }
  quant::DtqWriter w;
  std::string error;
  if (quant::build_network(cfg, quant::random_weights(1), &w, &error) != Status::kOk ||
      blob->assign(w, &error) != Status::kOk) {
    return run_fail("random model", error);
  }
  char width[40];
  std::snprintf(width, sizeof width, "%.6g", o.random_width);
  *desc = std::string("random float32 weights, width ") + width;
  return Status::kOk;
}

}  // namespace

Status load_model(const RunOptions& o, const std::string& arch, const int* random_labels,
                  const char* no_model_msg, int slot, LoadedModels* m) {
  const void* data = nullptr;
  size_t size = 0;
  if (!o.model.empty()) {
    std::string error;
    MappedFile& file = m->files[slot];
    if (file.open(o.model + "/" + arch + ".dtq", &error) != Status::kOk) {
      return run_fail("model", error);
    }
    data = file.data();
    size = file.size();
    m->desc = o.model;
  } else if (o.random_width > 0) {
    quant::ModelBlob& blob = m->blobs[slot];
    DEEPTAM_RETURN_IF_ERROR(random_model(o, arch, random_labels, &blob, &m->desc));
    data = blob.data();
    size = blob.size();
  } else {
    return run_fail("model", no_model_msg);
  }
  ErrorInfo err;
  if (ModelView::parse(data, size, &m->views[slot], &err) != Status::kOk) {
    return run_fail(arch.c_str(), err.message());
  }
  return Status::kOk;
}

Status engine_isa_options(const RunOptions& o, EngineOptions* engine) {
  std::string error;
  if (!engine_isa_from(o.isa, engine, &error)) {
    std::fprintf(stderr, "%s: %s\n", kRunTool, error.c_str());
    return Status::kInvalidArgument;
  }
  if (!set_engine_threads(o.threads, engine, &error)) return run_fail("--threads", error);
  return Status::kOk;
}

Status open_frames(const RunOptions& o, FrameInput* in) {
  dataset::DatasetOptions dopt;
  DEEPTAM_RETURN_IF_ERROR(
      dataset_options(kRunTool, o.frames, o.layout, o.intrinsics, o.depth_factor, &dopt));
  std::string error;
  dopt.pose_errors_at_read = o.on_bad_frame != "stop";  // a bad pose file: that frame only
  if (!o.camera.empty()) {
    if (open_camera_source(o.camera, o.intrinsics, dopt.range.first, dopt.range.last, &in->camera,
                           &error) != Status::kOk) {
      return fail(kRunTool, "camera", error, Status::kDeviceError);
    }
  } else if (in->dataset.open(o.sequence, dopt) != Status::kOk) {
    return run_fail("sequence", in->dataset.last_error());
  }
  return Status::kOk;
}

BadFramePolicy bad_frame_policy(const RunOptions& o) {
  BadFramePolicy p;
  p.stop = o.on_bad_frame == "stop";
  p.max_share = o.max_bad_share;
  return p;
}

Status frame_loop(FrameInput* in, BadFrames* bad, const FrameErrorFn& error,
                  const FrameFn& on_frame, double* read_ms, bool* stopped) {
  capture::FrameSource& src = in->source();
  const capture::SourceInfo& info = src.info();
  auto rgb = aligned_array<uint8_t>(info.rgb_bytes());
  auto depth = aligned_array<float>(info.depth_elements());
  capture::Frame frame;
  bind_frame_buffers(info, rgb.get(), depth.get(), &frame);
  std::string why;
  for (;;) {
    if (stop_signal() != 0) {
      if (stopped != nullptr) *stopped = true;
      return Status::kOk;
    }
    const SteadyClock::time_point t0 = SteadyClock::now();
    if (src.next(&frame) != Status::kOk) {
      if (in->live() || !bad->skip(src.last_error(), &why)) {
        return error("sequence", in->live() ? src.last_error() : why);
      }
      continue;
    }
    if (frame.end_of_stream) return Status::kOk;
    if (read_ms != nullptr) *read_ms += ms_since(t0);
    DEEPTAM_RETURN_IF_ERROR(on_frame(frame));
  }
}

namespace {

// Ends a run: closes trajectory.txt, writes summary.json with the run's status (`sig`: the stop
// signal, 0 = none) and prints an error (`what`: `msg`, empty = none) as one line.
Status end_run(RunOutput* out, const SummaryFn& summary, int64_t frames, int sig,
               const std::string& what = "", const std::string& msg = "") {
  std::string error = what.empty() ? "" : what + ": " + msg;
  std::string werr;
  if (out->close(&werr) != Status::kOk && error.empty()) error = "output: " + werr;
  const std::string status = !error.empty() ? "error: " + error
                             : sig != 0     ? "interrupted"
                                            : "complete";
  std::string note;
  if (out->write_summary(summary(status), &werr) != Status::kOk) {
    note = error.empty() ? "" : " (summary.json not updated either)";
    if (error.empty()) error = "output: " + werr;
  }
  if (!error.empty()) {
    std::fprintf(stderr, "%s: %s%s\n", kRunTool, error.c_str(), note.c_str());
    return Status::kDeviceError;
  }
  if (sig == 0) return Status::kOk;
  return report_stop(kRunTool, "after " + std::to_string(frames) +
                                   " frames; wrote what was done and " + out->dir() +
                                   "/summary.json (status interrupted)");
}

}  // namespace

Status RunEnd::start() const {
  std::string e;
  return out->write_summary((*summary)("running"), &e) == Status::kOk ? Status::kOk
                                                                      : error("output", e);
}

Status RunEnd::error(const char* what, const std::string& msg) const {
  if (progress_line) std::fprintf(stderr, "\n");
  return end_run(out, *summary, *frames, 0, what, msg);
}

Status RunEnd::finish() const { return end_run(out, *summary, *frames, stop_signal()); }

}  // namespace cli
}  // namespace deeptam
