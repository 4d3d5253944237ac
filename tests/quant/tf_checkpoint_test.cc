// TensorFlow V2 checkpoint reader: the four fixtures of shared/data/tf_checkpoints (entries
// compared with their *.TENSORS.txt listings, known values, data CRCs), corrupted copies of them,
// and synthetic bundles built here (dtypes, shards, malformed tables).
#include "quant/tf_checkpoint.h"
#include "support/tf_bundle_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace deeptam {
namespace quant {
namespace {

namespace fs = std::filesystem;
using namespace ::deeptam::test::tf_bundle;  // NOLINT: the bundle-building helpers

std::string data_dir() {
  const char* env = std::getenv("DEEPTAM_DATA_DIR");
  return env != nullptr && env[0] != '\0' ? env : DEEPTAM_DATA_DIR_DEFAULT;
}

std::string ckpt_dir() { return data_dir() + "/tf_checkpoints"; }

#define SKIP_WITHOUT_FIXTURES()                                         \
  do {                                                                  \
    if (!fs::is_directory(ckpt_dir())) {                                \
      GTEST_SKIP() << "no " << ckpt_dir() << " (set DEEPTAM_DATA_DIR)"; \
    }                                                                   \
  } while (0)

struct Fixture {
  const char* dir;     // under tf_checkpoints/
  const char* prefix;  // relative to dir
  size_t tensors;
  int64_t data_bytes;
};

const Fixture kHalfPlusTwo{"saved_model_half_plus_two_cpu/00000123", "variables/variables", 5, 20};
const Fixture kHalfPlusTwoTf2{"saved_model_half_plus_two_tf2_cpu/00000123", "variables/variables",
                              4, 631};
const Fixture kLenetMnist{"lenet_mnist_savedmodel_tensorspace", "variables/variables", 32, 533120};
const Fixture kTrafficSign{"lenet_traffic_sign_ckpt", "first_attempt", 26, 2368988};
const Fixture kAll[] = {kHalfPlusTwo, kHalfPlusTwoTf2, kLenetMnist, kTrafficSign};

std::string prefix_of(const Fixture& f) { return ckpt_dir() + "/" + f.dir + "/" + f.prefix; }

std::vector<uint8_t> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
}

void write_file(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// One line of a *.TENSORS.txt listing.
struct Listed {
  std::string dtype;
  std::vector<int64_t> shape;
  int32_t shard = 0;
  int64_t offset = 0, size = 0;
  uint32_t crc = 0;
};

std::map<std::string, Listed> read_listing(const std::string& path) {
  std::map<std::string, Listed> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string name, dtype, shape, rest;
    std::getline(ls, name, '\t');
    std::getline(ls, dtype, '\t');
    std::getline(ls, shape, '\t');
    std::getline(ls, rest);
    Listed l;
    l.dtype = dtype;
    std::string dims = shape.substr(1, shape.size() - 2);
    std::istringstream ds(dims);
    std::string d;
    while (std::getline(ds, d, ',')) l.shape.push_back(std::stoll(d));
    std::istringstream rs(rest);
    std::string kv;
    while (rs >> kv) {
      const auto eq = kv.find('=');
      const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
      if (k == "shard") l.shard = std::stoi(v);
      if (k == "offset") l.offset = std::stoll(v);
      if (k == "size") l.size = std::stoll(v);
      if (k == "masked_crc32c") l.crc = static_cast<uint32_t>(std::stoul(v, nullptr, 16));
    }
    out[name] = l;
  }
  return out;
}

// A scratch copy of a fixture checkpoint that a test may damage.
class TempCopy {
 public:
  explicit TempCopy(const Fixture& f) {
    static int counter = 0;
    dir_ = fs::temp_directory_path() /
           ("deeptam_tfckpt_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(dir_);
    const std::string src = prefix_of(f);
    prefix_ = (dir_ / "ckpt").string();
    fs::copy_file(src + ".index", index_path());
    fs::copy_file(src + ".data-00000-of-00001", data_path());
  }
  ~TempCopy() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  const std::string& prefix() const { return prefix_; }
  std::string index_path() const { return prefix_ + ".index"; }
  std::string data_path() const { return prefix_ + ".data-00000-of-00001"; }

 private:
  fs::path dir_;
  std::string prefix_;
};

uint32_t load32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
void store32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

// The first data block of a fixture index: (offset, size) from the index block's only entry.
// Fixture indexes have one data block at offset 0; its size is found from the index block.
struct BlockLoc {
  size_t offset, size;
};
BlockLoc first_data_block(const std::vector<uint8_t>& index) {
  // Footer: metaindex handle, index handle (varints). Index block entry 0: shared=0,
  // non_shared, value_len, key, value = handle(offset, size).
  auto varint = [](const uint8_t*& p) {
    uint64_t r = 0;
    for (int s = 0;; s += 7) {
      const uint8_t b = *p++;
      r |= static_cast<uint64_t>(b & 0x7f) << s;
      if ((b & 0x80) == 0) return r;
    }
  };
  const uint8_t* f = index.data() + index.size() - 48;
  varint(f);
  varint(f);
  const auto index_off = static_cast<size_t>(varint(f));
  const uint8_t* e = index.data() + index_off;
  varint(e);
  const auto non_shared = varint(e);
  varint(e);
  e += non_shared;
  const auto off = static_cast<size_t>(varint(e));
  const auto size = static_cast<size_t>(varint(e));
  return {off, size};
}

// Recomputes the masked CRC of the block at `b` after an edit (to reach the layer below CRC).
void fix_block_crc(std::vector<uint8_t>* index, const BlockLoc& b) {
  store32(index->data() + b.offset + b.size + 1,
          crc32c_mask(crc32c(index->data() + b.offset, b.size + 1)));
}

// ---------------------------------------------------------------- the fixtures

TEST(TfCheckpoint, EveryFixtureMatchesItsListing) {
  SKIP_WITHOUT_FIXTURES();
  for (const Fixture& f : kAll) {
    SCOPED_TRACE(f.dir);
    TfCheckpoint ck;
    std::string err;
    ASSERT_EQ(ck.open(prefix_of(f), &err), Status::kOk) << err;
    EXPECT_EQ(ck.header().num_shards, 1);
    EXPECT_EQ(ck.header().endianness, 0);
    EXPECT_EQ(ck.header().version_producer, 1);
    const auto listing = read_listing(prefix_of(f) + ".TENSORS.txt");
    ASSERT_EQ(listing.size(), f.tensors);
    ASSERT_EQ(ck.tensors().size(), f.tensors);
    int64_t total = 0;
    auto it = listing.begin();
    for (const TfTensorInfo& t : ck.tensors()) {
      SCOPED_TRACE(t.name);
      ASSERT_EQ(t.name, it->first);  // sorted key order, same as the listing's
      const Listed& l = it->second;
      EXPECT_EQ(tf_dtype_name(t.dtype), l.dtype);
      EXPECT_EQ(t.shape, l.shape);
      EXPECT_EQ(t.shard_id, l.shard);
      EXPECT_EQ(t.offset, l.offset);
      EXPECT_EQ(t.size, l.size);
      EXPECT_EQ(t.masked_crc32c, l.crc);
      EXPECT_FALSE(t.partitioned);
      total += t.size;
      ++it;
      // Every tensor is readable and its data CRC verifies.
      if (t.dtype == kTfFloat) {
        std::vector<float> v;
        std::vector<int64_t> shape;
        ASSERT_EQ(ck.read_float(t.name, &v, &shape, &err), Status::kOk) << err;
        EXPECT_EQ(static_cast<int64_t>(v.size()), t.num_elements());
        EXPECT_EQ(shape, t.shape);
      } else {
        std::vector<std::string> s;
        ASSERT_EQ(ck.read_strings(t.name, &s, &err), Status::kOk) << err;
      }
    }
    // The sizes add up exactly to the data file.
    EXPECT_EQ(total, f.data_bytes);
    EXPECT_EQ(static_cast<int64_t>(fs::file_size(ck.shard_path(0))), f.data_bytes);
  }
}

TEST(TfCheckpoint, HalfPlusTwoValues) {
  SKIP_WITHOUT_FIXTURES();
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(prefix_of(kHalfPlusTwo), &err), Status::kOk) << err;
  const std::pair<const char*, float> expected[] = {
      {"a", 0.5f}, {"a2", 0.5f}, {"b", 2.0f}, {"c", 3.0f}, {"c2", 3.0f}};
  for (const auto& [name, value] : expected) {
    std::vector<float> v;
    std::vector<int64_t> shape{99};
    ASSERT_EQ(ck.read_float(name, &v, &shape, &err), Status::kOk) << err;
    ASSERT_EQ(v.size(), 1u) << name;
    EXPECT_EQ(v[0], value) << name;
    EXPECT_TRUE(shape.empty()) << name;  // scalar
  }
  // y = a*x + b for x = [1, 2, 5] gives [2.5, 3.0, 4.5].
  std::vector<float> a, b;
  ASSERT_EQ(ck.read_float("a", &a, nullptr, &err), Status::kOk);
  ASSERT_EQ(ck.read_float("b", &b, nullptr, &err), Status::kOk);
  EXPECT_EQ(a[0] * 1.0f + b[0], 2.5f);
  EXPECT_EQ(a[0] * 2.0f + b[0], 3.0f);
  EXPECT_EQ(a[0] * 5.0f + b[0], 4.5f);
}

TEST(TfCheckpoint, HalfPlusTwoTf2ValuesAndStringTensor) {
  SKIP_WITHOUT_FIXTURES();
  TfCheckpoint ck;
  std::string err;
  // A trailing ".index" is accepted.
  ASSERT_EQ(ck.open(prefix_of(kHalfPlusTwoTf2) + ".index", &err), Status::kOk) << err;
  const std::pair<const char*, float> expected[] = {{"a/.ATTRIBUTES/VARIABLE_VALUE", 0.5f},
                                                    {"b/.ATTRIBUTES/VARIABLE_VALUE", 2.0f},
                                                    {"c/.ATTRIBUTES/VARIABLE_VALUE", 3.0f}};
  for (const auto& [name, value] : expected) {
    std::vector<float> v;
    ASSERT_EQ(ck.read_float(name, &v, nullptr, &err), Status::kOk) << err;
    ASSERT_EQ(v.size(), 1u);
    EXPECT_EQ(v[0], value) << name;
  }
  const TfTensorInfo* g = ck.find("_CHECKPOINTABLE_OBJECT_GRAPH");
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(g->dtype, kTfString);
  EXPECT_EQ(tf_dtype_size(g->dtype), 0u);
  std::vector<std::string> s;
  ASSERT_EQ(ck.read_strings("_CHECKPOINTABLE_OBJECT_GRAPH", &s, &err), Status::kOk) << err;
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].size(), 613u);  // varint 0xe5 0x04
  // The serialized TrackableObjectGraph names the variables' attributes.
  EXPECT_NE(s[0].find("VARIABLE_VALUE"), std::string::npos);
  // A float read of the string tensor is rejected, naming the dtype.
  std::vector<float> v;
  EXPECT_EQ(ck.read_float("_CHECKPOINTABLE_OBJECT_GRAPH", &v, nullptr, &err), Status::kUnsupported);
  EXPECT_NE(err.find("has dtype string"), std::string::npos) << err;
  EXPECT_NE(err.find("read_float needs float32"), std::string::npos) << err;
  std::vector<uint8_t> raw;
  EXPECT_EQ(ck.read_raw("_CHECKPOINTABLE_OBJECT_GRAPH", &raw, &err), Status::kUnsupported);
  EXPECT_NE(err.find("has dtype string, which has no fixed element size"), std::string::npos)
      << err;
}

// Reference values computed with numpy from the raw shard bytes at the listed offsets.
struct Spot {
  const char* name;
  float first;
  double sum;
};

void check_spots(const Fixture& f, const std::vector<Spot>& spots) {
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(prefix_of(f), &err), Status::kOk) << err;
  for (const Spot& s : spots) {
    std::vector<float> v;
    ASSERT_EQ(ck.read_float(s.name, &v, nullptr, &err), Status::kOk) << err;
    ASSERT_FALSE(v.empty());
    EXPECT_EQ(v[0], s.first) << s.name;
    double sum = 0.0;
    for (float x : v) sum += static_cast<double>(x);
    EXPECT_NEAR(sum, s.sum, 1e-9 * (1.0 + std::fabs(s.sum)) + 1e-12) << s.name;
  }
}

TEST(TfCheckpoint, TrafficSignValues) {
  SKIP_WITHOUT_FIXTURES();
  check_spots(kTrafficSign, {{"Variable", 0.08093979954719543f, -0.48963231977541},
                             {"Variable_2", -0.01164318434894085f, -886.5253827732226},
                             {"Variable_3", -0.1798705905675888f, -1172.3724643169626},
                             {"Variable_7", -0.11478632688522339f, -0.65733184479177},
                             {"beta2_power", 0.007724424358457327f, 0.007724424358457327}});
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(prefix_of(kTrafficSign), &err), Status::kOk);
  // The 640,000-byte tensor in one read.
  std::vector<float> v;
  std::vector<int64_t> shape;
  ASSERT_EQ(ck.read_float("Variable_2", &v, &shape, &err), Status::kOk) << err;
  EXPECT_EQ(v.size(), 160000u);
  EXPECT_EQ(shape, (std::vector<int64_t>{5, 5, 16, 400}));
}

TEST(TfCheckpoint, LenetMnistValues) {
  SKIP_WITHOUT_FIXTURES();
  check_spots(kLenetMnist, {{"Variable", -0.11072570830583572f, 6.64833746603108},
                            {"Variable_2", 0.05386032164096832f, 10.194550930391415},
                            {"Variable_3", -0.002079519908875227f, 0.09982324950397015},
                            {"Variable_7", -4.842978160013445e-05f, 0.3936506585632742}});
  // Adam's beta powers are 0.9^t and 0.999^t for the same step count t.
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(prefix_of(kLenetMnist), &err), Status::kOk);
  std::vector<float> b1, b2;
  ASSERT_EQ(ck.read_float("beta1_power", &b1, nullptr, &err), Status::kOk);
  ASSERT_EQ(ck.read_float("beta2_power", &b2, nullptr, &err), Status::kOk);
  const double t = std::log(static_cast<double>(b2[0])) / std::log(0.999);
  const double t_round = std::round(t);
  EXPECT_NEAR(t, t_round, 0.05);
  EXPECT_NEAR(std::log(static_cast<double>(b1[0])), t_round * std::log(0.9), 1e-3);
}

TEST(TfCheckpoint, UnknownTensorAndMissingIndex) {
  SKIP_WITHOUT_FIXTURES();
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(prefix_of(kHalfPlusTwo), &err), Status::kOk);
  std::vector<float> v;
  EXPECT_EQ(ck.read_float("nope", &v, nullptr, &err), Status::kInvalidArgument);
  EXPECT_NE(err.find("no tensor 'nope'"), std::string::npos) << err;
  EXPECT_EQ(ck.open(ckpt_dir() + "/does_not_exist", &err), Status::kInvalidArgument);
  EXPECT_NE(err.find("cannot read checkpoint index"), std::string::npos) << err;
  EXPECT_TRUE(ck.tensors().empty());
}

// ---------------------------------------------------------------- corrupted copies

Status open_err(const std::string& prefix, std::string* err) {
  TfCheckpoint ck;
  return ck.open(prefix, err);
}

TEST(TfCheckpointCorrupt, TruncatedIndex) {
  SKIP_WITHOUT_FIXTURES();
  for (const Fixture& f : kAll) {
    SCOPED_TRACE(f.dir);
    TempCopy tc(f);
    const std::vector<uint8_t> index = read_file(tc.index_path());
    std::string err;
    // Shorter than a footer.
    write_file(tc.index_path(), std::vector<uint8_t>(index.begin(), index.begin() + 40));
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find("shorter than the 48-byte table footer: truncated .index?"),
              std::string::npos)
        << err;
    // Footer cut: the magic is no longer at the end.
    write_file(tc.index_path(), std::vector<uint8_t>(index.begin(), index.end() - 1));
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find("bad magic"), std::string::npos) << err;
    // Footer intact, blocks cut from the front: the handles point past the end.
    write_file(tc.index_path(), std::vector<uint8_t>(index.begin() + 64, index.end()));
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find("extends past the end of the table"), std::string::npos) << err;
    EXPECT_NE(err.find("truncated .index?"), std::string::npos) << err;
    // Empty file.
    write_file(tc.index_path(), {});
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find(".index is 0 bytes"), std::string::npos) << err;
  }
}

TEST(TfCheckpointCorrupt, BadMagic) {
  SKIP_WITHOUT_FIXTURES();
  TempCopy tc(kLenetMnist);
  std::vector<uint8_t> index = read_file(tc.index_path());
  index[index.size() - 3] ^= 0x10;
  write_file(tc.index_path(), index);
  std::string err;
  EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("bad magic 0xdb4765248b80fb57"), std::string::npos) << err;
  EXPECT_NE(err.find("expected 0xdb4775248b80fb57"), std::string::npos) << err;
}

TEST(TfCheckpointCorrupt, FlippedByteInSnappyBlock) {
  SKIP_WITHOUT_FIXTURES();
  for (const Fixture& f : {kHalfPlusTwo, kHalfPlusTwoTf2}) {
    SCOPED_TRACE(f.dir);
    TempCopy tc(f);
    const std::vector<uint8_t> index = read_file(tc.index_path());
    const BlockLoc b = first_data_block(index);
    ASSERT_EQ(index[b.offset + b.size], 1) << "fixture data block should be snappy";
    for (size_t at : {b.offset, b.offset + b.size / 2, b.offset + b.size - 1,
                      b.offset + b.size /* the type byte */}) {
      std::vector<uint8_t> bad = index;
      bad[at] ^= 0x04;
      write_file(tc.index_path(), bad);
      std::string err;
      EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt) << at;
      EXPECT_NE(err.find("data block 0 at offset 0 (offset 0, size " + std::to_string(b.size) +
                         "): block CRC32C mismatch"),
                std::string::npos)
          << err;
    }
  }
}

TEST(TfCheckpointCorrupt, SnappyDecodeFailureBehindAValidCrc) {
  SKIP_WITHOUT_FIXTURES();
  TempCopy tc(kHalfPlusTwo);
  const std::vector<uint8_t> index = read_file(tc.index_path());
  const BlockLoc b = first_data_block(index);
  std::string err;
  // The length preamble (varint 100) now claims 127 bytes: the literal/copy ops no longer fill
  // the output exactly.
  std::vector<uint8_t> bad = index;
  ASSERT_EQ(bad[b.offset], 100);
  bad[b.offset] = 127;
  fix_block_crc(&bad, b);
  write_file(tc.index_path(), bad);
  EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("snappy decode failed"), std::string::npos) << err;
  // A copy op with an offset before the start of the output.
  bad = index;
  bad[b.offset + 1] = 0x02;  // tag: copy with 2-byte offset...
  bad[b.offset + 2] = 0xff;
  bad[b.offset + 3] = 0xff;  // ...65535 back, before the output starts
  fix_block_crc(&bad, b);
  write_file(tc.index_path(), bad);
  EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("snappy decode failed"), std::string::npos) << err;
  // An unknown compression type.
  bad = index;
  bad[b.offset + b.size] = 2;
  fix_block_crc(&bad, b);
  write_file(tc.index_path(), bad);
  EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("unknown compression type 2"), std::string::npos) << err;
}

TEST(TfCheckpointCorrupt, FlippedByteInRawBlock) {
  SKIP_WITHOUT_FIXTURES();
  for (const Fixture& f : {kLenetMnist, kTrafficSign}) {
    SCOPED_TRACE(f.dir);
    TempCopy tc(f);
    const std::vector<uint8_t> index = read_file(tc.index_path());
    const BlockLoc b = first_data_block(index);
    ASSERT_EQ(index[b.offset + b.size], 0) << "fixture data block should be uncompressed";
    std::vector<uint8_t> bad = index;
    bad[b.offset + 20] ^= 0x01;
    write_file(tc.index_path(), bad);
    std::string err;
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find("block CRC32C mismatch"), std::string::npos) << err;
    // The stored CRC itself damaged.
    bad = index;
    bad[b.offset + b.size + 2] ^= 0x80;
    write_file(tc.index_path(), bad);
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find("block CRC32C mismatch"), std::string::npos) << err;
    // The index block damaged.
    bad = index;
    bad[bad.size() - 48 - 5 - 9] ^= 0x01;
    write_file(tc.index_path(), bad);
    EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
    EXPECT_NE(err.find("CRC32C mismatch"), std::string::npos) << err;
  }
}

TEST(TfCheckpointCorrupt, MissingShard) {
  SKIP_WITHOUT_FIXTURES();
  TempCopy tc(kTrafficSign);
  fs::remove(tc.data_path());
  std::string err;
  EXPECT_EQ(open_err(tc.prefix(), &err), Status::kInvalidArgument);
  EXPECT_NE(err.find("missing shard file '" + tc.data_path() + "'"), std::string::npos) << err;
  EXPECT_NE(err.find("No such file"), std::string::npos) << err;
}

TEST(TfCheckpointCorrupt, TruncatedShard) {
  SKIP_WITHOUT_FIXTURES();
  TempCopy tc(kTrafficSign);
  fs::resize_file(tc.data_path(), 2368988 - 1);
  std::string err;
  EXPECT_EQ(open_err(tc.prefix(), &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("tensor 'beta2_power': bytes [2368984, 2368988) extend past the end of "
                     "shard"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("(2368987 bytes)"), std::string::npos) << err;
}

TEST(TfCheckpointCorrupt, FlippedDataByte) {
  SKIP_WITHOUT_FIXTURES();
  TempCopy tc(kTrafficSign);
  std::vector<uint8_t> data = read_file(tc.data_path());
  data[30600 + 123456] ^= 0x01;  // inside Variable_2
  write_file(tc.data_path(), data);
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(tc.prefix(), &err), Status::kOk) << err;  // data CRCs are checked on read
  std::vector<float> v;
  EXPECT_EQ(ck.read_float("Variable_2", &v, nullptr, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("tensor 'Variable_2': data CRC32C mismatch (index says 0xebcea4b1"),
            std::string::npos)
      << err;
  EXPECT_TRUE(v.empty());
  // Neighbours are unaffected.
  EXPECT_EQ(ck.read_float("Variable_1/Adam_1", &v, nullptr, &err), Status::kOk) << err;
  EXPECT_EQ(ck.read_float("Variable_2/Adam", &v, nullptr, &err), Status::kOk) << err;
}

TEST(TfCheckpointCorrupt, FlippedStringTensorBytes) {
  SKIP_WITHOUT_FIXTURES();
  TempCopy tc(kHalfPlusTwoTf2);
  const std::vector<uint8_t> data = read_file(tc.data_path());
  TfCheckpoint ck;
  std::string err;
  std::vector<std::string> s;
  // Offset 12: varint length (2 bytes), length checksum (4), then the 613 bytes.
  std::vector<uint8_t> bad = data;
  bad[12 + 2 + 4 + 100] ^= 0x01;
  write_file(tc.data_path(), bad);
  ASSERT_EQ(ck.open(tc.prefix(), &err), Status::kOk) << err;
  EXPECT_EQ(ck.read_strings("_CHECKPOINTABLE_OBJECT_GRAPH", &s, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("data CRC32C mismatch"), std::string::npos) << err;
  bad = data;
  bad[12 + 3] ^= 0x01;
  write_file(tc.data_path(), bad);
  EXPECT_EQ(ck.read_strings("_CHECKPOINTABLE_OBJECT_GRAPH", &s, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("string length checksum mismatch"), std::string::npos) << err;
}

// ---------------------------------------------------------------- synthetic bundles

class SyntheticBundle : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("deeptam_tfsyn_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    prefix_ = (dir_ / "model.ckpt-7").string();
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
  std::string prefix_;
};

TEST_F(SyntheticBundle, DtypesShardsAndManyBlocks) {
  // Shard 0: float32 + int32 + float64; shard 1: int64 + float32 with a long shared prefix.
  const std::vector<float> f0{1.5f, -2.0f, 3.25f, 0.0f, 1e-3f, 7.0f};
  const std::vector<int32_t> i0{1, -2, 300000};
  const std::vector<double> d0{0.1, -1e300};
  const std::vector<int64_t> l1{-5, int64_t{1} << 40};
  const std::vector<float> f1{42.0f};
  std::vector<uint8_t> shard0, shard1;
  auto append = [](std::vector<uint8_t>* shard, const std::vector<uint8_t>& b) {
    const auto off = static_cast<int64_t>(shard->size());
    shard->insert(shard->end(), b.begin(), b.end());
    return off;
  };
  const auto bf0 = as_bytes(f0), bi0 = as_bytes(i0), bd0 = as_bytes(d0), bl1 = as_bytes(l1),
             bf1 = as_bytes(f1);
  const int64_t of0 = append(&shard0, bf0), oi0 = append(&shard0, bi0), od0 = append(&shard0, bd0);
  const int64_t ol1 = append(&shard1, bl1), of1 = append(&shard1, bf1);
  const std::vector<std::pair<std::string, std::string>> kv = {
      {"", header_proto(2)},
      {"net/conv1/bias", entry_proto(kTfInt32, {3}, 0, oi0, 12, mcrc(bi0))},
      {"net/conv1/kernel", entry_proto(kTfFloat, {1, 2, 3}, 0, of0, 24, mcrc(bf0))},
      {"net/conv1/kernel/Adam", entry_proto(kTfDouble, {2}, 0, od0, 16, mcrc(bd0))},
      {"net/conv1/kernel/Adam_1", entry_proto(kTfFloat, {}, 1, of1, 4, mcrc(bf1))},
      {"step", entry_proto(kTfInt64, {2}, 1, ol1, 16, mcrc(bl1))},
  };
  for (size_t per_block : {size_t{1}, size_t{2}, size_t{3}, size_t{10}}) {
    SCOPED_TRACE(per_block);
    write_file(prefix_ + ".index", build_index(kv, per_block));
    write_file(prefix_ + ".data-00000-of-00002", shard0);
    write_file(prefix_ + ".data-00001-of-00002", shard1);
    TfCheckpoint ck;
    std::string err;
    ASSERT_EQ(ck.open(prefix_, &err), Status::kOk) << err;
    EXPECT_EQ(ck.header().num_shards, 2);
    ASSERT_EQ(ck.tensors().size(), 5u);
    EXPECT_EQ(ck.tensors()[0].name, "net/conv1/bias");
    EXPECT_EQ(ck.tensors()[4].name, "step");
    std::vector<float> v;
    std::vector<int64_t> shape;
    ASSERT_EQ(ck.read_float("net/conv1/kernel", &v, &shape, &err), Status::kOk) << err;
    EXPECT_EQ(v, f0);
    EXPECT_EQ(shape, (std::vector<int64_t>{1, 2, 3}));
    ASSERT_EQ(ck.read_float("net/conv1/kernel/Adam_1", &v, &shape, &err), Status::kOk) << err;
    EXPECT_EQ(v, f1);
    EXPECT_TRUE(shape.empty());
    std::vector<uint8_t> raw;
    ASSERT_EQ(ck.read_raw("net/conv1/bias", &raw, &err), Status::kOk) << err;
    EXPECT_EQ(raw, bi0);
    ASSERT_EQ(ck.read_raw("net/conv1/kernel/Adam", &raw, &err), Status::kOk) << err;
    EXPECT_EQ(raw, bd0);
    ASSERT_EQ(ck.read_raw("step", &raw, &err), Status::kOk) << err;
    EXPECT_EQ(raw, bl1);
    // Non-float dtypes are reported, and read_float rejects them by name.
    EXPECT_EQ(ck.read_float("step", &v, nullptr, &err), Status::kUnsupported);
    EXPECT_NE(err.find("tensor 'step' has dtype int64 (shape [2]); read_float needs float32"),
              std::string::npos)
        << err;
    EXPECT_EQ(ck.read_float("net/conv1/kernel/Adam", &v, nullptr, &err), Status::kUnsupported);
    EXPECT_NE(err.find("dtype float64"), std::string::npos) << err;
  }
  // Only the second shard missing.
  fs::remove(prefix_ + ".data-00001-of-00002");
  TfCheckpoint ck;
  std::string err;
  EXPECT_EQ(ck.open(prefix_, &err), Status::kInvalidArgument);
  EXPECT_NE(err.find("missing shard file '" + prefix_ +
                     ".data-00001-of-00002' (needed by "
                     "tensor 'net/conv1/kernel/Adam_1')"),
            std::string::npos)
      << err;
}

TEST_F(SyntheticBundle, MalformedTables) {
  const std::string ok_entry = entry_proto(kTfFloat, {1}, 0, 0, 4, 0);
  write_file(prefix_ + ".data-00000-of-00001", {0, 0, 0, 0});
  struct Case {
    const char* what;
    std::vector<std::pair<std::string, std::string>> kv;
    Status status;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"no header",
       {{"a", ok_entry}},
       Status::kModelCorrupt,
       "missing BundleHeaderProto under key \"\" before 'a'"},
      {"empty table", {}, Status::kModelCorrupt, "missing BundleHeaderProto"},
      {"big endian",
       {{"", header_proto(1, 1)}, {"a", ok_entry}},
       Status::kUnsupported,
       "big-endian tensor bundle"},
      {"zero shards", {{"", header_proto(0)}}, Status::kModelCorrupt, "invalid num_shards 0"},
      {"shard out of range",
       {{"", header_proto(1)}, {"a", entry_proto(kTfFloat, {1}, 3, 0, 4, 0)}},
       Status::kModelCorrupt,
       "tensor 'a': shard_id 3 but the bundle has 1 shard(s)"},
      {"size mismatch",
       {{"", header_proto(1)}, {"a", entry_proto(kTfFloat, {2, 3}, 0, 0, 4, 0)}},
       Status::kModelCorrupt,
       "tensor 'a': size 4 bytes does not match float32 shape with 6 elements"},
      {"negative dim",
       {{"", header_proto(1)}, {"a", entry_proto(kTfFloat, {-1}, 0, 0, 4, 0)}},
       Status::kModelCorrupt,
       "tensor 'a': dimension 0 is -1"},
      {"unsorted keys",
       {{"", header_proto(1)}, {"b", ok_entry}, {"a", ok_entry}},
       Status::kModelCorrupt,
       "does not sort after"},
      {"duplicate keys",
       {{"", header_proto(1)}, {"a", ok_entry}, {"a", ok_entry}},
       Status::kModelCorrupt,
       "does not sort after"},
      {"bad entry proto",
       {{"", header_proto(1)}, {"a", std::string("\x0a\x05\x01", 3)}},
       Status::kModelCorrupt,
       "BundleEntryProto of 'a': length of field 1 runs past the message"},
      {"dtype wire type",
       {{"", header_proto(1)}, {"a", std::string("\x0d\x01\x02\x03\x04", 5)}},
       Status::kModelCorrupt,
       "dtype (field 1) has wire type 5, expected 0"},
      {"beyond shard",
       {{"", header_proto(1)}, {"a", entry_proto(kTfFloat, {2}, 0, 0, 8, 0)}},
       Status::kModelCorrupt,
       "tensor 'a': bytes [0, 8) extend past the end of shard"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    for (size_t per_block : {size_t{1}, size_t{3}}) {
      write_file(prefix_ + ".index", build_index(c.kv, per_block));
      std::string err;
      EXPECT_EQ(open_err(prefix_, &err), c.status) << err;
      EXPECT_NE(err.find(c.message), std::string::npos) << err;
    }
  }
  // An unknown dtype is kept and reported, not rejected at open.
  write_file(prefix_ + ".index",
             build_index({{"", header_proto(1)}, {"q", entry_proto(21, {}, 0, 0, 4, 0)}}));
  TfCheckpoint ck;
  std::string err;
  ASSERT_EQ(ck.open(prefix_, &err), Status::kOk) << err;
  EXPECT_EQ(tf_dtype_name(ck.tensors()[0].dtype), "dtype(21)");
  std::vector<uint8_t> raw;
  EXPECT_EQ(ck.read_raw("q", &raw, &err), Status::kUnsupported);
  EXPECT_NE(err.find("no fixed element size"), std::string::npos) << err;
}

TEST_F(SyntheticBundle, ParseIndexFromMemoryAgreesWithOpen) {
  const std::vector<uint8_t> index =
      build_index({{"", header_proto(1)}, {"w", entry_proto(kTfFloat, {1}, 0, 0, 4, 123)}});
  TfBundleHeader h;
  std::vector<TfTensorInfo> t;
  std::string err;
  ASSERT_EQ(parse_tf_index(index.data(), index.size(), &h, &t, &err), Status::kOk) << err;
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].name, "w");
  EXPECT_EQ(t[0].masked_crc32c, 123u);
  EXPECT_TRUE(t[0].has_crc32c);
  EXPECT_EQ(parse_tf_index(nullptr, 0, &h, &t, &err), Status::kModelCorrupt);
  // Every truncation of a valid index is rejected, never accepted or crashing.
  for (size_t n = 0; n < index.size(); ++n) {
    EXPECT_NE(parse_tf_index(index.data(), n, &h, &t, &err), Status::kOk) << n;
  }
}

TEST(Crc32c, KnownValues) {
  // RFC 3720 B.4: 32 bytes of zeros -> 0x8a9136aa; "123456789" -> 0xe3069283.
  const std::vector<uint8_t> zeros(32, 0);
  EXPECT_EQ(crc32c(zeros.data(), zeros.size()), 0x8a9136aau);
  EXPECT_EQ(crc32c("123456789", 9), 0xe3069283u);
  EXPECT_EQ(crc32c("56789", 5, crc32c("1234", 4)), 0xe3069283u);
  // Masked CRC of float 0.5 matches the fixture listings (a = 0.5: 0x1f273806).
  const float half = 0.5f;
  EXPECT_EQ(crc32c_mask(crc32c(&half, 4)), 0x1f273806u);
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
