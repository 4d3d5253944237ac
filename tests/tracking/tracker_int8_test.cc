// The Tracker on int8 models from the quantizer (quant/quantize.h): width-0.125 tracking graphs
// with random weights, calibrated on tracking inputs rendered from a synthetic sequence, then
// tracked end to end. Checks plumbing only (the metadata survives quantization, the graph IO
// dtypes are handled, int8 kernels run, results are finite and deterministic); accuracy belongs
// to the quantizer's report.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/tracking/tracker.h"
#include "host/synthetic/synthetic_source.h"
#include "quant/calibrate.h"
#include "quant/deeptam_graphs.h"
#include "quant/quantize.h"

namespace deeptam {
namespace tracking {
namespace {

using geometry::ImageFormat;
using geometry::ImageRef;
using geometry::Se3;

constexpr int kW = 320, kH = 240, kFrames = 4;

struct AlignedDeleter {
  void operator()(void* p) const { std::free(p); }
};
using Arena = std::unique_ptr<uint8_t, AlignedDeleter>;

TEST(Int8Tracker, QuantizedModelsTrackEndToEnd) {
  // Frames.
  synthetic::SyntheticConfig cfg;
  cfg.seed = 5;
  cfg.frames = kFrames;
  synthetic::SyntheticSource src;
  ASSERT_EQ(src.open(cfg), Status::kOk);
  std::vector<std::vector<uint8_t>> rgb(kFrames, std::vector<uint8_t>(kW * kH * 3));
  std::vector<std::vector<float>> inv(kFrames, std::vector<float>(kW * kH));
  std::vector<Se3> pose(kFrames);
  std::vector<float> depth(kW * kH);
  for (int i = 0; i < kFrames; ++i) {
    synthetic::Frame f;
    f.rgb = rgb[i].data();
    f.depth = depth.data();
    ASSERT_EQ(src.render(0, i, &f), Status::kOk);
    geometry::depth_to_inverse(depth.data(), depth.size(), inv[i].data());
    pose[i].R = f.T_w2c().linear();
    pose[i].t = f.T_w2c().translation();
  }
  // Quantized models.
  quant::ModelBlob blobs[kNumLevels];
  ModelView models[kNumLevels];
  std::vector<float> scratch(geometry::tracking_input_scratch_bytes(kW, kH, 3) / 4);
  for (int l = 1; l <= kNumLevels; ++l) {
    quant::NetConfig nc;
    nc.arch = "tracking" + std::to_string(l);
    nc.width = 0.125;
    quant::DtqWriter w;
    std::string error;
    ASSERT_EQ(quant::build_network(nc, quant::random_weights(9), &w, &error), Status::kOk) << error;
    quant::ModelBlob fblob;
    ASSERT_EQ(fblob.assign(w, &error), Status::kOk) << error;
    ModelView fm;
    ASSERT_EQ(ModelView::parse(fblob.data(), fblob.size(), &fm), Status::kOk);
    quant::Graph g;
    ASSERT_EQ(quant::graph_from_model(fm, &g, &error), Status::kOk) << error;
    std::vector<quant::CalibSample> samples;
    const int lw = kW >> (3 - l), lh = kH >> (3 - l);
    for (int i = 1; i < kFrames; ++i) {
      quant::CalibSample s;
      std::vector<float> flow(static_cast<size_t>(lw * lh * 14)),
          dep(static_cast<size_t>(lw * lh * 2));
      const geometry::RelativePose guess =
          geometry::to_relative_pose(geometry::relative_pose(pose[0], pose[i - 1]));
      ASSERT_EQ(geometry::build_tracking_input(
                    ImageRef{rgb[0].data(), ImageFormat::kRgbU8Hwc, kW, kH}, inv[0].data(),
                    ImageRef{rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH},
                    geometry::kCanonicalIntrinsics, guess, l, flow.data(), dep.data(),
                    scratch.data(), scratch.size() * 4),
                Status::kOk);
      s.inputs["flow_input"] = flow;
      s.inputs["depth_input"] = dep;
      samples.push_back(std::move(s));
    }
    quant::Calibration cal;
    ASSERT_EQ(quant::calibrate(g, samples, {}, &cal, &error), Status::kOk) << error;
    quant::QuantizedModel qm;
    ASSERT_EQ(quant::quantize_model(g, cal, {}, &qm, &error), Status::kOk) << error;
    quant::DtqWriter qw;
    ASSERT_EQ(quant::graph_to_writer(qm.graph, &qw, &error), Status::kOk) << error;
    ASSERT_EQ(blobs[l - 1].assign(qw, &error), Status::kOk) << error;
    ErrorInfo err;
    ASSERT_EQ(ModelView::parse(blobs[l - 1].data(), blobs[l - 1].size(), &models[l - 1], &err),
              Status::kOk)
        << err.message();
  }
  std::printf("int8 level-1 model: input 0 %s, output 0 %s, precision meta '%s'\n",
              dtype_name(models[0].tensor(models[0].input(0)).dtype),
              dtype_name(models[0].tensor(models[0].output(0)).dtype),
              models[0].meta("quantization") != nullptr ? "int8" : "?");
  const KernelTable& k = default_kernels();
  size_t bytes = 0;
  ErrorInfo err;
  ASSERT_EQ(Tracker::required_arena_bytes(models, k, k.runnable, {}, &bytes, &err), Status::kOk)
      << err.message();
  std::vector<Se3> results[2];
  for (int run = 0; run < 2; ++run) {
    Arena arena(static_cast<uint8_t*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64)));
    std::memset(arena.get(), run == 0 ? 0 : 0x5A, bytes);
    Tracker tracker;
    ASSERT_EQ(tracker.init(models, k, ByteSpan{arena.get(), bytes}), Status::kOk)
        << tracker.last_error().message();
    bool int8_kernel = false;
    for (int l = 1; l <= kNumLevels; ++l) {
      const Engine* e = tracker.engine(l);
      for (int32_t op = 0; op < e->num_ops(); ++op) {
        int8_kernel = int8_kernel || std::strstr(e->kernel_name(op), "_s8") != nullptr;
      }
    }
    EXPECT_TRUE(int8_kernel);
    SequenceTracker st;
    SequenceOptions so;
    so.init_pose = pose[0];
    ASSERT_EQ(st.init(&tracker, so), Status::kOk);
    for (int i = 0; i < kFrames; ++i) {
      FrameResult fr;
      ASSERT_EQ(st.feed_frame(ImageRef{rgb[i].data(), ImageFormat::kRgbU8Hwc, kW, kH},
                              inv[i].data(), &fr),
                Status::kOk)
          << tracker.last_error().message();
      if (i > 0) {
        EXPECT_TRUE(fr.track.world_to_current.t.allFinite());
        EXPECT_EQ(fr.track.failure_reasons & kFailureNonFinite, 0u);
      }
      results[run].push_back(fr.world_to_camera);
    }
  }
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(results[0][i].R, results[1][i].R);
    EXPECT_EQ(results[0][i].t, results[1][i].t);
  }
}

}  // namespace
}  // namespace tracking
}  // namespace deeptam
