// reliability_driver: the program behind scripts/soak.sh and scripts/determinism.sh (not a ctest;
// docs/reliability.md). It runs the int8 full loop (lib/system DeepTamSystem: tracking, keyframe
// policy, mapping) on synthetic frames.
//
//   reliability_driver prepare --out DIR [--frames N] [model options]    (needs the renderer)
//       renders N frames, builds the six networks with random weights, calibrates them on those
//       frames and quantizes them to int8; writes DIR/frames.bin and DIR/<arch>.dtq.
//   reliability_driver run --data DIR --out OUT                          (any build, qemu too)
//       the full loop on DIR/frames.bin with DIR/*.dtq (path: DEEPTAM_ISA); writes
//       OUT/trajectory.txt (world-to-camera R and t per frame as C99 hex floats, so equal text
//       means equal bits) and OUT/keyframes/NNNNNN.invdepth (raw float32 inverse depth, rewritten
//       when a keyframe is re-mapped), as `deeptam run` writes them.
//   reliability_driver soak [--frames 10000] [--sample-every 250] [--warmup 1000]
//                           [--max-growth-kib 1024] [--max-seconds S] [model options]
//                                                                        (needs the renderer)
//       renders frames on the fly into the loop; samples VmRSS; guard zones around the arena
//       (the library checks the arena only at init: kArenaTooSmall / kMisaligned), heap
//       allocations inside feed_frame(), non-finite poses and keyframe depths. Exit 1 on any
//       failed check.
// Model options: --width W (0.125) --labels L (8) --resolution half|full (half), --cv-frames N
// (10: frames per cost volume, the mapper's FIFO), --nb-iterations N (3). run and soak also take
// --threads N (1): the engines and cost volumes split over N threads (the same bytes for any N).
// run also takes --background-lag L (0): with L >= 1 keyframes are mapped on a background thread
// (SystemOptions::mapping_runner) and become active L frames after the frame that made them;
// the N threads are split, N - N/2 tracking and the rest (at least 1) mapping. --exercise-mapping 1
// (run): the tracker's quality rules off (all but the non-finite one), keyframes at 1 m / 30
// degrees, refinement every 3 frames: random weights then keep tracking, so keyframes are made
// and mapped (with the defaults every frame after the first is lost).
#include <sys/stat.h>

#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/geometry/tracking_input.h"
#include "deeptam/system/deeptam_system.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"
#include "tests/support/alloc_counter.h"
#ifdef DEEPTAM_RELIABILITY_HAVE_RENDERER
#include "host/synthetic/synthetic_source.h"
#endif

namespace deeptam {
namespace {

constexpr int kW = geometry::kCanonicalWidth, kH = geometry::kCanonicalHeight;
constexpr size_t kPixels = static_cast<size_t>(kW) * kH;
constexpr int kNets = 6;
const char* const kArch[kNets] = {"tracking1",  "tracking2",  "tracking3",
                                  "mapping_fb", "mapping_nb", "mapping_refine"};
const char kFramesMagic[8] = {'D', 'T', 'R', 'E', 'L', 'F', '1', 0};

struct AlignedFree {
  void operator()(void* p) const { std::free(p); }
};
using Buffer = std::unique_ptr<uint8_t, AlignedFree>;
Buffer aligned_buffer(size_t bytes) {
  return Buffer(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64)));
}

int fail(const std::string& msg) {
  std::fprintf(stderr, "reliability_driver: %s\n", msg.c_str());
  return 1;
}

struct Args {
  std::string mode, out, data;
  int frames = 0, sample_every = 250, warmup = 1000;
  long max_growth_kib = 1024;
  double max_seconds = 0;  // soak: stop early after this wall time (0 = no limit); reported
  double width = 0.125;
  int labels = 8;
  bool half = true;
  int cv_frames = mapping::kReferenceKeepFrames;  // mapper FIFO / frames per cost volume
  int nb_iterations = mapping::kDefaultNarrowBandIterations;
  int threads = 1;         // run / soak: engine and cost-volume threads (results must not change)
  int background_lag = 0;  // run: 0 = keyframes mapped inside feed_frame()
  // run: settings under which random weights make and map keyframes (otherwise every frame
  // after the first is lost): the tracker's quality rules off but the non-finite one, new
  // keyframes at 1 m / 30 degrees (no valid-pixel rule), refinement every 3 frames.
  bool exercise_mapping = false;
};

bool parse_args(int argc, char** argv, Args* a, std::string* error) {
  if (argc < 2) {
    *error = "usage: reliability_driver prepare|run|soak [options] (see the source's header)";
    return false;
  }
  a->mode = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) {
      *error = "option " + k + " needs a value";
      return false;
    }
    const char* v = argv[++i];
    if (k == "--out")
      a->out = v;
    else if (k == "--data")
      a->data = v;
    else if (k == "--frames")
      a->frames = std::atoi(v);
    else if (k == "--sample-every")
      a->sample_every = std::atoi(v);
    else if (k == "--warmup")
      a->warmup = std::atoi(v);
    else if (k == "--max-growth-kib")
      a->max_growth_kib = std::atol(v);
    else if (k == "--max-seconds")
      a->max_seconds = std::atof(v);
    else if (k == "--width")
      a->width = std::atof(v);
    else if (k == "--labels")
      a->labels = std::atoi(v);
    else if (k == "--cv-frames")
      a->cv_frames = std::atoi(v);
    else if (k == "--nb-iterations")
      a->nb_iterations = std::atoi(v);
    else if (k == "--threads")
      a->threads = std::atoi(v);
    else if (k == "--background-lag")
      a->background_lag = std::atoi(v);
    else if (k == "--exercise-mapping")
      a->exercise_mapping = std::strcmp(v, "1") == 0;
    else if (k == "--resolution") {
      if (std::strcmp(v, "half") != 0 && std::strcmp(v, "full") != 0) {
        *error = "--resolution must be half or full";
        return false;
      }
      a->half = std::strcmp(v, "half") == 0;
    } else {
      *error = "unknown option " + k;
      return false;
    }
  }
  if (a->sample_every < 1 || a->labels < 2 || !(a->width > 0) || a->cv_frames < 1 ||
      a->nb_iterations < 0 || a->threads < 1 || a->threads > kMaxThreads || a->background_lag < 0) {
    *error =
        "bad --sample-every, --labels, --width, --cv-frames, --nb-iterations, --threads or "
        "--background-lag";
    return false;
  }
  return true;
}

// The options of the loop for mapping networks of `labels` at half or full resolution.
system::SystemOptions system_options(const Args& a, const geometry::Se3& init_pose,
                                     std::string* error, bool* ok) {
  system::SystemOptions o;
  char why[256] = {0};
  *ok = isa_options_from_env(&o.tracker.engine, why, sizeof why) == Status::kOk;
  if (!*ok) *error = std::string("DEEPTAM_ISA: ") + why;
  // Pools and the mapping thread of the process, started once (they outlive every system).
  static WorkerPool pool, mapping_pool;
  static BackgroundThread mapping_thread;
  const auto use_pool = [&](WorkerPool* p, int32_t n, EngineOptions* e) {
    if (n < 2) return;
    if (p->num_threads() == 1 && p->start(n) != Status::kOk) {
      *ok = false;
      *error = "cannot start " + std::to_string(n) + " threads";
    }
    e->threads = n;
    e->pool = p;
  };
  if (a.background_lag > 0) {
    o.mapper.engine = o.tracker.engine;  // the ISA choice; each side gets its own pool
    use_pool(&pool, a.threads - a.threads / 2, &o.tracker.engine);
    use_pool(&mapping_pool, a.threads / 2, &o.mapper.engine);
    if (!mapping_thread.running() && mapping_thread.start_thread() != Status::kOk) {
      *ok = false;
      *error = "cannot start the mapping thread";
    }
    o.mapping_runner = &mapping_thread;
    o.activate_after_frames = a.background_lag;
  } else {
    use_pool(&pool, a.threads, &o.tracker.engine);
    o.mapper.engine = o.tracker.engine;
  }
  o.mapper.cost_volume.labels = a.labels;
  o.mapper.cost_volume.resolution =
      a.half ? mapping::CostVolumeResolution::kHalf : mapping::CostVolumeResolution::kFull;
  o.mapper.cost_volume.frames = a.cv_frames;
  o.nb_iterations = a.nb_iterations;
  o.init_pose = init_pose;
  if (a.exercise_mapping) {
    o.tracker.quality.max_translation_spread_m = 0;
    o.tracker.quality.max_rotation_spread_rad = 0;
    o.tracker.quality.min_rendered_fraction = 0;
    o.tracker.quality.max_frame_translation_m = 0;
    o.tracker.quality.max_frame_rotation_rad = 0;
    // Random poses move far: a keyframe only every few frames, each refined every 3.
    o.policy.distance_threshold_m = 1.0;
    o.policy.angle_threshold_deg = 30.0;
    o.policy.valid_pixel_ratio = 0;
    o.refine_every = 3;
  }
  return o;
}

// ---- the six int8 models ----------------------------------------------------------------------

struct Models {
  std::vector<uint8_t> bytes[kNets];  // serialized .dtq
  Buffer aligned[kNets];              // 64-byte aligned copies that `view` points into
  ModelView view[kNets];

  Status parse_all(std::string* error) {
    for (int i = 0; i < kNets; ++i) {
      aligned[i] = aligned_buffer(bytes[i].size());
      std::memcpy(aligned[i].get(), bytes[i].data(), bytes[i].size());
      ErrorInfo err;
      if (ModelView::parse(aligned[i].get(), bytes[i].size(), &view[i], &err) != Status::kOk) {
        *error = std::string(kArch[i]) + ": " + err.message();
        return Status::kModelCorrupt;
      }
    }
    return Status::kOk;
  }
};

bool read_file(const std::string& path, std::vector<uint8_t>* out) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  out->clear();
  uint8_t buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out->insert(out->end(), buf, buf + n);
  const bool ok = std::ferror(f) == 0;
  std::fclose(f);
  return ok;
}

bool write_file(const std::string& path, const void* data, size_t bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(data, 1, bytes, f) == bytes;
  return std::fclose(f) == 0 && ok;
}

#ifdef DEEPTAM_RELIABILITY_HAVE_RENDERER

// Rendered frames (canonical 320x240) with inverse depth and world-to-camera poses.
struct Frames {
  std::vector<std::vector<uint8_t>> rgb;
  std::vector<std::vector<float>> inv;
  std::vector<geometry::Se3> pose;
};

// One scene of `frames` frames (its trajectory depends on the length).
synthetic::SyntheticConfig render_config(int frames) {
  synthetic::SyntheticConfig cfg;
  cfg.seed = 11;
  cfg.frames = frames;
  return cfg;
}

geometry::Se3 to_se3(const Eigen::Isometry3d& T) {
  geometry::Se3 s;
  s.R = T.linear();
  s.t = T.translation();
  return s;
}

// The first n frames of the scene of render_config(scene_frames).
Status render_frames(int n, int scene_frames, Frames* out, std::string* error) {
  synthetic::SyntheticSource src;
  if (src.open(render_config(scene_frames)) != Status::kOk) {
    *error = "renderer: open failed";
    return Status::kInvalidArgument;
  }
  std::vector<float> depth(kPixels);
  for (int i = 0; i < n; ++i) {
    out->rgb.emplace_back(kPixels * 3);
    out->inv.emplace_back(kPixels);
    synthetic::Frame f;
    f.rgb = out->rgb.back().data();
    f.depth = depth.data();
    if (src.render(0, i, &f) != Status::kOk) {
      *error = "renderer: frame " + std::to_string(i);
      return Status::kInvalidArgument;
    }
    geometry::depth_to_inverse(depth.data(), kPixels, out->inv.back().data());
    out->pose.push_back(to_se3(f.T_w2c()));
  }
  return Status::kOk;
}

// Calibration samples of the three tracking levels: keyframe 0 against frames 1..K (guess: the
// previous frame's true pose), as the tracker builds its inputs.
Status tracking_samples(const Frames& fr, int level, std::vector<quant::CalibSample>* out) {
  const int lw = kW >> (3 - level), lh = kH >> (3 - level);
  std::vector<float> scratch(geometry::tracking_input_scratch_bytes(kW, kH, 3) / 4 + 1);
  for (size_t i = 1; i < fr.rgb.size(); ++i) {
    const size_t lp = static_cast<size_t>(lw) * static_cast<size_t>(lh);
    std::vector<float> flow(lp * 14), dep(lp * 2);
    const geometry::RelativePose guess =
        geometry::to_relative_pose(geometry::relative_pose(fr.pose[0], fr.pose[i - 1]));
    DEEPTAM_RETURN_IF_ERROR(geometry::build_tracking_input(
        geometry::ImageRef{fr.rgb[0].data(), geometry::ImageFormat::kRgbU8Hwc, kW, kH},
        fr.inv[0].data(),
        geometry::ImageRef{fr.rgb[i].data(), geometry::ImageFormat::kRgbU8Hwc, kW, kH},
        geometry::kCanonicalIntrinsics, guess, level, flow.data(), dep.data(), scratch.data(),
        scratch.size() * 4));
    quant::CalibSample s;
    s.inputs["flow_input"] = std::move(flow);
    s.inputs["depth_input"] = std::move(dep);
    out->push_back(std::move(s));
  }
  return Status::kOk;
}

// Calibration samples of FB, NB and refine: float cost volumes of keyframe 0 with the other
// frames (fixed band; narrow band around a 0.5 m^-1 plane), at the networks' input size (rows
// beyond the cost volume are 0, as the mapper pads them).
Status mapping_samples(const Frames& fr, const mapping::CostVolumeConfig& base_cfg,
                       std::vector<quant::CalibSample> out[3]) {
  mapping::CostVolumeConfig cfg = base_cfg;
  const int cw = cfg.cv_width(), ch = cfg.cv_height(), nw = cfg.net_width(), nh = cfg.net_height();
  const int N = cfg.labels, P = cw * ch;
  const int n =
      static_cast<int>(std::min<size_t>(fr.rgb.size() - 1, static_cast<size_t>(cfg.frames)));
  std::vector<mapping::CostVolumeFrame> frames(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    frames[static_cast<size_t>(i)].rgb = fr.rgb[static_cast<size_t>(i + 1)].data();
    mapping::cost_volume_frame_pose(fr.pose[0], fr.pose[static_cast<size_t>(i + 1)],
                                    &frames[static_cast<size_t>(i)].R,
                                    &frames[static_cast<size_t>(i)].t);
  }
  std::vector<uint8_t> key_small(static_cast<size_t>(P) * 3);
  const uint8_t* key = fr.rgb[0].data();
  if (cfg.resolution == mapping::CostVolumeResolution::kHalf) {
    DEEPTAM_RETURN_IF_ERROR(mapping::downsample2_rgb_u8(key, kW, kH, key_small.data()));
    key = key_small.data();
  }
  std::vector<float> C(static_cast<size_t>(N) * static_cast<size_t>(P)),
      base(static_cast<size_t>(P), 0.5f);
  mapping::CostVolumeConfig nbcfg = cfg;
  nbcfg.band = mapping::CostVolumeBand::kNarrow;
  const size_t sbytes = std::max(mapping::cost_volume_f32_scratch_bytes(cfg),
                                 mapping::cost_volume_f32_scratch_bytes(nbcfg));
  Buffer scratch = aligned_buffer(sbytes);
  // NHWC at the net size: RGB, `extra` channels, then the N costs.
  const auto nhwc = [&](const std::vector<float>* extra) {
    const int chn = 3 + (extra ? 1 : 0) + N;
    std::vector<float> x(static_cast<size_t>(nw * nh * chn), 0.0f);
    for (int y = 0; y < ch; ++y) {
      for (int xx = 0; xx < cw; ++xx) {
        const int p = y * cw + xx;
        float* o = &x[static_cast<size_t>((y * nw + xx) * chn)];
        for (int c = 0; c < 3; ++c) o[c] = geometry::u8_to_unit(key[3 * p + c]);
        if (extra) o[3] = (*extra)[static_cast<size_t>(p)];
        for (int l = 0; l < N; ++l) o[chn - N + l] = C[static_cast<size_t>(l * P + p)];
      }
    }
    return x;
  };
  std::vector<float> d_prev(static_cast<size_t>(nw * nh), 0.0f);
  for (int y = 0; y < ch; ++y) {
    for (int xx = 0; xx < cw; ++xx) d_prev[static_cast<size_t>(y * nw + xx)] = 0.5f;
  }
  for (int b = 0; b < 2; ++b) {
    cfg.band = b == 0 ? mapping::CostVolumeBand::kFixed : mapping::CostVolumeBand::kNarrow;
    DEEPTAM_RETURN_IF_ERROR(mapping::cost_volume_f32(
        cfg, geometry::kCanonicalIntrinsics, fr.rgb[0].data(), frames.data(), n, base.data(),
        C.data(), nullptr, scratch.get(), sbytes));
    quant::CalibSample s;
    if (b == 0) {
      s.inputs["fb_input"] = nhwc(nullptr);
      out[0].push_back(std::move(s));
    } else {
      s.inputs["nb_input"] = nhwc(nullptr);
      s.inputs["d_prev"] = d_prev;
      out[1].push_back(std::move(s));
      quant::CalibSample r;
      r.inputs["refine_input"] = nhwc(&base);
      out[2].push_back(std::move(r));
    }
  }
  return Status::kOk;
}

// Random-weight float graphs, calibrated on `fr`, quantized to int8 (mapping with the s8
// fixed-point cost-volume inputs).
Status build_int8_models(const Args& a, const Frames& fr, Models* m, std::string* error) {
  mapping::CostVolumeConfig cvc;
  cvc.labels = a.labels;
  cvc.resolution =
      a.half ? mapping::CostVolumeResolution::kHalf : mapping::CostVolumeResolution::kFull;
  cvc.frames = mapping::kReferenceKeepFrames;
  std::vector<quant::CalibSample> map_samples[3];
  DEEPTAM_RETURN_IF_ERROR(mapping_samples(fr, cvc, map_samples));
  for (int i = 0; i < kNets; ++i) {
    quant::NetConfig nc;
    nc.arch = kArch[i];
    nc.width = a.width;
    if (i >= 3) {
      nc.labels = a.labels;
      nc.width_px = cvc.net_width();
      nc.height_px = cvc.net_height();
    }
    quant::DtqWriter w;
    DEEPTAM_RETURN_IF_ERROR(
        quant::build_network(nc, quant::random_weights(static_cast<uint32_t>(7 + i)), &w, error));
    quant::ModelBlob fblob;
    DEEPTAM_RETURN_IF_ERROR(fblob.assign(w, error));
    ModelView fm;
    DEEPTAM_RETURN_IF_ERROR(ModelView::parse(fblob.data(), fblob.size(), &fm));
    quant::Graph g;
    DEEPTAM_RETURN_IF_ERROR(quant::graph_from_model(fm, &g, error));
    std::vector<quant::CalibSample> samples;
    if (i < 3) {
      DEEPTAM_RETURN_IF_ERROR(tracking_samples(fr, i + 1, &samples));
    } else {
      samples = map_samples[i - 3];
    }
    quant::Calibration cal;
    DEEPTAM_RETURN_IF_ERROR(quant::calibrate(g, samples, {}, &cal, error));
    quant::QuantizedModel qm;
    DEEPTAM_RETURN_IF_ERROR(quant::quantize_model(g, cal, {}, &qm, error));
    static const char* const kIn[3] = {"fb_input", "nb_input", "refine_input"};
    if (i >= 3 && !quant::make_graph_input_s8(&qm.graph, kIn[i - 3])) {
      *error = std::string("no quantize op after ") + kIn[i - 3];
      return Status::kInternal;
    }
    DEEPTAM_RETURN_IF_ERROR(quant::graph_serialize(qm.graph, &m->bytes[i], error));
  }
  return m->parse_all(error);
}

int prepare(const Args& a) {
  if (a.out.empty() || a.frames < 2) return fail("prepare needs --out DIR and --frames N >= 2");
  Frames fr;
  Models m;
  std::string error;
  if (render_frames(a.frames, a.frames, &fr, &error) != Status::kOk) return fail(error);
  // Calibrate on the first 11 frames (the mapper's buffer), as a user calibrates on a prefix.
  Frames calib;
  for (size_t i = 0; i < fr.rgb.size() && i < 11; ++i) {
    calib.rgb.push_back(fr.rgb[i]);
    calib.inv.push_back(fr.inv[i]);
    calib.pose.push_back(fr.pose[i]);
  }
  if (build_int8_models(a, calib, &m, &error) != Status::kOk) return fail("models: " + error);
  ::mkdir(a.out.c_str(), 0755);
  for (int i = 0; i < kNets; ++i) {
    const std::string p = a.out + "/" + kArch[i] + ".dtq";
    if (!write_file(p, m.bytes[i].data(), m.bytes[i].size())) return fail("cannot write " + p);
  }
  // frames.bin: magic, int32 W H N, world-to-camera of frame 0 (R row-major, t; float64), then
  // per frame the u8 RGB; frame 0 also carries its sensor inverse depth (float32), which
  // bootstraps the first keyframe (later keyframes are mapped).
  std::vector<uint8_t> blob(kFramesMagic, kFramesMagic + 8);
  const auto put = [&blob](const void* p, size_t n) {
    blob.insert(blob.end(), static_cast<const uint8_t*>(p), static_cast<const uint8_t*>(p) + n);
  };
  const int32_t hdr[3] = {kW, kH, a.frames};
  put(hdr, sizeof hdr);
  double pose[12];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose[3 * r + c] = fr.pose[0].R(r, c);
    pose[9 + r] = fr.pose[0].t(r);
  }
  put(pose, sizeof pose);
  for (int i = 0; i < a.frames; ++i) {
    put(fr.rgb[static_cast<size_t>(i)].data(), kPixels * 3);
    if (i == 0) put(fr.inv[0].data(), kPixels * sizeof(float));
  }
  if (!write_file(a.out + "/frames.bin", blob.data(), blob.size())) {
    return fail("cannot write " + a.out + "/frames.bin");
  }
  std::printf("prepared %d frames, int8 models width %g, %d labels, %s-resolution mapping in %s\n",
              a.frames, a.width, a.labels, a.half ? "half" : "full", a.out.c_str());
  return 0;
}

#endif  // DEEPTAM_RELIABILITY_HAVE_RENDERER

// Guard zones around the arena: a run-time overrun by any engine or stage shows as a changed
// byte (the library itself validates the arena only at init).
struct GuardedArena {
  static constexpr size_t kGuard = 64 * 1024;
  Buffer mem;
  size_t bytes = 0;

  uint8_t* data() { return mem.get() + kGuard; }
  static uint8_t pattern(size_t i) { return static_cast<uint8_t>(0xA5 ^ (i * 131)); }
  void init(size_t n) {
    bytes = n;
    mem = aligned_buffer(n + 2 * kGuard);
    for (size_t i = 0; i < kGuard; ++i) {
      mem.get()[i] = pattern(i);
      data()[(bytes + 63) / 64 * 64 + i] = pattern(i);  // after the 64-byte rounded arena
    }
  }
  // Bytes of the guard zones that changed.
  size_t damaged() const {
    size_t d = 0;
    const uint8_t* tail = mem.get() + kGuard + (bytes + 63) / 64 * 64;
    for (size_t i = 0; i < kGuard; ++i)
      d += static_cast<size_t>(mem.get()[i] != pattern(i)) +
           static_cast<size_t>(tail[i] != pattern(i));
    return d;
  }
};

// The kernel chosen for the first conv of the level-1 tracking net (shows the path in use).
const char* first_conv_kernel(const system::DeepTamSystem& sys) {
  const Engine* e = sys.tracker().engine(1);
  for (int32_t op = 0; op < e->num_ops(); ++op) {
    if (std::strstr(e->kernel_name(op), "conv") != nullptr) return e->kernel_name(op);
  }
  return "?";
}

bool finite_pose(const geometry::Se3& p) { return p.R.allFinite() && p.t.allFinite(); }

size_t nonfinite_count(const float* d, size_t n) {
  size_t k = 0;
  for (size_t i = 0; i < n; ++i) k += !std::isfinite(d[i]);
  return k;
}

Status init_system(const Models& m, const system::SystemOptions& o, GuardedArena* arena,
                   system::DeepTamSystem* sys, std::string* error) {
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  if (system::DeepTamSystem::required_arena_bytes(m.view, m.view + 3, k, k.runnable, o, &bytes,
                                                  &err) != Status::kOk) {
    *error = err.message();
    return err.status();
  }
  arena->init(bytes);
  const Status s = sys->init(m.view, m.view + 3, k, ByteSpan{arena->data(), bytes}, o);
  if (s != Status::kOk) *error = sys->last_error().message();
  return s;
}

int run(const Args& a) {
  if (a.data.empty() || a.out.empty()) return fail("run needs --data DIR and --out OUT");
  Models m;
  std::string error;
  for (int i = 0; i < kNets; ++i) {
    const std::string p = a.data + "/" + kArch[i] + ".dtq";
    if (!read_file(p, &m.bytes[i])) return fail("cannot read " + p);
  }
  if (m.parse_all(&error) != Status::kOk) return fail(error);
  std::vector<uint8_t> blob;
  if (!read_file(a.data + "/frames.bin", &blob))
    return fail("cannot read " + a.data + "/frames.bin");
  int32_t hdr[3] = {0, 0, 0};
  double pose[12];
  const size_t head = 8 + sizeof hdr + sizeof pose;
  if (blob.size() < head || std::memcmp(blob.data(), kFramesMagic, 8) != 0) {
    return fail(a.data + "/frames.bin: not a reliability_driver frames file");
  }
  std::memcpy(hdr, blob.data() + 8, sizeof hdr);
  std::memcpy(pose, blob.data() + 8 + sizeof hdr, sizeof pose);
  if (hdr[0] != kW || hdr[1] != kH || hdr[2] < 1 ||
      blob.size() != head + kPixels * 3 * static_cast<size_t>(hdr[2]) + kPixels * sizeof(float)) {
    return fail(a.data + "/frames.bin: size or header does not match");
  }
  geometry::Se3 init;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) init.R(r, c) = pose[3 * r + c];
    init.t(r) = pose[9 + r];
  }
  bool ok = false;
  const system::SystemOptions o = system_options(a, init, &error, &ok);
  if (!ok) return fail(error);
  // Labels and resolution come from the fixed-band model's metadata, as `deeptam run` reads them.
  system::SystemOptions opt = o;
  const char* labels = m.view[3].meta("labels");
  if (labels != nullptr) opt.mapper.cost_volume.labels = std::atoi(labels);
  const char* res = m.view[3].meta("resolution");
  int mw = 0, mh = 0;
  if (res != nullptr) std::sscanf(res, "%dx%d", &mw, &mh);
  opt.mapper.cost_volume.resolution =
      mw * 2 == kW ? mapping::CostVolumeResolution::kHalf : mapping::CostVolumeResolution::kFull;
  GuardedArena arena;
  std::unique_ptr<system::DeepTamSystem> sys(new system::DeepTamSystem);
  if (init_system(m, opt, &arena, sys.get(), &error) != Status::kOk) return fail("init: " + error);
  ::mkdir(a.out.c_str(), 0755);
  const std::string kf_dir = a.out + "/keyframes";
  ::mkdir(kf_dir.c_str(), 0755);
  FILE* traj = std::fopen((a.out + "/trajectory.txt").c_str(), "w");
  if (traj == nullptr) return fail("cannot write " + a.out + "/trajectory.txt");
  // Aligned copies: the frames file packs them without padding.
  Buffer rgb = aligned_buffer(kPixels * 3), inv = aligned_buffer(kPixels * sizeof(float));
  const uint8_t* p = blob.data() + head;
  int mappings = 0, lost = 0;
  for (int i = 0; i < hdr[2]; ++i) {
    std::memcpy(rgb.get(), p, kPixels * 3);
    p += kPixels * 3;
    const float* sensor = nullptr;
    if (i == 0) {
      std::memcpy(inv.get(), p, kPixels * sizeof(float));
      p += kPixels * sizeof(float);
      sensor = reinterpret_cast<const float*>(inv.get());
    }
    system::SystemFrameResult fr;
    if (sys->feed_frame(rgb.get(), sensor, &fr) != Status::kOk) {
      std::fclose(traj);
      return fail("frame " + std::to_string(i) + ": " + sys->last_error().message());
    }
    mappings += fr.keyframe_mapped;
    lost += fr.lost;
    std::fprintf(traj, "%d", i);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) std::fprintf(traj, " %a", fr.world_to_camera.R(r, c));
    }
    for (int r = 0; r < 3; ++r) std::fprintf(traj, " %a", fr.world_to_camera.t(r));
    std::fprintf(traj, " kf %d %s\n", fr.keyframe_id,
                 system::keyframe_depth_source_name(fr.depth_source));
    if (fr.new_keyframe || fr.keyframe_mapped) {
      char name[64];
      std::snprintf(name, sizeof name, "/%06lld.invdepth",
                    static_cast<long long>(fr.keyframe_frame));
      if (!write_file(kf_dir + name, sys->keyframe_depth(), kPixels * sizeof(float))) {
        std::fclose(traj);
        return fail("cannot write " + kf_dir + name);
      }
    }
  }
  std::fclose(traj);
  std::printf(
      "%d frames, %d keyframes, %d mappings, %d lost; first conv kernel %s; arena "
      "guards %s\n",
      hdr[2], sys->keyframes(), mappings, lost, first_conv_kernel(*sys),
      arena.damaged() == 0 ? "intact" : "DAMAGED");
  return arena.damaged() == 0 ? 0 : 1;
}

#ifdef DEEPTAM_RELIABILITY_HAVE_RENDERER

long vm_kib(const char* key) {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return -1;
  char line[256];
  long v = -1;
  const size_t n = std::strlen(key);
  while (std::fgets(line, sizeof line, f) != nullptr) {
    if (std::strncmp(line, key, n) == 0 && line[n] == ':') v = std::atol(line + n + 1);
  }
  std::fclose(f);
  return v;
}

int soak(const Args& a) {
  using Clock = std::chrono::steady_clock;
  const int total = a.frames > 0 ? a.frames : 10000;
  if (a.warmup < 0 || a.warmup >= total) return fail("--warmup must be in [0, --frames)");
  std::string error;
  // Calibration frames: the start of the soak scene.
  Frames calib;
  if (render_frames(11, total, &calib, &error) != Status::kOk) return fail(error);
  Models m;
  if (build_int8_models(a, calib, &m, &error) != Status::kOk) return fail("models: " + error);
  bool ok = false;
  const system::SystemOptions o = system_options(a, calib.pose[0], &error, &ok);
  if (!ok) return fail(error);
  GuardedArena arena;
  std::unique_ptr<system::DeepTamSystem> sys(new system::DeepTamSystem);
  if (init_system(m, o, &arena, sys.get(), &error) != Status::kOk) return fail("init: " + error);
  synthetic::SyntheticSource src;
  if (src.open(render_config(total)) != Status::kOk) return fail("renderer: open failed");
  Buffer rgb = aligned_buffer(kPixels * 3), depth = aligned_buffer(kPixels * sizeof(float)),
         inv = aligned_buffer(kPixels * sizeof(float));
  float* depth_m = reinterpret_cast<float*>(depth.get());
  float* inv_d = reinterpret_cast<float*>(inv.get());

  std::printf(
      "soak: %d synthetic frames 320x240 through the int8 full loop (network width %g, "
      "mapping %d labels, %s resolution, %d frames per cost volume, %d narrow-band "
      "iterations), arena %zu bytes, first conv kernel %s\n",
      total, a.width, a.labels, a.half ? "half" : "full", a.cv_frames, a.nb_iterations, arena.bytes,
      first_conv_kernel(*sys));
  std::printf("%8s %10s %10s %10s %9s %9s %8s %8s %10s %8s\n", "frame", "VmRSS_KiB", "VmHWM_KiB",
              "d_RSS_KiB", "keyframes", "mappings", "lost", "fps", "nan_poses", "guards");
  bool counting = test::alloc_counter_active();
  if (counting) {  // the counter works: an allocation here is seen (valgrind's malloc hides it)
    const int64_t probe = test::allocation_count();
    std::unique_ptr<std::vector<int>> v(new std::vector<int>(10));
    counting = test::allocation_count() > probe;
  }
  double render_s = 0, feed_s = 0;
  int64_t feed_allocs = 0, nan_poses = 0, nan_depth_px = 0, mappings = 0, lost = 0;
  long rss_warm = -1, rss_max_after = 0, rss_first = -1;
  size_t damaged = 0;
  const Clock::time_point t0 = Clock::now();
  Clock::time_point t_last = t0;
  int last_frame = 0, done = 0;
  bool stopped_early = false;
  for (int i = 0; i < total; ++i) {
    if (a.max_seconds > 0 && i > a.warmup &&
        std::chrono::duration<double>(Clock::now() - t0).count() > a.max_seconds) {
      stopped_early = true;  // the summary says so; the checks cover the frames that ran
      break;
    }
    synthetic::Frame f;
    f.rgb = rgb.get();
    f.depth = depth_m;
    const Clock::time_point tr = Clock::now();
    if (src.render(0, i, &f) != Status::kOk) return fail("renderer: frame " + std::to_string(i));
    geometry::depth_to_inverse(depth_m, kPixels, inv_d);
    const Clock::time_point tf = Clock::now();
    system::SystemFrameResult fr;
    const int64_t before = counting ? test::allocation_count() : 0;
    // Sensor depth with the first frame only: it bootstraps the first keyframe; later keyframes
    // are mapped, and a loss re-bootstraps without depth (small motion, then FB + NB mapping),
    // so every stage of the loop keeps running.
    if (sys->feed_frame(rgb.get(), i == 0 ? inv_d : nullptr, &fr) != Status::kOk) {
      return fail("frame " + std::to_string(i) + ": " + sys->last_error().message());
    }
    if (counting) feed_allocs += test::allocation_count() - before;
    const Clock::time_point te = Clock::now();
    render_s += std::chrono::duration<double>(tf - tr).count();
    feed_s += std::chrono::duration<double>(te - tf).count();
    nan_poses += !finite_pose(fr.world_to_camera);
    mappings += fr.keyframe_mapped;
    lost += fr.lost;
    if (fr.keyframe_mapped)
      nan_depth_px += static_cast<int64_t>(nonfinite_count(sys->keyframe_depth(), kPixels));
    done = i + 1;
    if (done % a.sample_every == 0 || done == total || done == a.warmup) {
      const long rss = vm_kib("VmRSS");
      if (rss_first < 0) rss_first = rss;
      if (done == a.warmup || (a.warmup == 0 && rss_warm < 0)) rss_warm = rss;
      if (done > a.warmup && rss > rss_max_after) rss_max_after = rss;
      damaged = arena.damaged();
      const Clock::time_point now = Clock::now();
      const double dt = std::chrono::duration<double>(now - t_last).count();
      std::printf("%8d %10ld %10ld %10ld %9d %9" PRId64 " %8" PRId64 " %8.2f %10" PRId64 " %8s\n",
                  done, rss, vm_kib("VmHWM"), rss_warm >= 0 ? rss - rss_warm : 0, sys->keyframes(),
                  mappings, lost, dt > 0 ? (done - last_frame) / dt : 0.0, nan_poses,
                  damaged == 0 ? "intact" : "DAMAGED");
      std::fflush(stdout);
      t_last = now;
      last_frame = done;
    }
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  damaged = arena.damaged();
  if (stopped_early) {
    const long rss = vm_kib("VmRSS");
    if (rss > rss_max_after) rss_max_after = rss;
    std::printf("%8d %10ld %10ld %10ld %9d %9" PRId64 " %8" PRId64 " %8s %10" PRId64 " %8s\n", done,
                rss, vm_kib("VmHWM"), rss - rss_warm, sys->keyframes(), mappings, lost, "-",
                nan_poses, damaged == 0 ? "intact" : "DAMAGED");
  }
  const long growth = rss_max_after - rss_warm;
  const bool mem_ok = growth <= a.max_growth_kib;
  const bool alloc_ok = !counting || feed_allocs == 0;
  std::printf("\n%-44s %s\n", "check", "result");
  std::printf("%-44s %d of %d frames in %.0f s (%.2f fps)%s, %d keyframes, %" PRId64
              " mappings, %" PRId64 " lost\n",
              "run", done, total, wall, done / wall,
              stopped_early ? " STOPPED at --max-seconds" : "", sys->keyframes(), mappings, lost);
  std::printf("%-44s render %.1f ms, feed_frame %.1f ms (wall)\n", "time per frame",
              1e3 * render_s / done, 1e3 * feed_s / done);
  std::printf(
      "%-44s %ld KiB after %d warm-up frames, max %ld KiB after: growth %ld KiB (limit "
      "%ld) %s\n",
      "RSS growth after warm-up", rss_warm, a.warmup, rss_max_after, growth, a.max_growth_kib,
      mem_ok ? "PASS" : "FAIL");
  std::printf("%-44s %s\n", "heap allocations inside feed_frame()",
              counting ? (std::to_string(feed_allocs) + (alloc_ok ? " PASS" : " FAIL")).c_str()
                       : "not counted (no allocation hooks: sanitizer or valgrind)");
  std::printf("%-44s %zu damaged bytes of 2 x %zu %s\n", "arena guard zones", damaged,
              GuardedArena::kGuard, damaged == 0 ? "PASS" : "FAIL");
  std::printf("%-44s %" PRId64 " %s\n", "frames with a non-finite pose", nan_poses,
              nan_poses == 0 ? "PASS" : "FAIL");
  std::printf("%-44s %" PRId64 " %s\n", "non-finite pixels in mapped keyframe depths", nan_depth_px,
              nan_depth_px == 0 ? "PASS" : "FAIL");
  const bool pass = mem_ok && alloc_ok && damaged == 0 && nan_poses == 0 && nan_depth_px == 0;
  std::printf("soak %s%s\n", pass ? "PASSED" : "FAILED",
              stopped_early ? " (for the frames that ran: stopped early, not the full count)" : "");
  return pass ? 0 : 1;
}

#endif  // DEEPTAM_RELIABILITY_HAVE_RENDERER

}  // namespace
}  // namespace deeptam

int main(int argc, char** argv) {
  deeptam::Args a;
  std::string error;
  if (!deeptam::parse_args(argc, argv, &a, &error)) return deeptam::fail(error);
  if (a.mode == "run") return deeptam::run(a);
#ifdef DEEPTAM_RELIABILITY_HAVE_RENDERER
  if (a.mode == "prepare") return deeptam::prepare(a);
  if (a.mode == "soak") return deeptam::soak(a);
#else
  if (a.mode == "prepare" || a.mode == "soak") {
    return deeptam::fail(a.mode + " needs the synthetic renderer (not in this build)");
  }
#endif
  return deeptam::fail("unknown mode " + a.mode + " (prepare, run, soak)");
}
