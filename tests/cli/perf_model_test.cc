// The ARM performance model (host/perf_model/perf_model.h) against figures computed by hand from
// its loop table, the real-time drop rule on synthetic timelines, and `deeptam simulate` end to end
// on a rendered sequence (memory fit, JSON keys).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "host/perf_model/perf_model.h"
#include "support/model_fixtures.h"

namespace deeptam {
namespace perf {
namespace {

const Board& a76() {
  const Board* b = find_board("cortex-a76");
  EXPECT_NE(b, nullptr);
  return *b;
}

TEST(PerfModel, BoardsAndPaths) {
  ASSERT_NE(find_board("cortex-a76"), nullptr);
  ASSERT_NE(find_board("cortex-a72"), nullptr);
  ASSERT_NE(find_board("cortex-a55"), nullptr);
  EXPECT_EQ(find_board("cortex-a53"), nullptr);
  EXPECT_EQ(find_board("cortex-a76")->loops.isa, Isa::kNeonDot);
  EXPECT_EQ(find_board("cortex-a55")->loops.isa, Isa::kNeonDot);
  EXPECT_EQ(find_board("cortex-a72")->loops.isa, Isa::kNeon);  // no dot product on A72
  EXPECT_DOUBLE_EQ(find_board("cortex-a76")->ghz, 2.4);
}

// The conv of the two tests below: 3x3 s1, 8x8x3 -> 8x8x4, 188 weight bytes.
LayerShape small_conv() {
  LayerShape l;
  l.op = OpType::kConv2d;
  l.h = l.w = l.ho = l.wo = 8;
  l.cin = 3;
  l.cout = 4;
  l.kh = l.kw = 3;
  l.weight_bytes = 188;
  return l;
}

// conv 3x3 s1, 8x8x3 -> 8x8x4 on cortex-a76 (neon_dot, tile 4 px x 16 oc, a block computes only
// its live 4-channel groups), by hand: pixel tiles = 8 rows x ceil(8/4) = 16, one block of 1
// group; K = 3*3 = 9 -> Kp = 12: 0 main + 3 tail iterations per kernel row; per tile 3 rows x 3
// x 4.05 + 4 px x 7.78 = 67.57 cycles; row copies 8 rows x 3 x (7 + 3) x 3 bytes / 16 = 45
// cycles. 16 x 67.57 + 45 = 1126.12 cycles at 2.4 GHz. Bytes: 192 in + 256 out + 188 weights =
// 636 B at 8 GB/s = 7.95e-5 ms.
TEST(PerfModel, ConvMatchesHandComputation) {
  const LayerShape l = small_conv();
  const OpProjection p = project_layer(l, a76());
  EXPECT_EQ(p.macs, 8 * 8 * 9 * 3 * 4);
  EXPECT_EQ(p.tile_macs, 16 * 4 * 4 * 3 * 12);
  EXPECT_NEAR(p.compute_ms, 1126.12 / 2.4e6, 1e-12);
  EXPECT_NEAR(p.memory_ms, 636.0 / 8e6, 1e-12);
  EXPECT_DOUBLE_EQ(p.ms, p.compute_ms);
  // 20 channels: a full block (3 x 3 x 10.0 + 4 x 22.0 = 178 per tile) and one of 1 group
  // (67.57): 16 x 245.57 + 45 = 3974.12 cycles.
  LayerShape l20 = l;
  l20.cout = 20;
  const OpProjection p20 = project_layer(l20, a76());
  EXPECT_EQ(p20.tile_macs, 16 * 4 * (16 + 4) * 3 * 12);
  EXPECT_NEAR(p20.compute_ms, 3974.12 / 2.4e6, 1e-12);
  // The plain NEON path (A72: tile 8 px x 8 oc) computes whole blocks: 20 -> 24 channels.
  const OpProjection p72 = project_layer(l20, *find_board("cortex-a72"));
  EXPECT_EQ(p72.tile_macs, 8 * 8 * 24 * 3 * 12);  // 8 pixel tiles of 8 px
}

// The pool: the same conv at 3 threads splits its 8 output rows 2/3/3, so the slowest worker
// has 3 of 8 rows of the compute (the row copies scale the same way), DRAM is shared (3 x 8
// GB/s capped at the board's total), and one barrier is added; an untiled op stays the same.
TEST(PerfModel, ThreadsSplitRowsAndShareBandwidth) {
  const LayerShape l = small_conv();
  Board b = a76();
  ASSERT_EQ(b.threads, 1);
  EXPECT_EQ(b.cores, 4);
  b.threads = 3;
  const OpProjection p = project_layer(l, b);
  EXPECT_NEAR(p.compute_ms, 1126.12 / 2.4e6 * 3.0 / 8.0, 1e-12);
  EXPECT_NEAR(p.memory_ms, 636.0 / (std::min(3 * 8.0, b.dram_total_gbs) * 1e6), 1e-12);
  EXPECT_NEAR(p.ms, p.compute_ms + b.barrier_us * 1e-3, 1e-12);
  LayerShape add;
  add.op = OpType::kAdd;
  add.h = add.w = add.ho = add.wo = 8;
  add.cin = add.cout = 4;
  add.inputs = 2;
  const OpProjection a1 = project_layer(add, a76()), a3 = project_layer(add, b);
  EXPECT_DOUBLE_EQ(a1.compute_ms, a3.compute_ms);
  EXPECT_DOUBLE_EQ(a1.ms, a3.ms);
  // Cost volume of 10 rows at 4 threads: bands of 3 rows, each sampling 2 more rows.
  b.threads = 4;
  const double row = 8.0 * 10 * 2;  // labels x width x frames
  EXPECT_NEAR(cost_volume_ms(b, 8, 10, 10, 2),
              row *
                  (3 * (b.cost_volume_row_cycles + b.cost_volume_rest_cycles) +
                   2 * b.cost_volume_row_cycles) /
                  2.4e6,
              1e-12);
  EXPECT_LT(cost_volume_ms(b, 8, 10, 10, 2), cost_volume_ms(a76(), 8, 10, 10, 2));
}

// tconv 4x4 s2, 4x4x8 -> 8x8x4: 4 phases of 4x4 pixels with 2x2 taps, K = 2*8 = 16 = one main
// iteration per tap row, one block of 1 group; per phase 4 tiles x (2 x 8.07 + 4 x 7.78) =
// 189.04 cycles plus copies 4 x 2 x (4 + 2) x 8 / 16 = 24; 4 x 213.04 = 852.16 cycles.
TEST(PerfModel, TransposedConvMatchesHandComputation) {
  LayerShape l;
  l.op = OpType::kTConv2d;
  l.h = l.w = 4;
  l.cin = 8;
  l.ho = l.wo = 8;
  l.cout = 4;
  l.kh = l.kw = 4;
  l.sh = l.sw = 2;
  const OpProjection p = project_layer(l, a76());
  EXPECT_NEAR(p.compute_ms, 852.16 / 2.4e6, 1e-12);
}

// fc 512 -> 10: ceil(10/4) x ceil(512/16) = 96 iterations x 4.06 = 389.76 cycles (1.624e-4 ms),
// but 5320 weight bytes + 512 + 10 at 8 GB/s = 7.3025e-4 ms: memory bound.
TEST(PerfModel, FullyConnectedIsMemoryBound) {
  LayerShape l;
  l.op = OpType::kFullyConnected;
  l.h = l.w = 1;
  l.cin = 512;
  l.ho = l.wo = 1;
  l.cout = 10;
  l.weight_bytes = 5120 + 200;
  const OpProjection p = project_layer(l, a76());
  EXPECT_NEAR(p.compute_ms, 389.76 / 2.4e6, 1e-12);
  EXPECT_NEAR(p.ms, 5842.0 / 8e6, 1e-12);
}

// The same conv read from a real int8 model (tests/support tiny conv: conv0y 3x3 8x8x3 -> 4).
TEST(PerfModel, ModelShapesAndTotal) {
  test::AlignedBlob storage;
  ModelView m;
  ASSERT_EQ(test::parse_bytes(test::make_tiny_conv_model_s8(), &storage, &m), Status::kOk);
  NetProjection n;
  std::string error;
  ASSERT_EQ(project_model("tiny", m, false, a76(), &n, &error), Status::kOk) << error;
  const OpProjection* conv = nullptr;
  double sum = 0;
  for (const OpProjection& op : n.ops) {
    sum += op.ms;
    if (op.shape.name == "conv0y") conv = &op;
  }
  ASSERT_NE(conv, nullptr);
  EXPECT_EQ(conv->shape.cin, 3);
  EXPECT_EQ(conv->shape.cout, 4);
  EXPECT_EQ(conv->shape.kh, 3);
  EXPECT_EQ(conv->shape.kw, 3);
  EXPECT_NEAR(conv->compute_ms, 1126.12 / 2.4e6, 1e-12);
  EXPECT_NEAR(n.ms, sum, 1e-12);
  EXPECT_GT(n.ms, conv->ms);  // the other ops cost something
}

TEST(PerfModel, KeyframeAndCostVolume) {
  // 34 MAC-eq per label-pixel-frame; the A76 profile prices a label-pixel-frame at the NEON
  // row's llvm-mca cycles plus the scalar rest.
  EXPECT_EQ(cost_volume_mac_eq(32, 320, 240, 10), int64_t{34} * 32 * 320 * 240 * 10);
  EXPECT_NEAR(
      cost_volume_ms(a76(), 8, 10, 10, 2),
      8.0 * 100 * 2 * (a76().cost_volume_row_cycles + a76().cost_volume_rest_cycles) / 2.4e6,
      1e-12);
  EXPECT_LT(a76().cost_volume_row_cycles + a76().cost_volume_rest_cycles, 34.0 * 3.0);
  NetProjection fb, nb, rf;
  fb.ms = 10;
  nb.ms = 4;
  rf.ms = 6;
  const KeyframeProjection k = project_keyframe(fb, nb, rf, a76(), 3, 7, 8, 10, 10, 2);
  EXPECT_NEAR(k.ms, 10 + 3 * (4 + 6) + 7 * cost_volume_ms(a76(), 8, 10, 10, 2), 1e-9);
}

// A coarse model runs only its first levels, each pass; the inputs are counted per pass.
TEST(PerfModel, TrackingRunsOnlyTheModelsLevels) {
  NetProjection levels[3];
  levels[0].ms = 1;
  levels[1].ms = 10;
  levels[2].ms = 100;
  const double in = tracking_input_ms(a76(), 320, 240);
  EXPECT_NEAR(project_tracking(levels, a76(), 320, 240, 1).ms, 111 + in, 1e-9);
  EXPECT_NEAR(project_tracking(levels, a76(), 320, 240, 3, 1).ms,
              3 * (1 + tracking_input_ms(a76(), 320, 240, 1)), 1e-9);
  EXPECT_NEAR(project_tracking(levels, a76(), 320, 240, 2, 2).ms,
              2 * (11 + tracking_input_ms(a76(), 320, 240, 2)), 1e-9);
  // The inputs of the levels run only: 80x60 + 160x120 pixels at the board's cycles per pixel.
  EXPECT_NEAR(tracking_input_ms(a76(), 320, 240, 2),
              (80.0 * 60 + 160.0 * 120) * a76().tracking_input_cycles / 2.4e6, 1e-9);
}

// The pool splits a level's renderings, decimation and packing by rows over its workers; 0.04
// (the key decimations) stays serial; a pool run and two barriers per level.
TEST(PerfModel, TrackingInputsSplitOverThePool) {
  EXPECT_DOUBLE_EQ(tracking_input_share(1), 1.0);
  EXPECT_DOUBLE_EQ(tracking_input_share(2), 0.04 + 0.96 / 2);  // rows split over the workers
  EXPECT_DOUBLE_EQ(tracking_input_share(4), 0.04 + 0.96 / 4);
  EXPECT_LT(tracking_input_share(8), tracking_input_share(4));
  Board b = a76();
  b.threads = 4;
  EXPECT_NEAR(tracking_input_ms(b, 320, 240),
              tracking_input_ms(a76(), 320, 240) * (0.04 + 0.96 / 4) + 9 * b.barrier_us * 1e-3,
              1e-9);
}

// What-if speed-ups divide the compute of their kernel class only; partitions of the pool.
TEST(PerfModel, KernelClassesSpeedupsAndPartitions) {
  LayerShape l = small_conv();  // 3 -> 4 channels
  EXPECT_EQ(kernel_class(l), "conv_cout_le4");
  l.cout = 16;
  EXPECT_EQ(kernel_class(l), "conv_cin_le4");
  l.cin = 8;
  EXPECT_EQ(kernel_class(l), "conv");
  l = small_conv();
  for (const std::string& c : {"conv_cout_le4", "conv", "tracking_input", "cost_volume", "add"}) {
    EXPECT_NE(std::find(kernel_classes().begin(), kernel_classes().end(), c),
              kernel_classes().end())
        << c;
  }
  Board b = a76();
  b.speedups = {{"conv_cout_le4", 2.0}, {"tracking_input", 4.0}};
  EXPECT_DOUBLE_EQ(speedup_of(b, "conv"), 1.0);
  EXPECT_NEAR(project_layer(l, b).compute_ms, project_layer(l, a76()).compute_ms / 2, 1e-15);
  l.cin = 8;
  l.cout = 16;
  EXPECT_DOUBLE_EQ(project_layer(l, b).compute_ms, project_layer(l, a76()).compute_ms);
  EXPECT_NEAR(tracking_input_ms(b, 320, 240), tracking_input_ms(a76(), 320, 240) / 4, 1e-12);
  EXPECT_NEAR(cost_volume_ms(b, 8, 10, 10, 2), cost_volume_ms(a76(), 8, 10, 10, 2), 1e-15);
  // One of four cores: one worker, a quarter of the shared bandwidth but never below one
  // core's; three of four: three workers and three quarters.
  const Board one = partition(a76(), 1, 4), three = partition(a76(), 3, 4);
  EXPECT_EQ(one.threads, 1);
  EXPECT_DOUBLE_EQ(one.dram_total_gbs, std::max(a76().dram_gbs, a76().dram_total_gbs / 4));
  EXPECT_EQ(three.threads, 3);
  EXPECT_DOUBLE_EQ(three.dram_total_gbs, a76().dram_total_gbs * 3 / 4);
  EXPECT_EQ(partition(a76(), 4, 4).dram_total_gbs, a76().dram_total_gbs);
}

// 50 ms per frame at 30 Hz: frame 0 busy until 50 ms, frame 1 (33.3 ms) dropped, frame 2
// (66.7 ms) taken, ... every other frame is dropped.
TEST(RealTimeReplay, FiftyMsAtThirtyHzDropsEveryOtherFrame) {
  RealTimeReplay r(30.0);
  std::vector<bool> taken;
  for (int n = 0; n < 10; ++n) {
    const bool t = r.arrives(n);
    taken.push_back(t);
    if (t) r.processed(50.0);
  }
  for (int n = 0; n < 10; ++n) EXPECT_EQ(taken[static_cast<size_t>(n)], n % 2 == 0) << n;
  EXPECT_EQ(r.dropped(), 5);
  EXPECT_EQ(r.processed_frames(), 5);
  EXPECT_NEAR(r.fps(), 15.0, 1e-9);
  EXPECT_NEAR(r.mean_latency_ms(), 50.0, 1e-12);
}

TEST(RealTimeReplay, FastFramesAndOneLongKeyframe) {
  RealTimeReplay r(30.0);
  for (int n = 0; n < 30; ++n) {
    ASSERT_TRUE(r.arrives(n)) << n;  // 20 ms < 33.3 ms: never busy at the next arrival
    r.processed(20.0);
  }
  EXPECT_EQ(r.dropped(), 0);
  // A 1000 ms mapping at frame 30 (t = 1000 ms): frames 31..59 arrive before 2000 ms.
  ASSERT_TRUE(r.arrives(30));
  r.processed(1000.0);
  for (int n = 31; n < 60; ++n) EXPECT_FALSE(r.arrives(n)) << n;
  EXPECT_TRUE(r.arrives(60));  // exactly at 2000 ms: the board is free again
  EXPECT_EQ(r.dropped(), 29);
  EXPECT_NEAR(r.max_latency_ms(), 1000.0, 1e-12);
}

// ---- deeptam simulate ---------------------------------------------------------------------

std::string deeptam_binary() {
  if (const char* env = std::getenv("DEEPTAM_BINARY")) return env;
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "";
  std::string self(buf, static_cast<size_t>(n));
  self = self.substr(0, self.rfind('/'));
  return self.substr(0, self.rfind('/')) + "/deeptam";
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A rendered 12-frame sequence (TUM layout with ground truth), made once.
const std::string& sequence_dir() {
  static std::string dir;
  if (dir.empty()) {
    char tmpl[] = "/tmp/deeptam_simulate_XXXXXX";
    const char* d = mkdtemp(tmpl);
    const std::string out = d ? d : "/tmp";
    const std::string cmd = deeptam_binary() + " render --scenes 1 --frames 12 --size 64x48 " +
                            "--seed 3 --threads 1 --quiet --out " + out + " > /dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) dir = out + "/scene_0000";
  }
  return dir;
}

// The simulate command's JSON (stdout) and messages (stderr); returns the exit status.
int simulate(const std::string& args, std::string* json, std::string* messages) {
  char tmpl[] = "/tmp/deeptam_simulate_out_XXXXXX";
  const char* d = mkdtemp(tmpl);
  const std::string out = d ? d : "/tmp";
  const std::string cmd = deeptam_binary() + " simulate --sequence " + sequence_dir() +
                          " --model random --model-width 0.125 --model-labels 8 --quiet --json " +
                          args + " > " + out + "/out.json 2> " + out + "/err.txt";
  const int rc = std::system(cmd.c_str());
  *json = read_text(out + "/out.json");
  *messages = read_text(out + "/err.txt");
  return rc;
}

bool valid_json(const std::string& text) {
  if (access("/usr/bin/python3", X_OK) != 0) return text.find('{') == 0;
  char tmpl[] = "/tmp/deeptam_simulate_json_XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) return false;
  close(fd);
  std::ofstream(tmpl) << text;
  const std::string cmd = std::string("/usr/bin/python3 -c 'import json,sys; json.load(open(\"") +
                          tmpl + "\"))' 2>/dev/null";
  const bool ok = std::system(cmd.c_str()) == 0;
  std::remove(tmpl);
  return ok;
}

long long json_int(const std::string& js, const std::string& key) {
  const size_t p = js.find("\"" + key + "\": ");
  if (p == std::string::npos) return -1;
  return std::atoll(js.c_str() + p + key.size() + 4);
}

TEST(Simulate, RunsOnASyntheticSequenceAndPrintsTheKeys) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  ASSERT_FALSE(sequence_dir().empty()) << "deeptam render failed";
  std::string js, msg;
  ASSERT_EQ(simulate("--board cortex-a76", &js, &msg), 0) << msg;
  EXPECT_TRUE(valid_json(js)) << js;
  for (const char* key :
       {"board", "fits_memory", "weights_bytes", "arena_bytes", "projected_tracking_fps",
        "projected_keyframe_ms", "dropped_frames", "frames"}) {
    EXPECT_NE(js.find(std::string("\"") + key + "\": "), std::string::npos) << key << "\n" << js;
  }
  EXPECT_NE(js.find("\"board\": \"cortex-a76\""), std::string::npos) << js;
  EXPECT_NE(js.find("\"fits_memory\": true"), std::string::npos) << js;
  EXPECT_EQ(json_int(js, "cores"), 4) << "--cores defaults to the board's cores\n" << js;
  EXPECT_EQ(json_int(js, "frames"), 12) << js;
  EXPECT_EQ(json_int(js, "processed_frames") + json_int(js, "dropped_frames"), 12) << js;
  EXPECT_GT(json_int(js, "weights_bytes"), 0) << js;
  EXPECT_GT(json_int(js, "arena_bytes"), 0) << js;
}

TEST(Simulate, TooLittleMemoryIsReported) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  ASSERT_FALSE(sequence_dir().empty()) << "deeptam render failed";
  std::string js, msg;
  EXPECT_NE(simulate("--board cortex-a55 --mem 1", &js, &msg), 0);
  EXPECT_TRUE(valid_json(js)) << js;
  EXPECT_NE(js.find("\"fits_memory\": false"), std::string::npos) << js;
  EXPECT_NE(msg.find("DOES NOT FIT"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--mem allows 1 MiB"), std::string::npos) << msg;
}

TEST(Simulate, UnknownBoardIsAClearError) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  const std::string cmd = bin + " simulate --board cortex-a53 --sequence /nonexistent 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  EXPECT_NE(pclose(p), 0);
  EXPECT_NE(out.find("unknown board 'cortex-a53' (cortex-a76, cortex-a72, cortex-a55)"),
            std::string::npos)
      << out;
}

// ---- deeptam run: the output folder -----------------------------------------------------

// --out may be a path whose parents do not exist yet (mkdir -p); one that cannot be created is
// an error naming the folder (checked before the first frame, cli/cli_util.h).
// Without --model, simulate runs the shipped model with deeptam run's system: at a camera rate
// that drops nothing, its trajectory is deeptam run's byte for byte. The pool: 4 cores are
// split into tracking and mapping cores, --tracking-cores must leave one for mapping.
TEST(Simulate, ShippedModelByDefaultAndTheTrajectoryOfDeeptamRun) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  const std::string edge = std::string(DEEPTAM_SOURCE_DIR) + "/models/deeptam-edge/int8";
  if (access((edge + "/tracking1.dtq").c_str(), R_OK) != 0) GTEST_SKIP() << "no " << edge;
  ASSERT_FALSE(sequence_dir().empty()) << "deeptam render failed";
  char tmpl[] = "/tmp/deeptam_simulate_run_XXXXXX";
  const char* d = mkdtemp(tmpl);
  ASSERT_NE(d, nullptr);
  const std::string dir = d;
  const std::string env = "DEEPTAM_MODELS_DIR=" + std::string(DEEPTAM_SOURCE_DIR) + "/models ";
  ASSERT_EQ(std::system((env + bin + " run --sequence " + sequence_dir() + " --threads 1 --quiet" +
                         " --out " + dir + "/run > /dev/null 2>&1")
                            .c_str()),
            0);
  const std::string sim = env + bin + " simulate --board cortex-a76 --cores 4 --camera-hz 1" +
                          " --threads 2 --quiet --json --sequence " + sequence_dir();
  ASSERT_EQ(std::system((sim + " --trajectory " + dir + "/sim.txt > " + dir + "/sim.json 2> " +
                         dir + "/err.txt")
                            .c_str()),
            0)
      << read_text(dir + "/err.txt");
  const std::string js = read_text(dir + "/sim.json");
  EXPECT_NE(js.find("deeptam-edge/int8\""), std::string::npos) << js;
  EXPECT_EQ(json_int(js, "dropped_frames"), 0) << js;
  EXPECT_EQ(json_int(js, "tracking_cores") + json_int(js, "mapping_cores"), 4) << js;
  EXPECT_GE(json_int(js, "mapping_cores"), 1) << js;
  const std::string run_traj = read_text(dir + "/run/trajectory.txt");
  EXPECT_FALSE(run_traj.empty());
  EXPECT_EQ(read_text(dir + "/sim.txt"), run_traj);
  EXPECT_NE(std::system((sim + " --tracking-cores 4 > /dev/null 2>&1").c_str()), 0);
  EXPECT_NE(std::system((sim + " --cores 5 > /dev/null 2>&1").c_str()), 0);
}

TEST(RunCommand, OutputFolderAndKeyframeOptions) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  ASSERT_FALSE(sequence_dir().empty()) << "deeptam render failed";
  char tmpl[] = "/tmp/deeptam_run_out_XXXXXX";
  const char* d = mkdtemp(tmpl);
  ASSERT_NE(d, nullptr);
  const std::string nested = std::string(d) + "/a/b/c";
  const std::string run = bin + " run --sequence " + sequence_dir() +
                          " --random-width 0.125 --tracking-only --quiet --out ";
  ASSERT_EQ(std::system((run + nested + " > /dev/null 2>&1").c_str()), 0);
  EXPECT_FALSE(read_text(nested + "/trajectory.txt").empty());

  // The keyframe rules are options (recorded in summary.json); a non-positive one is refused.
  const std::string kf = std::string(d) + "/kf";
  ASSERT_EQ(
      std::system(
          (run + kf + " --keyframe-distance 0.05 --keyframe-angle 2.5 > /dev/null 2>&1").c_str()),
      0);
  const std::string summary = read_text(kf + "/summary.json");
  EXPECT_NE(summary.find("\"keyframe_distance_m\": 0.05"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"keyframe_angle_deg\": 2.5"), std::string::npos) << summary;
  EXPECT_NE(std::system((run + kf + " --keyframe-distance 0 > /dev/null 2>&1").c_str()), 0);

  // A regular file where a parent folder should be.
  const std::string blocker = std::string(d) + "/file";
  std::ofstream(blocker) << "x";
  const std::string bad = blocker + "/out";
  const std::string err = std::string(d) + "/err.txt";
  EXPECT_NE(std::system((run + bad + " > /dev/null 2> " + err).c_str()), 0);
  const std::string msg = read_text(err);
  EXPECT_NE(msg.find("deeptam run: cannot create output folder " + bad), std::string::npos) << msg;
}

// ---- deeptam bench --project --project-model ---------------------------------------------

// `deeptam bench --project cortex-a76 ARGS --json`: stdout and stderr together; the exit status.
int bench_project(const std::string& args, std::string* out) {
  char tmpl[] = "/tmp/deeptam_project_XXXXXX";
  const char* d = mkdtemp(tmpl);
  const std::string file = std::string(d ? d : "/tmp") + "/out.txt";
  const int rc = std::system(
      (deeptam_binary() + " bench --project cortex-a76 --json " + args + " > " + file + " 2>&1")
          .c_str());
  *out = read_text(file);
  return rc;
}

TEST(BenchProject, TakesWidthAndLabelsFromTheModel) {
  if (access(deeptam_binary().c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built";
  const std::string full = std::string(DEEPTAM_SOURCE_DIR) + "/models/deeptam-full/int8";
  const std::string edge = std::string(DEEPTAM_SOURCE_DIR) + "/models/deeptam-edge/int8";
  if (access((full + "/tracking1.dtq").c_str(), R_OK) != 0) GTEST_SKIP() << "no " << full;
  std::string js_full, js_edge, msg;
  ASSERT_EQ(bench_project("--project-model " + full, &js_full), 0) << js_full;
  ASSERT_EQ(bench_project("--project-model " + edge, &js_edge), 0) << js_edge;
  EXPECT_NE(js_full.find("\"width\": 1, \"labels\": 32"), std::string::npos) << js_full;
  EXPECT_NE(js_edge.find("\"width\": 0.5, \"labels\": 32"), std::string::npos) << js_edge;
  // width 1.0 has four times the MACs of width 0.5 in the hidden layers
  EXPECT_GT(json_int(js_full, "macs"), 3 * json_int(js_edge, "macs"));
  // an explicit value that contradicts the model is an error, not an override
  EXPECT_NE(bench_project("--project-model " + full + " --project-width 0.5", &msg), 0);
  EXPECT_NE(msg.find("--project-width 0.5 contradicts tracking1.dtq's width = 1"),
            std::string::npos)
      << msg;
  EXPECT_NE(bench_project("--project-model " + edge + " --project-labels 8", &msg), 0);
  EXPECT_NE(msg.find("--project-labels 8 contradicts mapping_fb.dtq's labels = 32"),
            std::string::npos)
      << msg;
  // agreeing explicit values are accepted
  EXPECT_EQ(bench_project("--project-model " + full + " --project-width 1", &msg), 0) << msg;
}

}  // namespace
}  // namespace perf
}  // namespace deeptam
