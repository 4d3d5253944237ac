// Bad-input catalogue: model files (.dtq), the tracker's model validation, arena sizes and the
// .npz weight reader. Every case asserts the exact status and message (tests/errors/catalogue.h).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "deeptam/dispatch.h"
#include "deeptam/engine.h"
#include "deeptam/error.h"
#include "deeptam/model.h"
#include "deeptam/tracking/tracker.h"
#include "lib/core/dtq_format.h"
#include "quant/npz_reader.h"
#include "tests/errors/catalogue.h"
#include "tests/support/model_fixtures.h"

namespace deeptam {
namespace {

using test::expect_error;

// Parses `bytes` and returns the error message (empty on success) and status.
Status parse(const std::vector<uint8_t>& bytes, std::string* message) {
  test::AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  const Status s = test::parse_bytes(bytes, &blob, &m, &err);
  *message = err.message();
  return s;
}

TEST(ModelFileErrors, EmptyFile) {
  std::string msg;
  const Status s = parse({}, &msg);
  expect_error("empty .dtq file (0 bytes)", Status::kModelCorrupt, s, msg,
               "file too small: 0 bytes (the header alone is 64)");
}

TEST(ModelFileErrors, NotADtqFile) {
  std::vector<uint8_t> b = test::make_minimal_model();
  std::memcpy(b.data(), "PK\x03\x04", 4);  // e.g. an .npz passed as a model
  std::string msg;
  const Status s = parse(b, &msg);
  expect_error("not a .dtq file (zip signature)", Status::kModelCorrupt, s, msg,
               "header: bad magic (not a .dtq file)");
}

TEST(ModelFileErrors, TruncatedFile) {
  std::vector<uint8_t> b = test::make_minimal_model();
  const size_t full = b.size();
  b.resize(full / 2);
  std::string msg;
  const Status s = parse(b, &msg);
  expect_error("truncated .dtq file (first half of a valid model)", Status::kModelCorrupt, s, msg,
               "header: file_bytes " + std::to_string(full) + " does not match the blob size " +
                   std::to_string(full / 2));
}

TEST(ModelFileErrors, OversizedFile) {
  std::vector<uint8_t> b = test::make_minimal_model();
  const size_t full = b.size();
  b.resize(full + 4096, 0xAB);  // garbage appended (e.g. a concatenated download)
  std::string msg;
  const Status s = parse(b, &msg);
  expect_error(".dtq file with 4096 bytes appended", Status::kModelCorrupt, s, msg,
               "header: file_bytes " + std::to_string(full) + " does not match the blob size " +
                   std::to_string(full + 4096));
}

TEST(ModelFileErrors, OversizedFileWithConsistentHeader) {
  std::vector<uint8_t> b = test::make_minimal_model();
  b.resize(b.size() + 64, 0xAB);
  const uint64_t bytes = b.size();
  std::memcpy(b.data() + offsetof(dtq::FileHeader, file_bytes), &bytes, sizeof bytes);
  test::fix_crcs(&b);  // header claims the larger size, CRCs consistent
  std::string msg;
  const Status s = parse(b, &msg);
  EXPECT_EQ(msg.find("trailing bytes after section"), 0u) << msg;
  const std::string section = msg.substr(std::strlen("trailing bytes after section "));
  expect_error(".dtq file with non-zero bytes after the last section (header and CRCs consistent)",
               Status::kModelCorrupt, s, msg, "trailing bytes after section " + section);
}

TEST(ModelFileErrors, CorruptPayloadByte) {
  std::vector<uint8_t> b = test::make_tiny_conv_model_s8();
  dtq::FileHeader h;
  std::memcpy(&h, b.data(), sizeof h);
  dtq::SectionEntry tensors{};
  for (uint32_t i = 0; i < h.section_count; ++i) {
    dtq::SectionEntry e;
    std::memcpy(&e, b.data() + sizeof h + i * sizeof e, sizeof e);
    if (e.kind == static_cast<uint32_t>(dtq::SectionKind::kTensors)) tensors = e;
  }
  ASSERT_GT(tensors.bytes, 8u);
  b[tensors.offset + 3] ^= 0x40;  // one flipped bit in the tensor table
  const uint32_t computed = dtq::crc32(b.data() + tensors.offset, tensors.bytes);
  char want[128];
  std::snprintf(want, sizeof want, "section TENSORS: CRC mismatch (stored 0x%08x, computed 0x%08x)",
                tensors.crc32, computed);
  std::string msg;
  const Status s = parse(b, &msg);
  expect_error("one flipped bit in a section (the tensor table)", Status::kModelCorrupt, s, msg,
               want);
}

TEST(ModelFileErrors, NewerMajorVersion) {
  std::vector<uint8_t> b = test::make_minimal_model();
  dtq::FileHeader h;
  std::memcpy(&h, b.data(), sizeof h);
  h.version_major = static_cast<decltype(h.version_major)>(h.version_major + 1);
  std::memcpy(b.data(), &h, sizeof h);
  std::string msg;
  const Status s = parse(b, &msg);
  expect_error(".dtq file of a newer major version", Status::kModelVersion, s, msg,
               "version " + std::to_string(dtq::kVersionMajor + 1) + "." +
                   std::to_string(h.version_minor) +
                   " not supported (this reader: " + std::to_string(dtq::kVersionMajor) + ".x)");
}

// ---- wrong architecture for the tracker --------------------------------------------------------

std::vector<uint8_t> with_meta(const std::vector<std::pair<std::string, std::string>>& meta) {
  test::AlignedBlob blob;
  ModelView m;
  EXPECT_EQ(test::parse_bytes(test::make_minimal_model(), &blob, &m), Status::kOk);
  quant::DtqWriter w = test::writer_from_model(m);
  for (const auto& kv : meta) w.set_meta(kv.first, kv.second);
  std::vector<uint8_t> out;
  EXPECT_EQ(w.serialize(&out), Status::kOk);
  return out;
}

Status validate(const std::vector<uint8_t>& bytes, int32_t level, std::string* message) {
  test::AlignedBlob blob;
  ModelView m;
  EXPECT_EQ(test::parse_bytes(bytes, &blob, &m), Status::kOk);
  ErrorInfo err;
  const Status s = tracking::validate_tracking_model(m, level, 320, 240, &err);
  *message = err.message();
  return s;
}

TEST(TrackerModelErrors, NotATrackingNetwork) {
  std::string msg;
  const Status s =
      validate(with_meta({{"role", "mapping"}, {"arch", "mapping_fixed_band"}}), 1, &msg);
  expect_error("a mapping network given to the tracker", Status::kInvalidArgument, s, msg,
               "tracker: model for level 1 has role 'mapping' (arch 'mapping_fixed_band'), "
               "expected a 'tracking' network");
}

TEST(TrackerModelErrors, ModelWithoutMetadata) {
  std::string msg;
  const Status s = validate(test::make_minimal_model(), 1, &msg);
  expect_error("a model without role/arch metadata given to the tracker", Status::kInvalidArgument,
               s, msg,
               "tracker: model for level 1 has role '(none)' (arch '(none)'), expected a "
               "'tracking' network");
}

TEST(TrackerModelErrors, WrongLevelOrder) {
  std::string msg;
  const Status s = validate(with_meta({{"role", "tracking"}, {"arch", "tracking2"}}), 1, &msg);
  expect_error("the level-2 tracking network in the level-1 slot", Status::kInvalidArgument, s, msg,
               "tracker: model for level 1 is arch 'tracking2', expected 'tracking1' (models[0] "
               "must be the level-1 network)");
}

TEST(TrackerModelErrors, WrongResolution) {
  std::string msg;
  const Status s = validate(
      with_meta(
          {{"role", "tracking"}, {"arch", "tracking3"}, {"level", "3"}, {"resolution", "640x480"}}),
      3, &msg);
  expect_error("a tracking network exported for another resolution", Status::kInvalidArgument, s,
               msg,
               "tracker: level-3 model has resolution '640x480', expected '320x240' for 320x240 "
               "frames");
}

TEST(TrackerModelErrors, WrongGraphInputs) {
  std::string msg;
  const Status s = validate(
      with_meta(
          {{"role", "tracking"}, {"arch", "tracking1"}, {"level", "1"}, {"resolution", "80x60"}}),
      1, &msg);
  expect_error("a tracking-labelled model with the wrong graph inputs", Status::kInvalidArgument, s,
               msg,
               "tracker: level-1 model has 1 graph inputs, expected 2 (flow_input, depth_input)");
}

TEST(TrackerModelErrors, TrackerInitRejectsWrongModel) {
  test::AlignedBlob blobs[3];
  ModelView models[3];
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(test::parse_bytes(test::make_minimal_model(), &blobs[i], &models[i]), Status::kOk);
  }
  alignas(64) static uint8_t arena[64];
  tracking::Tracker tracker;
  const Status s = tracker.init(models, default_kernels(), ByteSpan{arena, sizeof arena});
  expect_error("Tracker::init with three non-tracking models", Status::kInvalidArgument, s,
               tracker.last_error().message(),
               "tracker: model for level 1 has role '(none)' (arch '(none)'), expected a "
               "'tracking' network");
  EXPECT_FALSE(tracker.ready());
}

// ---- arena too small ---------------------------------------------------------------------------

TEST(ArenaErrors, EngineArenaOneByteShort) {
  test::AlignedBlob blob;
  ModelView m;
  ASSERT_EQ(test::parse_bytes(test::make_tiny_conv_model_s8(), &blob, &m), Status::kOk);
  // The reference kernels, so that the byte counts in docs/errors.md do not depend on the CPU
  // (each SIMD path packs its own weight layout into the arena).
  EngineOptions opts;
  opts.allowed = IsaSet::of(Isa::kReference);
  ArenaRequirements req;
  ASSERT_EQ(required_arena_bytes(m, default_kernels(), host_isa(), opts, &req), Status::kOk);
  void* arena = nullptr;
  ASSERT_EQ(posix_memalign(&arena, 64, req.total_bytes), 0);
  Engine engine;
  const Status s = engine.init(m, default_kernels(), ByteSpan{arena, req.total_bytes - 1}, opts);
  expect_error("Engine::init with an arena one byte smaller than required_arena_bytes()",
               Status::kArenaTooSmall, s, engine.last_error().message(),
               "arena has " + std::to_string(req.total_bytes - 1) + " bytes, the model needs " +
                   std::to_string(req.total_bytes) + " (1 more)");
  std::free(arena);
}

class NullEstimator : public tracking::MotionEstimator {
 public:
  Status estimate(const tracking::LevelInputs&, float* h) override {
    std::memset(h, 0, sizeof(float) * 6 * tracking::kNumHypotheses);
    return Status::kOk;
  }
};

TEST(ArenaErrors, TrackerArenaTooSmall) {
  size_t bytes = 0;
  ASSERT_EQ(tracking::Tracker::required_arena_bytes(tracking::TrackerOptions{}, &bytes),
            Status::kOk);
  void* arena = nullptr;
  ASSERT_EQ(posix_memalign(&arena, 64, bytes), 0);
  NullEstimator est;
  tracking::Tracker tracker;
  const Status s = tracker.init(&est, ByteSpan{arena, bytes - 64});
  expect_error("Tracker::init with an arena 64 bytes smaller than required_arena_bytes()",
               Status::kArenaTooSmall, s, tracker.last_error().message(),
               "tracker: arena has " + std::to_string(bytes - 64) + " bytes, needs " +
                   std::to_string(bytes) + " (64 missing)");
  std::free(arena);
}

// ---- .npz weights
// --------------------------------------------------------------------------------

std::string npz_seed() {
  return test::read_bytes(std::string(DEEPTAM_SOURCE_DIR) +
                          "/tests/fuzz/corpus/npz_fuzz/stored.npz");
}

Status parse_npz(const std::string& bytes, std::string* error) {
  quant::NpzFile npz;
  return quant::parse_npz(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &npz,
                          error);
}

TEST(WeightFileErrors, MissingNpz) {
  const std::string dir = test::make_temp_dir();
  quant::NpzFile npz;
  std::string error;
  const Status s = quant::read_npz(dir + "/weights.npz", &npz, &error);
  expect_error("missing .npz weights file", Status::kInvalidArgument, s, error,
               "cannot open '<dir>/weights.npz': No such file or directory", dir);
}

TEST(WeightFileErrors, TruncatedNpz) {
  std::string b = npz_seed();
  ASSERT_FALSE(b.empty());
  b.resize(b.size() / 2);
  std::string error;
  const Status s = parse_npz(b, &error);
  expect_error("truncated .npz (first half)", Status::kModelCorrupt, s, error,
               "not a zip archive: no end-of-central-directory record (truncated?)");
}

uint32_t load_le(const std::string& b, size_t at, int bytes) {
  uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i)
    v = (v << 8) | static_cast<uint8_t>(b[at + static_cast<size_t>(i)]);
  return v;
}

TEST(WeightFileErrors, NpzCrcMismatch) {
  std::string b = npz_seed();
  ASSERT_GT(b.size(), 200u);
  ASSERT_EQ(b.compare(0, 4, "PK\x03\x04"), 0);  // the first entry's local header
  const size_t size = load_le(b, 18, 4), name_len = load_le(b, 26, 2), extra = load_le(b, 28, 2);
  const std::string name = b.substr(30, name_len);
  const size_t data_at = 30 + name_len + extra;
  const uint32_t recorded = dtq::crc32(b.data() + data_at, size);
  b[data_at + size - 1] ^= 0x01;  // the last byte of the first array
  const uint32_t got = dtq::crc32(b.data() + data_at, size);
  char want[160];
  std::snprintf(want, sizeof want,
                "zip entry '%s': CRC-32 mismatch (recorded 0x%08x, data gives 0x%08x)",
                name.c_str(), recorded, got);
  std::string error;
  const Status s = parse_npz(b, &error);
  expect_error(".npz with one flipped bit in an array", Status::kModelCorrupt, s, error, want);
}

}  // namespace
}  // namespace deeptam
