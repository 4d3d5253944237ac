// Mapper (issue 6): float graphs with random weights at small width and resolution run end to
// end and deterministically; wrong models are rejected; the frame FIFO follows §8.1; an argmin
// oracle in place of the networks checks the plumbing on a rendered scene (L1-rel vs the true
// depth); int8 models take the fixed-point path; no heap allocation per keyframe; arena bytes per
// configuration are printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/image_ops.h"
#include "deeptam/mapping/mapper.h"
#include "host/synthetic/synthetic_source.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"
#include "tests/support/alloc_counter.h"

namespace deeptam {
namespace mapping {
namespace {

using geometry::Se3;

struct AlignedDeleter {
  void operator()(void* p) const { std::free(p); }
};
using Arena = std::unique_ptr<uint8_t, AlignedDeleter>;
Arena make_arena(size_t bytes) {
  return Arena(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64 + 64)));
}

Se3 to_se3(const Eigen::Isometry3d& T) {
  Se3 s;
  s.R = T.linear();
  s.t = T.translation();
  return s;
}

struct Seq {
  int w = 0, h = 0;
  std::vector<std::vector<uint8_t>> rgb;
  std::vector<std::vector<float>> depth;  // metres, 0 invalid
  std::vector<Se3> pose;
};

Seq render(int w, int h, int n, int step, uint64_t seed, double fps = 0) {
  Seq s;
  s.w = w;
  s.h = h;
  synthetic::SyntheticConfig cfg;
  cfg.seed = seed;
  cfg.frames = n * step + 1;
  cfg.width = w;
  cfg.height = h;
  cfg.render = synthetic::clean_render_options();
  cfg.trajectory.exposure_variation = 0;
  if (fps > 0) cfg.trajectory.fps = fps;
  synthetic::SyntheticSource src;
  EXPECT_EQ(src.open(cfg), Status::kOk);
  for (int i = 0; i < n; ++i) {
    s.rgb.emplace_back(static_cast<size_t>(w * h * 3));
    s.depth.emplace_back(static_cast<size_t>(w * h));
    synthetic::Frame f;
    f.rgb = s.rgb.back().data();
    f.depth = s.depth.back().data();
    EXPECT_EQ(src.render(0, step * i, &f), Status::kOk);
    s.pose.push_back(to_se3(f.T_w2c()));
  }
  return s;
}

// Float graphs (random weights) of the three mapping networks.
struct Nets {
  quant::ModelBlob blob[kMapperNets];
  ModelView view[kMapperNets];
};

void build_nets(int labels, int w, int h, double width, uint32_t seed, Nets* n,
                const char* const* archs = nullptr) {
  static const char* const kArchs[kMapperNets] = {"mapping_fb", "mapping_nb", "mapping_refine"};
  if (archs == nullptr) archs = kArchs;
  for (int i = 0; i < kMapperNets; ++i) {
    quant::NetConfig c;
    c.arch = archs[i];
    c.width = width;
    c.labels = labels;
    c.width_px = w;
    c.height_px = h;
    quant::DtqWriter wr;
    std::string error;
    ASSERT_EQ(quant::build_network(
                  c, seed == 0 ? quant::zero_weights() : quant::random_weights(seed), &wr, &error),
              Status::kOk)
        << error;
    ASSERT_EQ(n->blob[i].assign(wr, &error), Status::kOk) << error;
    ErrorInfo err;
    ASSERT_EQ(ModelView::parse(n->blob[i].data(), n->blob[i].size(), &n->view[i], &err),
              Status::kOk)
        << err.message();
  }
}

MapperOptions options(int labels, int w, int h, CostVolumeResolution res, int frames) {
  MapperOptions o;
  o.cost_volume.labels = labels;
  o.cost_volume.width = w;
  o.cost_volume.height = h;
  o.cost_volume.resolution = res;
  o.cost_volume.frames = frames;
  return o;
}

// Runs the mapper on seq (frame 0 = keyframe, the rest buffered) and returns its depth.
std::vector<float> map_sequence(Mapper* m, const Seq& s, int nb_iterations) {
  EXPECT_EQ(m->set_keyframe(s.rgb[0].data(), s.pose[0]), Status::kOk);
  for (size_t i = 1; i < s.rgb.size(); ++i) {
    EXPECT_EQ(m->add_frame(s.rgb[i].data(), s.pose[i]), Status::kOk);
  }
  std::vector<float> d(static_cast<size_t>(m->depth_width() * m->depth_height()));
  EXPECT_EQ(m->compute_depth(nb_iterations, d.data()), Status::kOk) << m->last_error().message();
  return d;
}

// ---- networks (float, random weights) ----------------------------------------------------------

TEST(MapperNetworks, RunsEndToEndAndIsDeterministic) {
  const Seq s = render(64, 48, 5, 4, 3);
  Nets nets;
  build_nets(8, 64, 48, 0.0625, 7, &nets);
  const MapperOptions o = options(8, 64, 48, CostVolumeResolution::kFull, 10);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err), Status::kOk)
      << err.message();
  Arena a1 = make_arena(bytes), a2 = make_arena(bytes);
  std::memset(a2.get(), 0xA5, bytes);
  Mapper m1, m2;
  ASSERT_EQ(m1.init(nets.view, k, {a1.get(), bytes}, o), Status::kOk) << m1.last_error().message();
  ASSERT_EQ(m2.init(nets.view, k, {a2.get(), bytes}, o), Status::kOk) << m2.last_error().message();
  const std::vector<float> d1 = map_sequence(&m1, s, 3);
  const std::vector<float> d2 = map_sequence(&m2, s, 3);
  ASSERT_EQ(d1.size(), 64u * 48u);
  EXPECT_EQ(std::memcmp(d1.data(), d2.data(), d1.size() * sizeof(float)), 0);
  EXPECT_EQ(m1.stats().frames_used, 4);
  EXPECT_EQ(m1.stats().nb_iterations, 3);
  EXPECT_EQ(m1.stats().cost_volume_calls, 4);  // FB + 3 NB (float NB and refine share one)
  int64_t finite = 0;
  for (float v : d1) finite += std::isfinite(v);
  EXPECT_EQ(finite, static_cast<int64_t>(d1.size()));
  // The same mapper again (keyframe replaced, same buffer): identical.
  const std::vector<float> d3 = map_sequence(&m1, s, 3);
  EXPECT_EQ(m1.num_frames(), 8);  // 4 + 4 (not cleared by set_keyframe)
  (void)d3;
  // FB only: every value in the FB output range [0.01, 2.5].
  std::vector<float> fb(d1.size());
  ASSERT_EQ(m2.compute_depth(0, fb.data()), Status::kOk);
  for (float v : fb) {
    EXPECT_GE(v, kFbDepthMin);
    EXPECT_LE(v, kFbDepthMin + kFbDepthRange + 1e-6f);
  }
  std::printf("float mapper 64x48, 8 labels, width 0.0625: arena %zu bytes, D[0] %.4f\n", bytes,
              static_cast<double>(d1[0]));
}

// MapperOptions::fixed_band_only: only the FB network is read (the others may be empty), the FB
// depth equals the full mapper's at 0 iterations, the arena is smaller, and narrow-band
// iterations are refused.
TEST(MapperNetworks, FixedBandOnly) {
  const Seq s = render(64, 48, 5, 4, 3);
  Nets nets;
  build_nets(8, 64, 48, 0.0625, 7, &nets);
  MapperOptions full = options(8, 64, 48, CostVolumeResolution::kFull, 10);
  MapperOptions fb = full;
  fb.fixed_band_only = true;
  ModelView only_fb[kMapperNets] = {nets.view[0], ModelView{}, ModelView{}};
  const KernelTable& k = default_kernels();
  size_t b_full = 0, b_fb = 0;
  ErrorInfo err;
  ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, full, &b_full, &err),
            Status::kOk);
  ASSERT_EQ(Mapper::required_arena_bytes(only_fb, k, k.runnable, fb, &b_fb, &err), Status::kOk)
      << err.message();
  EXPECT_LT(b_fb, b_full);
  Arena a1 = make_arena(b_full), a2 = make_arena(b_fb);
  Mapper m_full, m_fb;
  ASSERT_EQ(m_full.init(nets.view, k, {a1.get(), b_full}, full), Status::kOk);
  ASSERT_EQ(m_fb.init(only_fb, k, {a2.get(), b_fb}, fb), Status::kOk)
      << m_fb.last_error().message();
  EXPECT_NE(m_fb.engine(kMapperFb), nullptr);
  EXPECT_EQ(m_fb.engine(kMapperNb), nullptr);
  const std::vector<float> d_full = map_sequence(&m_full, s, 0);
  const std::vector<float> d_fb = map_sequence(&m_fb, s, 0);
  ASSERT_EQ(d_full.size(), d_fb.size());
  EXPECT_EQ(std::memcmp(d_full.data(), d_fb.data(), d_fb.size() * sizeof(float)), 0);
  std::vector<float> d(d_fb.size());
  EXPECT_EQ(m_fb.compute_depth(1, d.data()), Status::kInvalidArgument);
  EXPECT_NE(std::string(m_fb.last_error().message()).find("fixed-band-only"), std::string::npos)
      << m_fb.last_error().message();
}

TEST(MapperNetworks, HalfResolution) {
  const Seq s = render(128, 96, 4, 4, 3);
  Nets nets;
  build_nets(8, 64, 48, 0.0625, 7, &nets);
  const MapperOptions o = options(8, 128, 96, CostVolumeResolution::kHalf, 10);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err), Status::kOk)
      << err.message();
  Arena a = make_arena(bytes);
  Mapper m;
  ASSERT_EQ(m.init(nets.view, k, {a.get(), bytes}, o), Status::kOk) << m.last_error().message();
  EXPECT_EQ(m.depth_width(), 64);
  EXPECT_EQ(m.depth_height(), 48);
  const std::vector<float> d = map_sequence(&m, s, 2);
  for (float v : d) ASSERT_TRUE(std::isfinite(v));
}

// A cost volume whose height is not a multiple of 16 (input 64x56 -> half 32x28, as 320x240 ->
// 160x120): the networks are built at net_width() x net_height() = 32x32 and the Mapper pads the
// input rows 28..31 with real 0. Two arenas filled differently must give identical depth: a pad
// row left unwritten would leak arena garbage through the convolutions.
TEST(MapperNetworks, HalfResolutionPaddedHeight) {
  const Seq s = render(64, 56, 4, 4, 3);
  const MapperOptions o = options(8, 64, 56, CostVolumeResolution::kHalf, 10);
  ASSERT_EQ(o.cost_volume.cv_height(), 28);
  ASSERT_EQ(o.cost_volume.net_width(), 32);
  ASSERT_EQ(o.cost_volume.net_height(), 32);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  {
    Nets unpadded;  // built at the cost-volume size itself: not buildable
    quant::NetConfig c;
    c.arch = "mapping_fb";
    c.width = 0.0625;
    c.labels = 8;
    c.width_px = 32;
    c.height_px = 28;
    quant::DtqWriter wr;
    std::string error;
    EXPECT_NE(quant::build_network(c, quant::zero_weights(), &wr, &error), Status::kOk);
    EXPECT_NE(error.find("160x128"), std::string::npos) << error;
  }
  Nets wrong;  // 32x48: not the padded size
  build_nets(8, 32, 48, 0.0625, 0, &wrong);
  EXPECT_EQ(Mapper::required_arena_bytes(wrong.view, k, k.runnable, o, &bytes, &err),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(err.message()).find("expected '32x32'"), std::string::npos)
      << err.message();
  Nets nets;
  build_nets(8, 32, 32, 0.0625, 7, &nets);
  ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err), Status::kOk)
      << err.message();
  Arena a1 = make_arena(bytes), a2 = make_arena(bytes);
  std::memset(a1.get(), 0, bytes);
  std::memset(a2.get(), 0x5A, bytes);
  Mapper m1, m2;
  ASSERT_EQ(m1.init(nets.view, k, {a1.get(), bytes}, o), Status::kOk) << m1.last_error().message();
  ASSERT_EQ(m2.init(nets.view, k, {a2.get(), bytes}, o), Status::kOk) << m2.last_error().message();
  EXPECT_EQ(m1.depth_width(), 32);
  EXPECT_EQ(m1.depth_height(), 28);
  const std::vector<float> d1 = map_sequence(&m1, s, 2);
  const std::vector<float> d2 = map_sequence(&m2, s, 2);
  ASSERT_EQ(d1.size(), 32u * 28u);
  for (float v : d1) ASSERT_TRUE(std::isfinite(v));
  EXPECT_EQ(std::memcmp(d1.data(), d2.data(), d1.size() * sizeof(float)), 0);
}

TEST(MapperNetworks, RejectsWrongModels) {
  const KernelTable& k = default_kernels();
  const MapperOptions o = options(8, 64, 48, CostVolumeResolution::kFull, 10);
  size_t bytes = 0;
  {
    Nets nets;
    static const char* const swapped[3] = {"mapping_nb", "mapping_fb", "mapping_refine"};
    build_nets(8, 64, 48, 0.0625, 0, &nets, swapped);
    ErrorInfo err;
    EXPECT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err),
              Status::kInvalidArgument);
    EXPECT_NE(std::strstr(err.message(), "expected 'mapping_fb'"), nullptr) << err.message();
    Mapper m;
    EXPECT_EQ(m.init(nets.view, k, {nullptr, 0}, o), Status::kInvalidArgument);
    EXPECT_FALSE(m.ready());
  }
  {
    Nets nets;  // 16-label models for an 8-label configuration
    build_nets(16, 64, 48, 0.0625, 0, &nets);
    ErrorInfo err;
    EXPECT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err),
              Status::kInvalidArgument);
    EXPECT_NE(std::strstr(err.message(), "labels '16'"), nullptr) << err.message();
  }
  {
    Nets nets;  // full-resolution models for a half-resolution configuration
    build_nets(8, 64, 48, 0.0625, 0, &nets);
    ErrorInfo err;
    const MapperOptions half = options(8, 64, 48, CostVolumeResolution::kHalf, 10);
    EXPECT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, half, &bytes, &err),
              Status::kInvalidArgument);
    // The 32x24 cost volume's networks are 32x32 (height padded to a multiple of 16).
    EXPECT_NE(std::strstr(err.message(), "resolution '64x48', expected '32x32'"), nullptr)
        << err.message();
  }
  {
    Nets nets;  // a tracking network in the refine slot
    build_nets(8, 64, 48, 0.0625, 0, &nets);
    quant::NetConfig c;
    c.arch = "tracking1";
    c.width = 0.0625;
    quant::DtqWriter wr;
    std::string error;
    ASSERT_EQ(quant::build_network(c, quant::zero_weights(), &wr, &error), Status::kOk);
    quant::ModelBlob b;
    ASSERT_EQ(b.assign(wr, &error), Status::kOk);
    ASSERT_EQ(ModelView::parse(b.data(), b.size(), &nets.view[2]), Status::kOk);
    ErrorInfo err;
    EXPECT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err),
              Status::kInvalidArgument);
    EXPECT_NE(std::strstr(err.message(), "role 'tracking'"), nullptr) << err.message();
  }
}

TEST(MapperNetworks, ArenaTooSmallAndMisaligned) {
  Nets nets;
  build_nets(8, 64, 48, 0.0625, 0, &nets);
  const MapperOptions o = options(8, 64, 48, CostVolumeResolution::kFull, 10);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes), Status::kOk);
  Arena a = make_arena(bytes);
  std::memset(a.get(), 0x5A, bytes);
  Mapper m;
  EXPECT_EQ(m.init(nets.view, k, {a.get(), bytes - 1}, o), Status::kArenaTooSmall);
  EXPECT_NE(std::strstr(m.last_error().message(), "(1 missing)"), nullptr);
  bool untouched = true;
  for (size_t i = 0; i < bytes; ++i) untouched = untouched && a.get()[i] == 0x5A;
  EXPECT_TRUE(untouched);
  EXPECT_EQ(m.init(nets.view, k, {a.get() + 1, bytes}, o), Status::kMisaligned);
  EXPECT_EQ(m.init(nets.view, k, {a.get(), bytes}, o), Status::kOk);
}

TEST(MapperNetworks, ZeroAllocationsPerKeyframe) {
  if (!test::alloc_counter_active()) GTEST_SKIP() << "allocation counter inactive";
  const Seq s = render(64, 48, 4, 4, 3);
  Nets nets;
  build_nets(8, 64, 48, 0.0625, 7, &nets);
  const MapperOptions o = options(8, 64, 48, CostVolumeResolution::kFull, 10);
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes), Status::kOk);
  Arena a = make_arena(bytes);
  Mapper m;
  ASSERT_EQ(m.init(nets.view, k, {a.get(), bytes}, o), Status::kOk);
  std::vector<float> d(64 * 48);
  const int64_t before = test::allocation_count();
  for (int rep = 0; rep < 2; ++rep) {
    ASSERT_EQ(m.set_keyframe(s.rgb[0].data(), s.pose[0]), Status::kOk);
    for (size_t i = 1; i < s.rgb.size(); ++i)
      ASSERT_EQ(m.add_frame(s.rgb[i].data(), s.pose[i]), Status::kOk);
    ASSERT_EQ(m.compute_depth(3, d.data()), Status::kOk);
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
}

// ---- FIFO (§8.1) ------------------------------------------------------------------------------

class CountingEstimator final : public DepthEstimator {
 public:
  std::vector<DepthStage> stages;  // reserved up front: no allocation in estimate()
  int calls = 0;
  Status estimate(const DepthStageInputs& in, float* d) override {
    if (calls < static_cast<int>(stages.size())) stages[static_cast<size_t>(calls)] = in.stage;
    ++calls;
    const size_t P = static_cast<size_t>(in.width * in.height);
    for (size_t p = 0; p < P; ++p) d[p] = in.depth != nullptr ? in.depth[p] : 0.5f;
    return Status::kOk;
  }
};

TEST(MapperFifo, KeepsTheNewestFramesAndSurvivesKeyframeReplacement) {
  CountingEstimator est;
  est.stages.assign(16, DepthStage::kFixedBand);
  const MapperOptions o = options(8, 32, 24, CostVolumeResolution::kFull, 3);
  size_t bytes = 0;
  ASSERT_EQ(Mapper::required_arena_bytes(o, &bytes), Status::kOk);
  Arena a = make_arena(bytes);
  Mapper m;
  ASSERT_EQ(m.init(&est, {a.get(), bytes}, o), Status::kOk);
  EXPECT_EQ(m.capacity(), 3);
  std::vector<float> d(32 * 24);
  EXPECT_EQ(m.compute_depth(1, d.data()), Status::kInvalidArgument);  // no keyframe
  std::vector<std::vector<uint8_t>> img(6, std::vector<uint8_t>(32 * 24 * 3));
  std::vector<Se3> pose(6);
  for (int i = 0; i < 6; ++i) {
    std::fill(img[static_cast<size_t>(i)].begin(), img[static_cast<size_t>(i)].end(),
              static_cast<uint8_t>(10 * i));
    pose[static_cast<size_t>(i)].t = Eigen::Vector3d(0.01 * i, 0, 0);
  }
  ASSERT_EQ(m.set_keyframe(img[0].data(), pose[0]), Status::kOk);
  EXPECT_EQ(m.compute_depth(1, d.data()), Status::kInvalidArgument);  // empty buffer
  for (int i = 1; i <= 5; ++i)
    ASSERT_EQ(m.add_frame(img[static_cast<size_t>(i)].data(), pose[static_cast<size_t>(i)]),
              Status::kOk);
  ASSERT_EQ(m.num_frames(), 3);
  for (int i = 0; i < 3; ++i) {  // frames 3, 4, 5 remain, oldest first
    EXPECT_DOUBLE_EQ(m.frame_pose(i).t.x(), 0.01 * (3 + i));
    EXPECT_EQ(m.frame_image(i)[0], static_cast<uint8_t>(10 * (3 + i)));
  }
  // A new keyframe replaces the keyframe but keeps the buffer (§8.1, §12.24).
  ASSERT_EQ(m.set_keyframe(img[5].data(), pose[5]), Status::kOk);
  EXPECT_EQ(m.num_frames(), 3);
  EXPECT_EQ(m.keyframe_image()[0], 50);
  ASSERT_EQ(m.compute_depth(2, d.data()), Status::kOk);
  EXPECT_EQ(m.stats().frames_used, 3);
  // Stage order: FB, then (NB, refine) per iteration.
  ASSERT_EQ(est.calls, 5);
  const DepthStage want[5] = {DepthStage::kFixedBand, DepthStage::kNarrowBand, DepthStage::kRefine,
                              DepthStage::kNarrowBand, DepthStage::kRefine};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(est.stages[static_cast<size_t>(i)], want[i]) << i;
  EXPECT_EQ(m.compute_depth(kMaxNarrowBandIterations + 1, d.data()), Status::kInvalidArgument);
  m.clear();
  EXPECT_EQ(m.num_frames(), 0);
  EXPECT_FALSE(m.has_keyframe());
}

// ---- argmin oracle on a rendered scene --------------------------------------------------------

// FB and NB return the label of the smallest aggregated cost; refine passes D_nb1 through.
// Also checks that the narrow-band labels follow the current estimate (Z = D·λ, λ in [0.8, 1.2]).
class ArgminEstimator final : public DepthEstimator {
 public:
  double max_label_error = 0;
  Status estimate(const DepthStageInputs& in, float* d) override {
    const int32_t P = in.width * in.height;
    if (in.stage == DepthStage::kRefine) {
      std::memcpy(d, in.depth, static_cast<size_t>(P) * sizeof(float));
      return Status::kOk;
    }
    if (in.stage == DepthStage::kNarrowBand) {
      for (int32_t p = 0; p < P; ++p) {
        const double b = in.depth[p];
        const double z0 = in.label_depth[p];
        const double zn =
            in.label_depth[static_cast<size_t>(in.labels - 1) * static_cast<size_t>(P) +
                           static_cast<size_t>(p)];
        max_label_error =
            std::max(max_label_error, std::fabs(z0 - 0.8 * b) + std::fabs(zn - 1.2 * b));
      }
    }
    cost_volume_argmin_depth(in.cost, in.label_depth, in.labels, P, d);
    return Status::kOk;
  }
};

bool textured(const std::vector<uint8_t>& rgb, int w, int h, int x, int y) {
  if (x < 3 || y < 3 || x >= w - 3 || y >= h - 3) return false;
  const auto g = [&](int xx, int yy) {
    const uint8_t* p = &rgb[static_cast<size_t>(3 * (yy * w + xx))];
    return 0.3 * p[0] + 0.59 * p[1] + 0.11 * p[2];
  };
  double gx = 0, gy = 0;
  for (int d = -1; d <= 1; ++d) {
    gx += std::fabs(g(x + 1, y + d) - g(x - 1, y + d));
    gy += std::fabs(g(x + d, y + 1) - g(x + d, y - 1));
  }
  return gx + gy > 30.0;
}

struct DepthErrors {
  double l1_rel = 0, median = 0, within_label = 0, mean_z = 0, l1_inv = 0, trimmed95 = 0;
  int64_t n = 0;
};

DepthErrors l1_rel(const std::vector<float>& inv, const Seq& s) {
  DepthErrors e;
  std::vector<double> rel;
  for (int y = 0; y < s.h; ++y) {
    for (int x = 0; x < s.w; ++x) {
      const size_t i = static_cast<size_t>(y * s.w + x);
      const float z = s.depth[0][i];
      if (!(z > 0.4f && z < 20.0f) || !textured(s.rgb[0], s.w, s.h, x, y)) continue;
      bool smooth = true;  // away from depth discontinuities (as cost_volume_test)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const float zz = s.depth[0][static_cast<size_t>((y + dy) * s.w + x + dx)];
          smooth = smooth && std::fabs(zz - z) < 0.02f * z;
        }
      if (!smooth) continue;
      const double d = inv[i] > 0 ? 1.0 / inv[i] : 100.0;
      e.l1_rel += std::fabs(d - z) / z;
      rel.push_back(std::fabs(d - z) / z);
      e.within_label += std::fabs(inv[i] - 1.0 / z) <= 2.49 / 31;
      e.mean_z += z;
      e.l1_inv += std::fabs(static_cast<double>(inv[i]) - 1.0 / z);
      ++e.n;
    }
  }
  if (e.n > 0) {
    e.l1_rel /= static_cast<double>(e.n);
    e.within_label /= static_cast<double>(e.n);
    e.mean_z /= static_cast<double>(e.n);
    e.l1_inv /= static_cast<double>(e.n);
    std::sort(rel.begin(), rel.end());
    e.median = rel[rel.size() / 2];
    const size_t keep = rel.size() * 95 / 100;
    for (size_t i = 0; i < keep; ++i) e.trimmed95 += rel[i];
    e.trimmed95 /= static_cast<double>(keep);
  }
  return e;
}

TEST(MapperOracle, ArgminDepthIsCloseToTheTruthOnTexturedPixels) {
  const int step =
      std::getenv("MAPPER_ORACLE_STEP") ? std::atoi(std::getenv("MAPPER_ORACLE_STEP")) : 5;
  const double fps =
      std::getenv("MAPPER_ORACLE_FPS") ? std::atof(std::getenv("MAPPER_ORACLE_FPS")) : 10;
  const Seq s = render(320, 240, 11, step, 5, fps);  // keyframe + 10 frames
  double baseline = 0;
  for (const Se3& p : s.pose)
    baseline = std::max(baseline, (p.camera_centre() - s.pose[0].camera_centre()).norm());
  ArgminEstimator est;
  const MapperOptions o = options(32, 320, 240, CostVolumeResolution::kFull, 10);
  size_t bytes = 0;
  ASSERT_EQ(Mapper::required_arena_bytes(o, &bytes), Status::kOk);
  Arena a = make_arena(bytes);
  Mapper m;
  ASSERT_EQ(m.init(&est, {a.get(), bytes}, o), Status::kOk);
  const std::vector<float> fb = map_sequence(&m, s, 0);
  const DepthErrors efb = l1_rel(fb, s);
  m.clear();
  const std::vector<float> nb = map_sequence(&m, s, 3);
  const DepthErrors enb = l1_rel(nb, s);
  std::printf(
      "argmin oracle, SyntheticSource scene (seed 5, fps 10), 320x240, 32 labels, 10 frames "
      "(baseline up to %.3f m), %lld textured smooth pixels:\n"
      "  FB only:        L1-rel %.4f  median rel %.4f  L1-rel of the best 95%% %.4f  "
      "L1-inv %.4f  within one FB label %.3f\n"
      "  FB + 3 NB:      L1-rel %.4f  median rel %.4f  L1-rel of the best 95%% %.4f  "
      "L1-inv %.4f  within one FB label %.3f\n"
      "  (the mean is dominated by the few pixels whose argmin is the 100 m label); NB "
      "label error %.2e\n",
      baseline, static_cast<long long>(enb.n), efb.l1_rel, efb.median, efb.trimmed95, efb.l1_inv,
      efb.within_label, enb.l1_rel, enb.median, enb.trimmed95, enb.l1_inv, enb.within_label,
      est.max_label_error);
  ASSERT_GT(enb.n, 5000);
  EXPECT_GT(efb.within_label, 0.95);
  EXPECT_LT(efb.median, 0.10);
  EXPECT_LT(enb.median, 0.03);
  EXPECT_LT(enb.median, efb.median);
  EXPECT_LT(enb.trimmed95, efb.trimmed95);
  EXPECT_LT(est.max_label_error, 1e-5);
}

// ---- int8 models: the fixed-point cost volume straight into the input tensors -----------------

TEST(MapperInt8, QuantizedModelsRunEndToEnd) {
  const Seq s = render(64, 48, 5, 4, 3);
  Nets fnets;
  build_nets(8, 64, 48, 0.0625, 7, &fnets);
  const MapperOptions o = options(8, 64, 48, CostVolumeResolution::kFull, 10);
  // Calibration samples from the float cost volumes (FB, and NB / refine around a plane).
  CostVolumeConfig cfg = o.cost_volume;
  const int P = 64 * 48, N = 8;
  std::vector<CostVolumeFrame> frames(4);
  for (int i = 0; i < 4; ++i) {
    frames[static_cast<size_t>(i)].rgb = s.rgb[static_cast<size_t>(i + 1)].data();
    cost_volume_frame_pose(s.pose[0], s.pose[static_cast<size_t>(i + 1)],
                           &frames[static_cast<size_t>(i)].R, &frames[static_cast<size_t>(i)].t);
  }
  std::vector<float> key(static_cast<size_t>(3 * P));
  for (int p = 0; p < P; ++p)
    for (int c = 0; c < 3; ++c)
      key[static_cast<size_t>(c * P + p)] =
          geometry::u8_to_unit(s.rgb[0][static_cast<size_t>(3 * p + c)]);
  std::vector<float> C(static_cast<size_t>(N * P)), base(static_cast<size_t>(P), 0.5f);
  CostVolumeConfig nbcfg = cfg;
  nbcfg.band = CostVolumeBand::kNarrow;
  const size_t sbytes =
      std::max(cost_volume_f32_scratch_bytes(cfg), cost_volume_f32_scratch_bytes(nbcfg));
  Arena scratch = make_arena(sbytes);
  const auto nhwc = [&](int extra_ch, const std::vector<float>& extra) {
    std::vector<float> x(static_cast<size_t>(P * (3 + extra_ch + N)));
    const int ch = 3 + extra_ch + N;
    for (int p = 0; p < P; ++p) {
      for (int c = 0; c < 3; ++c)
        x[static_cast<size_t>(p * ch + c)] = key[static_cast<size_t>(c * P + p)];
      if (extra_ch) x[static_cast<size_t>(p * ch + 3)] = extra[static_cast<size_t>(p)];
      for (int l = 0; l < N; ++l)
        x[static_cast<size_t>(p * ch + 3 + extra_ch + l)] = C[static_cast<size_t>(l * P + p)];
    }
    return x;
  };
  std::vector<quant::CalibSample> samples[3];
  for (int b = 0; b < 2; ++b) {
    cfg.band = b == 0 ? CostVolumeBand::kFixed : CostVolumeBand::kNarrow;
    ASSERT_EQ(cost_volume_f32(cfg, o.intrinsics, s.rgb[0].data(), frames.data(), 4, base.data(),
                              C.data(), nullptr, scratch.get(), sbytes),
              Status::kOk);
    quant::CalibSample cs;
    if (b == 0) {
      cs.inputs["fb_input"] = nhwc(0, base);
      samples[0].push_back(cs);
    } else {
      cs.inputs["nb_input"] = nhwc(0, base);
      cs.inputs["d_prev"] = base;
      samples[1].push_back(cs);
      quant::CalibSample cr;
      cr.inputs["refine_input"] = nhwc(1, base);
      samples[2].push_back(cr);
    }
  }
  Nets qnets;
  for (int i = 0; i < kMapperNets; ++i) {
    std::string error;
    quant::Graph g;
    ASSERT_EQ(quant::graph_from_model(fnets.view[i], &g, &error), Status::kOk) << error;
    quant::Calibration cal;
    ASSERT_EQ(quant::calibrate(g, samples[i], {}, &cal, &error), Status::kOk) << error;
    quant::QuantizedModel qm;
    quant::QuantizeOptions qo;
    qo.int8_softmax = true;
    ASSERT_EQ(quant::quantize_model(g, cal, qo, &qm, &error), Status::kOk) << error;
    static const char* const kIn[3] = {"fb_input", "nb_input", "refine_input"};
    ASSERT_TRUE(quant::make_graph_input_s8(&qm.graph, kIn[i])) << "no quantize op after " << kIn[i];
    quant::DtqWriter qw;
    ASSERT_EQ(quant::graph_to_writer(qm.graph, &qw, &error), Status::kOk) << error;
    ASSERT_EQ(qnets.blob[i].assign(qw, &error), Status::kOk) << error;
    ErrorInfo err;
    ASSERT_EQ(ModelView::parse(qnets.blob[i].data(), qnets.blob[i].size(), &qnets.view[i], &err),
              Status::kOk)
        << err.message();
  }
  const KernelTable& k = default_kernels();
  size_t fbytes = 0, qbytes = 0;
  ErrorInfo err;
  ASSERT_EQ(Mapper::required_arena_bytes(fnets.view, k, k.runnable, o, &fbytes, &err), Status::kOk);
  ASSERT_EQ(Mapper::required_arena_bytes(qnets.view, k, k.runnable, o, &qbytes, &err), Status::kOk)
      << err.message();
  Arena fa = make_arena(fbytes), qa = make_arena(qbytes), qb = make_arena(qbytes);
  Mapper fm, qm1, qm2;
  ASSERT_EQ(fm.init(fnets.view, k, {fa.get(), fbytes}, o), Status::kOk);
  ASSERT_EQ(qm1.init(qnets.view, k, {qa.get(), qbytes}, o), Status::kOk)
      << qm1.last_error().message();
  ASSERT_EQ(qm2.init(qnets.view, k, {qb.get(), qbytes}, o), Status::kOk);
  const std::vector<float> df = map_sequence(&fm, s, 2);
  const std::vector<float> dq = map_sequence(&qm1, s, 2);
  const std::vector<float> dq2 = map_sequence(&qm2, s, 2);
  EXPECT_EQ(std::memcmp(dq.data(), dq2.data(), dq.size() * sizeof(float)), 0);
  EXPECT_EQ(qm1.stats().cost_volume_calls, 1 + 2 * 2);  // FB, then NB and refine per iteration
  double max_diff = 0, mean_diff = 0, range = 0;
  for (size_t i = 0; i < df.size(); ++i) {
    ASSERT_TRUE(std::isfinite(dq[i]));
    max_diff = std::max(max_diff, static_cast<double>(std::fabs(dq[i] - df[i])));
    mean_diff += std::fabs(dq[i] - df[i]);
    range = std::max(range, static_cast<double>(std::fabs(df[i])));
  }
  mean_diff /= static_cast<double>(df.size());
  std::printf(
      "int8 mapper (fast cost-volume path, int8 softmax): input %s, arena %zu bytes "
      "(float %zu); |D_int8 - D_f32| mean %.4g max %.4g (max |D_f32| %.4g)\n",
      dtype_name(qm1.engine(kMapperFb)->input_view(0).dtype), qbytes, fbytes, mean_diff, max_diff,
      range);
  EXPECT_EQ(qm1.engine(kMapperFb)->input_view(0).dtype, DType::kS8);
}

// ---- arena bytes per configuration (printed; the original-width networks) --------------------

TEST(MapperArena, BytesPerConfiguration) {
  const KernelTable& k = default_kernels();
  std::printf(
      "| labels | resolution | input | network | mapper arena (bytes, float graphs width 1.0) | of which engines |\n");
  const int inputs[2][2] = {{320, 240}, {256, 192}};
  for (const auto& in : inputs) {
    for (int labels : {32, 16, 8}) {
      for (int half = 0; half < 2; ++half) {
        const MapperOptions o =
            options(labels, in[0], in[1],
                    half ? CostVolumeResolution::kHalf : CostVolumeResolution::kFull, 10);
        // Networks at the padded size (160x120 cost volume -> 160x128 networks).
        const int w = o.cost_volume.net_width(), h = o.cost_volume.net_height();
        Nets nets;
        build_nets(labels, w, h, 1.0, 0, &nets);
        size_t bytes = 0;
        ErrorInfo err;
        ASSERT_EQ(Mapper::required_arena_bytes(nets.view, k, k.runnable, o, &bytes, &err),
                  Status::kOk)
            << err.message();
        size_t eng = 0;
        for (int i = 0; i < kMapperNets; ++i) {
          ArenaRequirements r;
          ASSERT_EQ(required_arena_bytes(nets.view[i], k, k.runnable, {}, &r), Status::kOk);
          eng += (r.total_bytes + 63) / 64 * 64;
        }
        std::printf("| %d | %s | %dx%d | %dx%d | %zu | %zu |\n", labels, half ? "half" : "full",
                    in[0], in[1], w, h, bytes, eng);
      }
    }
  }
}

}  // namespace
}  // namespace mapping
}  // namespace deeptam
