// deeptam bench --mapping [--json] [--isa NAME] [--mapping-width W] [--mapping-repeats R]
//   [--mapping-labels 32,16,8] [--mapping-resolutions full,half] [--mapping-frames 1,3,10]
//
// Per configuration (labels × cost-volume resolution × frames besides the keyframe), single
// thread, the int8 path: the three mapping networks are random-weight graphs of width W
// (default 1.0, the original networks; the timings do not depend on the weight values),
// calibrated on one random sample and quantized with s8 graph inputs, so the Mapper writes the
// fixed-point cost volume straight into them (docs/mapping.md "Precision paths"). Reports MACs
// (cost-volume MAC-equivalents of every cost volume a keyframe builds + the networks' MACs),
// the Mapper's arena bytes and the median ms (thread CPU time; wall time too) of one keyframe
// (compute_depth: FB cost volume + FB, then N × (NB cost volume + NB, refine cost volume +
// refine)), and of its cost volumes alone. scripts/mapping_cost_table.py turns the --json output
// into docs/mapping.md's table.
#include "cli/bench_mapping.h"
#include "cli/status_exit.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/mapping/mapper.h"
#include "host/io/json_out.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"

namespace deeptam {
namespace cli {
namespace {

using Clock = std::chrono::steady_clock;

// CPU time of the calling thread (ms): on a shared, oversubscribed host the wall clock mostly
// measures waiting for a core; the thread's CPU time is what one dedicated core would spend.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct AlignedFree {
  void operator()(void* p) const { std::free(p); }
};
using Buffer = std::unique_ptr<uint8_t, AlignedFree>;
Buffer aligned_buffer(size_t bytes) {
  return Buffer(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64 + 64)));
}

constexpr const char* kTool = "deeptam bench --mapping";  // the prefix of its errors

bool parse_list(const std::string& s, std::vector<std::string>* out) {
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out->push_back(item);
  }
  return !out->empty();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The three int8 mapping networks of one (labels, resolution) at width w, plus their MACs.
struct Nets {
  quant::ModelBlob blob[mapping::kMapperNets];
  ModelView view[mapping::kMapperNets];
  int64_t macs[mapping::kMapperNets] = {};
};

Status build_int8_nets(const mapping::CostVolumeConfig& cv, double width, Nets* nets) {
  static const char* const kArch[3] = {"mapping_fb", "mapping_nb", "mapping_refine"};
  static const char* const kIn[3] = {"fb_input", "nb_input", "refine_input"};
  const int w = cv.net_width(), h = cv.net_height(), N = cv.labels;
  const size_t P = static_cast<size_t>(w) * static_cast<size_t>(h);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> img(-0.5f, 0.5f), cost(0.0f, 0.4f), depth(0.05f, 2.5f);
  for (int i = 0; i < 3; ++i) {
    quant::NetConfig cfg;
    cfg.arch = kArch[i];
    cfg.width = width;
    cfg.labels = N;
    cfg.width_px = w;
    cfg.height_px = h;
    std::string error;
    quant::NetworkFigures fig;
    if (quant::measure_network(cfg, &fig, &error) != Status::kOk) return fail(kTool, error);
    nets->macs[i] = fig.macs;
    quant::DtqWriter fw;
    quant::ModelBlob fblob;
    ModelView fview;
    ErrorInfo err;
    if (quant::build_network(cfg, quant::random_weights(1), &fw, &error) != Status::kOk ||
        fblob.assign(fw, &error) != Status::kOk) {
      return fail(kTool, error);
    }
    if (ModelView::parse(fblob.data(), fblob.size(), &fview, &err) != Status::kOk) {
      return fail(kTool, err.message(), err.status());
    }
    // One random calibration sample in the inputs' ranges (RGB, costs, inverse depth).
    const int extra = i == 2 ? 1 : 0;
    const int ch = 3 + extra + N;
    std::vector<float> x(P * static_cast<size_t>(ch));
    for (size_t p = 0; p < P; ++p) {
      for (int c = 0; c < ch; ++c) {
        x[p * static_cast<size_t>(ch) + static_cast<size_t>(c)] =
            c < 3 ? img(rng) : (c < 3 + extra ? depth(rng) : cost(rng));
      }
    }
    quant::CalibSample sample;
    sample.inputs[kIn[i]] = x;
    if (i == 1) {
      std::vector<float> d(P);
      for (float& v : d) v = depth(rng);
      sample.inputs["d_prev"] = d;
    }
    quant::Graph g;
    quant::Calibration cal;
    quant::QuantizedModel qm;
    quant::QuantizeOptions qo;
    qo.int8_softmax = true;
    quant::DtqWriter qw;
    if (quant::graph_from_model(fview, &g, &error) != Status::kOk ||
        quant::calibrate(g, {sample}, {}, &cal, &error) != Status::kOk ||
        quant::quantize_model(g, cal, qo, &qm, &error) != Status::kOk) {
      return fail(kTool, std::string(kArch[i]) + ": " + error);
    }
    if (!quant::make_graph_input_s8(&qm.graph, kIn[i])) {
      return fail(kTool, std::string(kArch[i]) + ": no quantize op after " + kIn[i]);
    }
    if (quant::graph_to_writer(qm.graph, &qw, &error) != Status::kOk ||
        nets->blob[i].assign(qw, &error) != Status::kOk) {
      return fail(kTool, error);
    }
    if (ModelView::parse(nets->blob[i].data(), nets->blob[i].size(), &nets->view[i], &err) !=
        Status::kOk) {
      return fail(kTool, err.message(), err.status());
    }
  }
  return Status::kOk;
}

struct Row {
  int labels = 0, frames = 0;
  bool half = false;
  int cv_w = 0, cv_h = 0, net_w = 0, net_h = 0;
  int64_t macs_cv = 0, macs_nets = 0;
  int32_t cv_calls = 0;
  size_t arena = 0;
  double ms = 0, ms_cv = 0, wall_ms = 0;
  std::string kernel;
};

io::Json rows_json(const MappingBenchOptions& o, const std::vector<Row>& rows) {
  const auto ms = [](double v) { return io::json_number(v, "%.3f"); };
  io::Json js = io::Json::array();
  for (const Row& r : rows) {
    js.push_back({{"labels", r.labels},
                  {"resolution", r.half ? "half" : "full"},
                  {"cost_volume", std::to_string(r.cv_w) + "x" + std::to_string(r.cv_h)},
                  {"network", std::to_string(r.net_w) + "x" + std::to_string(r.net_h)},
                  {"frames", r.frames},
                  {"cost_volume_calls", r.cv_calls},
                  {"macs_cost_volume", r.macs_cv},
                  {"macs_networks", r.macs_nets},
                  {"macs_total", r.macs_cv + r.macs_nets},
                  {"arena_bytes", r.arena},
                  {"ms_keyframe", ms(r.ms)},
                  {"ms_cost_volumes", ms(r.ms_cv)},
                  {"wall_ms_keyframe", ms(r.wall_ms)},
                  {"first_kernel", r.kernel}});
  }
  char weights[64];
  std::snprintf(weights, sizeof weights, "random int8 (width %g)", o.width);
  return {{"bench", "mapping"},
          {"width", io::json_number(o.width, "%g")},
          {"nb_iterations", o.nb_iterations},
          {"repeats", o.repeats},
          {"threads", 1},
          {"timing", "thread CPU time"},
          {"weights", weights},
          {"rows", std::move(js)}};
}

// Random textured 320x240 images; frames 1-3 cm / ~1 degree from the keyframe.
struct Inputs {
  std::vector<std::vector<uint8_t>> images;
  std::vector<geometry::Se3> poses;
};

Inputs make_inputs(int max_frames) {
  const int W = geometry::kCanonicalWidth, H = geometry::kCanonicalHeight;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> u8(0, 255);
  std::uniform_real_distribution<double> pm(-1.0, 1.0);
  Inputs in;
  in.images.resize(static_cast<size_t>(max_frames) + 1);
  in.poses.resize(in.images.size());
  for (size_t i = 0; i < in.images.size(); ++i) {
    in.images[i].resize(static_cast<size_t>(W) * static_cast<size_t>(H) * 3);
    for (uint8_t& v : in.images[i]) v = static_cast<uint8_t>(u8(rng));
    if (i > 0) {
      in.poses[i] =
          geometry::Se3::from_angle_axis(Eigen::Vector3d(pm(rng), pm(rng), pm(rng)) * 0.02,
                                         Eigen::Vector3d(pm(rng), pm(rng), pm(rng)) * 0.03);
    }
  }
  return in;
}

// One configuration (cv with F frames besides the keyframe): the Mapper's keyframe, and its
// cost volumes alone.
Status measure_config(const MappingBenchOptions& o, const mapping::MapperOptions& base,
                      const mapping::CostVolumeConfig& cv, const Nets& nets, int F,
                      const Inputs& in, Row* row) {
  const KernelTable& kernels = default_kernels();
  mapping::MapperOptions mo = base;
  mo.cost_volume = cv;
  mo.cost_volume.frames = F;
  size_t bytes = 0;
  ErrorInfo err;
  if (mapping::Mapper::required_arena_bytes(nets.view, kernels, kernels.runnable, mo, &bytes,
                                            &err) != Status::kOk) {
    return fail(kTool, err.message());
  }
  Buffer arena = aligned_buffer(bytes);
  std::unique_ptr<mapping::Mapper> m(new mapping::Mapper);
  if (m->init(nets.view, kernels, ByteSpan{arena.get(), bytes}, mo) != Status::kOk) {
    return fail(kTool, m->last_error().message(), m->last_error().status());
  }
  if (m->set_keyframe(in.images[0].data(), in.poses[0]) != Status::kOk) {
    return fail(kTool, m->last_error().message(), m->last_error().status());
  }
  for (int i = 1; i <= F; ++i) {
    if (m->add_frame(in.images[static_cast<size_t>(i)].data(), in.poses[static_cast<size_t>(i)]) !=
        Status::kOk) {
      return fail(kTool, m->last_error().message(), m->last_error().status());
    }
  }
  std::vector<float> d(static_cast<size_t>(m->depth_width()) *
                       static_cast<size_t>(m->depth_height()));
  if (m->compute_depth(o.nb_iterations, d.data()) != Status::kOk) {  // warm-up
    return fail(kTool, m->last_error().message(), m->last_error().status());
  }
  std::vector<double> ms, wall;
  for (int r = 0; r < o.repeats; ++r) {
    const Clock::time_point t0 = Clock::now();
    const double c0 = thread_cpu_ms();
    if (m->compute_depth(o.nb_iterations, d.data()) != Status::kOk) {
      return fail(kTool, m->last_error().message(), m->last_error().status());
    }
    ms.push_back(thread_cpu_ms() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  // The cost volumes alone: the same fast path into an s8 tensor of the FB input's shape
  // and quantization (NB and refine cost volumes cost the same per label-pixel).
  const Engine* fb = m->engine(mapping::kMapperFb);
  TensorView v = fb->input_view(0);
  v.h = cv.cv_height();
  v.pixel_stride = v.c;
  Buffer input = aligned_buffer(static_cast<size_t>(v.h) * static_cast<size_t>(v.w) *
                                static_cast<size_t>(v.c));
  v.data = input.get();
  mapping::CostVolumeConfig fbc = mo.cost_volume, nbc = mo.cost_volume;
  nbc.band = mapping::CostVolumeBand::kNarrow;
  mapping::CostVolumeQuant q;
  if (mapping::cost_volume_prepare_s8(fbc, fb->input_view(0).quant, v.c, 3, true, &q) !=
      Status::kOk) {
    return fail(kTool, "cost_volume_prepare_s8 failed", Status::kInternal);
  }
  mapping::cost_volume_select_kernel(default_kernels(), mo.engine, &q);
  const size_t sb =
      std::max(mapping::cost_volume_scratch_bytes(fbc), mapping::cost_volume_scratch_bytes(nbc));
  Buffer scratch = aligned_buffer(sb);
  std::vector<mapping::CostVolumeFrame> frames(static_cast<size_t>(F));
  for (int i = 0; i < F; ++i) {
    frames[static_cast<size_t>(i)].rgb = in.images[static_cast<size_t>(i) + 1].data();
    mapping::cost_volume_frame_pose(in.poses[0], in.poses[static_cast<size_t>(i) + 1],
                                    &frames[static_cast<size_t>(i)].R,
                                    &frames[static_cast<size_t>(i)].t);
  }
  const std::vector<float> dprev(
      static_cast<size_t>(cv.cv_width()) * static_cast<size_t>(cv.cv_height()), 0.5f);
  std::vector<double> cv_fb, cv_nb;
  for (int r = 0; r < o.repeats; ++r) {
    for (int b = 0; b < 2; ++b) {
      const double c0 = thread_cpu_ms();
      const Status s = mapping::cost_volume_s8(
          b == 0 ? fbc : nbc, q, mo.intrinsics, in.images[0].data(), frames.data(), F,
          b == 0 ? nullptr : dprev.data(), v, scratch.get(), sb);
      if (s != Status::kOk) return fail(kTool, "cost_volume_s8 failed", s);
      (b == 0 ? cv_fb : cv_nb).push_back(thread_cpu_ms() - c0);
    }
  }
  row->labels = cv.labels;
  row->half = cv.resolution == mapping::CostVolumeResolution::kHalf;
  row->frames = F;
  row->cv_w = cv.cv_width();
  row->cv_h = cv.cv_height();
  row->net_w = cv.net_width();
  row->net_h = cv.net_height();
  row->cv_calls = m->stats().cost_volume_calls;
  const int64_t per_cv = mapping::cost_volume_ops(fbc, F).mac_equivalent;
  row->macs_cv = per_cv * row->cv_calls;
  row->macs_nets = nets.macs[0] + int64_t{o.nb_iterations} * (nets.macs[1] + nets.macs[2]);
  row->arena = bytes;
  row->ms = median(ms);
  row->wall_ms = median(wall);
  row->ms_cv = median(cv_fb) + (row->cv_calls - 1) * median(cv_nb);
  row->kernel = fb->num_ops() > 0 ? fb->kernel_name(0) : "";
  return Status::kOk;
}

}  // namespace

void add_bench_mapping_options(CLI::App* cmd, MappingBenchOptions* o) {
  cmd->add_flag("--mapping", o->enabled,
                "per mapping configuration: MACs, arena bytes, ms per keyframe (int8, 1 thread)");
  cmd->add_option("--mapping-width", o->width, "mapping network width multiplier")
      ->capture_default_str();
  cmd->add_option("--mapping-repeats", o->repeats, "timed keyframes per configuration (median)")
      ->capture_default_str();
  cmd->add_option("--mapping-nb-iterations", o->nb_iterations,
                  "narrow-band iterations per keyframe")
      ->capture_default_str();
  cmd->add_option("--mapping-labels", o->labels, "labels, comma-separated")->capture_default_str();
  cmd->add_option("--mapping-resolutions", o->resolutions, "full,half")->capture_default_str();
  cmd->add_option("--mapping-frames", o->frames, "frames besides the keyframe, comma-separated")
      ->capture_default_str();
}

Status run_bench_mapping(const MappingBenchOptions& o, bool json, const std::string& isa) {
  std::vector<std::string> labels_s, res_s, frames_s;
  if (!parse_list(o.labels, &labels_s) || !parse_list(o.resolutions, &res_s) ||
      !parse_list(o.frames, &frames_s)) {
    return fail(kTool, "empty --mapping-labels / --mapping-resolutions / --mapping-frames");
  }
  if (o.repeats < 1) return fail(kTool, "--mapping-repeats must be >= 1");
  if (o.nb_iterations < 0 || o.nb_iterations > mapping::kMaxNarrowBandIterations) {
    return fail(kTool, "--mapping-nb-iterations outside 0.." +
                           std::to_string(mapping::kMaxNarrowBandIterations));
  }
  mapping::MapperOptions base;
  if (!isa.empty()) {
    Isa forced;
    if (!parse_isa(isa.c_str(), &forced)) return fail(kTool, "unknown --isa '" + isa + "'");
    base.engine.force_isa = true;
    base.engine.forced = forced;
  }
  int max_frames = 0;
  for (const std::string& f : frames_s) max_frames = std::max(max_frames, std::atoi(f.c_str()));
  if (max_frames < 1 || max_frames > mapping::kMaxCostVolumeFrames) {
    return fail(kTool, "--mapping-frames entries must be in 1.." +
                           std::to_string(mapping::kMaxCostVolumeFrames));
  }
  const Inputs in = make_inputs(max_frames);
  std::vector<Row> rows;
  for (const std::string& ls : labels_s) {
    for (const std::string& rs : res_s) {
      if (rs != "full" && rs != "half")
        return fail(kTool, "resolution '" + rs + "' is not full or half");
      mapping::CostVolumeConfig cv;
      cv.labels = std::atoi(ls.c_str());
      cv.resolution = rs == "half" ? mapping::CostVolumeResolution::kHalf
                                   : mapping::CostVolumeResolution::kFull;
      cv.frames = max_frames;
      if (mapping::validate_cost_volume_config(cv) != Status::kOk) {
        return fail(kTool, "labels '" + ls + "' invalid");
      }
      std::fprintf(stderr, "building int8 networks: %d labels, %s resolution...\n", cv.labels,
                   rs.c_str());
      Nets nets;
      DEEPTAM_RETURN_IF_ERROR(build_int8_nets(cv, o.width, &nets));
      for (const std::string& fs : frames_s) {
        const int F = std::atoi(fs.c_str());
        Row row;
        DEEPTAM_RETURN_IF_ERROR(measure_config(o, base, cv, nets, F, in, &row));
        rows.push_back(row);
        std::fprintf(stderr,
                     "  %d labels %s, %d frames: %.1f ms CPU per keyframe (cost volumes "
                     "%.1f ms; wall %.1f ms)\n",
                     cv.labels, rs.c_str(), F, row.ms, row.ms_cv, row.wall_ms);
      }
    }
  }
  if (json) {
    std::fputs(io::json_document(rows_json(o, rows)).c_str(), stdout);
    return Status::kOk;
  }
  std::printf(
      "| labels | resolution | network | frames | MACs cost volumes (M) | MACs networks (M) "
      "| arena bytes | ms / keyframe | of which cost volumes |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows) {
    std::printf("| %d | %s %dx%d | %dx%d | %d | %.1f | %.1f | %zu | %.1f | %.1f |\n", r.labels,
                r.half ? "half" : "full", r.cv_w, r.cv_h, r.net_w, r.net_h, r.frames,
                static_cast<double>(r.macs_cv) * 1e-6, static_cast<double>(r.macs_nets) * 1e-6,
                r.arena, r.ms, r.ms_cv);
  }
  return Status::kOk;
}

}  // namespace cli
}  // namespace deeptam
