// .dtq round trip, determinism, accessors, clear error messages and in-place parsing of a
// read-only mapping.
#include <dirent.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "deeptam/model.h"
#include "lib/core/dtq_format.h"
#include "tests/support/model_fixtures.h"

namespace deeptam {
namespace {

using test::AlignedBlob;
using test::parse_bytes;

template <typename T>
T read_at(const std::vector<uint8_t>& b, uint64_t off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof v);
  return v;
}
template <typename T>
void write_at(std::vector<uint8_t>* b, uint64_t off, const T& v) {
  std::memcpy(b->data() + off, &v, sizeof v);
}

uint64_t tensor_record_offset(const std::vector<uint8_t>& b, int32_t i) {
  return test::section_offset(b, static_cast<uint32_t>(dtq::SectionKind::kTensors)) +
         static_cast<uint64_t>(i) * sizeof(dtq::TensorRecord);
}

TEST(ModelFormat, CrcMatchesZlib) {
  EXPECT_EQ(dtq::crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(dtq::crc32("", 0), 0u);
  // Chaining equals one call.
  EXPECT_EQ(dtq::crc32("56789", 5, dtq::crc32("1234", 4)), 0xCBF43926u);
}

TEST(ModelFormat, RoundTripIsBitIdentical) {
  const std::vector<std::vector<uint8_t>> models = {test::make_tiny_conv_model_s8(),
                                                    test::make_tiny_conv_model_f32(),
                                                    test::make_minimal_model()};
  for (const std::vector<uint8_t>& bytes : models) {
    ASSERT_FALSE(bytes.empty());
    AlignedBlob blob;
    ModelView m;
    ErrorInfo err;
    ASSERT_EQ(parse_bytes(bytes, &blob, &m, &err), Status::kOk) << err.message();
    std::vector<uint8_t> again;
    std::string error;
    ASSERT_EQ(test::writer_from_model(m).serialize(&again, &error), Status::kOk) << error;
    EXPECT_EQ(again, bytes);
  }
}

TEST(ModelFormat, SerializeIsDeterministic) {
  EXPECT_EQ(test::make_tiny_conv_model_s8(), test::make_tiny_conv_model_s8());
  EXPECT_EQ(test::make_tiny_conv_model_f32(), test::make_tiny_conv_model_f32());
  std::vector<uint8_t> a, b;
  const quant::DtqWriter w = test::make_tiny_conv_writer_s8();
  ASSERT_EQ(w.serialize(&a), Status::kOk);
  ASSERT_EQ(w.serialize(&b), Status::kOk);
  EXPECT_EQ(a, b);
}

TEST(ModelFormat, AccessorsReturnWhatWasWritten) {
  const std::vector<uint8_t> bytes = test::make_tiny_conv_model_s8();
  AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  ASSERT_EQ(parse_bytes(bytes, &blob, &m, &err), Status::kOk) << err.message();
  EXPECT_EQ(m.version_major(), 1);
  EXPECT_EQ(m.version_minor(), 0);
  EXPECT_EQ(m.num_ops(), 6);
  EXPECT_EQ(m.num_inputs(), 1);
  EXPECT_EQ(m.num_outputs(), 1);
  EXPECT_STREQ(m.tensor(m.input(0)).name, "x");
  EXPECT_STREQ(m.tensor(m.output(0)).name, "fc5");
  EXPECT_STREQ(m.meta("role"), "test.tiny_conv");
  EXPECT_STREQ(m.meta("precision"), "s8");
  EXPECT_EQ(m.meta("absent"), nullptr);
  EXPECT_EQ(m.num_meta(), 3);
  const char* k = nullptr;
  const char* v = nullptr;
  m.meta_at(1, &k, &v);
  EXPECT_STREQ(k, "resolution");
  EXPECT_STREQ(v, "8x8");

  const int32_t kid = m.find_tensor("conv0y/kernel");
  ASSERT_GE(kid, 0);
  const TensorInfo w = m.tensor(kid);
  EXPECT_TRUE(w.is_constant);
  EXPECT_EQ(w.dtype, DType::kS8);
  EXPECT_EQ(w.rank, 4);
  EXPECT_EQ(w.dims[0], 4);
  EXPECT_EQ(w.data_bytes, 4u * 3 * 3 * 3);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(w.data) % 64, 0u);
  EXPECT_GE(static_cast<const uint8_t*>(w.data), m.blob());
  EXPECT_LE(static_cast<const uint8_t*>(w.data) + w.data_bytes, m.blob() + m.blob_bytes());
  EXPECT_EQ(w.quant.count, 4);
  EXPECT_FLOAT_EQ(w.quant.scale[3], 0.004f);
  EXPECT_EQ(m.find_tensor("nope"), -1);

  const OpInfo op = m.op(0);
  EXPECT_EQ(op.type, OpType::kConv2d);
  EXPECT_STREQ(op.name, "conv0y");
  EXPECT_EQ(op.num_inputs, 4);
  EXPECT_EQ(op.attrs[attr::kActivation], static_cast<int32_t>(Activation::kLeakyRelu));

  const TensorView yv = m.tensor(m.output(0)).view();
  EXPECT_EQ(yv.n, 1);
  EXPECT_EQ(yv.c, 10);
  EXPECT_EQ(yv.pixel_stride, 10);
  EXPECT_FLOAT_EQ(yv.scale(), 0.1f);
}

TEST(ModelFormat, HeaderCrcMismatchIsNamed) {
  std::vector<uint8_t> b = test::make_tiny_conv_model_s8();
  b[10] ^= 1;  // version_minor, covered by the header CRC
  AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(parse_bytes(b, &blob, &m, &err), Status::kModelCorrupt);
  EXPECT_NE(std::strstr(err.message(), "header: CRC mismatch (stored 0x"), nullptr)
      << err.message();
}

TEST(ModelFormat, SectionCrcMismatchIsNamed) {
  std::vector<uint8_t> b = test::make_tiny_conv_model_s8();
  b[tensor_record_offset(b, 0) + 16] ^= 0x40;  // dims[0] of tensor 0
  AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(parse_bytes(b, &blob, &m, &err), Status::kModelCorrupt);
  EXPECT_NE(std::strstr(err.message(), "section TENSORS: CRC mismatch (stored 0x"), nullptr)
      << err.message();
  EXPECT_NE(std::strstr(err.message(), ", computed 0x"), nullptr) << err.message();
}

TEST(ModelFormat, WrongVersionIsRejected) {
  std::vector<uint8_t> b = test::make_tiny_conv_model_s8();
  write_at<uint16_t>(&b, 8, 2);
  test::fix_crcs(&b);
  AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(parse_bytes(b, &blob, &m, &err), Status::kModelVersion);
  EXPECT_STREQ(err.message(), "version 2.0 not supported (this reader: 1.x)");

  // A newer minor version is accepted.
  b = test::make_tiny_conv_model_s8();
  write_at<uint16_t>(&b, 10, 7);
  test::fix_crcs(&b);
  ASSERT_EQ(parse_bytes(b, &blob, &m, &err), Status::kOk) << err.message();
  EXPECT_EQ(m.version_minor(), 7);
}

TEST(ModelFormat, MisalignedDataOffsetIsNamed) {
  std::vector<uint8_t> b = test::make_tiny_conv_model_s8();
  AlignedBlob blob;
  ModelView m;
  ASSERT_EQ(parse_bytes(b, &blob, &m), Status::kOk);
  const int32_t id = m.find_tensor("conv0y/kernel");
  const uint64_t rec = tensor_record_offset(b, id);
  const uint64_t off = read_at<uint64_t>(b, rec + 32) + 4;
  write_at<uint64_t>(&b, rec + 32, off);
  test::fix_crcs(&b);
  ErrorInfo err;
  EXPECT_EQ(parse_bytes(b, &blob, &m, &err), Status::kModelCorrupt);
  char want[128];
  std::snprintf(want, sizeof want, "tensor 'conv0y/kernel': data offset 0x%llx not 64-byte aligned",
                static_cast<unsigned long long>(off));
  EXPECT_STREQ(err.message(), want);
}

TEST(ModelFormat, MisalignedBlobIsRejected) {
  const std::vector<uint8_t> b = test::make_tiny_conv_model_s8();
  AlignedBlob blob;
  std::vector<uint8_t> shifted(b.size() + 1);
  blob.assign(shifted.data(), shifted.size());
  std::memcpy(blob.data() + 1, b.data(), b.size());
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(ModelView::parse(blob.data() + 1, b.size(), &m, &err), Status::kMisaligned);
  EXPECT_NE(std::strstr(err.message(), "not 64-byte aligned"), nullptr) << err.message();
  EXPECT_EQ(ModelView::parse(blob.data() + 1, b.size(), &m), Status::kMisaligned);  // no ErrorInfo
}

TEST(ModelFormat, NullAndEmptyInputs) {
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(ModelView::parse(nullptr, 0, &m, &err), Status::kModelCorrupt);
  EXPECT_EQ(ModelView::parse(nullptr, 10, &m, &err), Status::kInvalidArgument);
  alignas(64) static const uint8_t zeros[64] = {};
  EXPECT_EQ(ModelView::parse(zeros, sizeof zeros, nullptr, &err), Status::kInvalidArgument);
  EXPECT_EQ(ModelView::parse(zeros, 0, &m, &err), Status::kModelCorrupt);
  EXPECT_NE(std::strstr(err.message(), "file too small"), nullptr) << err.message();
  EXPECT_EQ(ModelView::parse(zeros, sizeof zeros, &m, &err), Status::kModelCorrupt);
  EXPECT_STREQ(err.message(), "header: bad magic (not a .dtq file)");
}

TEST(ModelFormat, FailedParseLeavesOutputUntouched) {
  const std::vector<uint8_t> good = test::make_minimal_model();
  AlignedBlob blob;
  ModelView m;
  ASSERT_EQ(parse_bytes(good, &blob, &m), Status::kOk);
  std::vector<uint8_t> bad = good;
  bad[0] = 'X';
  AlignedBlob blob2;
  EXPECT_EQ(parse_bytes(bad, &blob2, &m), Status::kModelCorrupt);
  EXPECT_EQ(m.blob(), blob.data());
  EXPECT_EQ(m.num_ops(), 1);
}

TEST(ModelFormat, WriterRejectsInconsistentInput) {
  std::string error;
  std::vector<uint8_t> out;
  {
    quant::DtqWriter w;
    w.add_constant("c", DType::kS8, {2, 2}, std::vector<uint8_t>(3));
    EXPECT_EQ(w.serialize(&out, &error), Status::kInvalidArgument);
    EXPECT_NE(error.find("'c'"), std::string::npos) << error;
  }
  {
    quant::DtqWriter w;
    const int32_t x = w.add_activation("x", DType::kF32, {1});
    w.add_op(OpType::kReshape, "r", {x}, {x}, std::vector<int32_t>(17, 0));
    EXPECT_EQ(w.serialize(&out, &error), Status::kInvalidArgument);
    EXPECT_NE(error.find("attrs"), std::string::npos) << error;
  }
  {
    quant::DtqWriter w;
    w.add_activation("x", DType::kS8, {4}, quant::QuantSpec{{1.0f, 2.0f}, {0, 0}, 0});
    EXPECT_EQ(w.serialize(&out, &error), Status::kInvalidArgument);
  }
  {
    quant::DtqWriter w;
    const int32_t x = w.add_activation("x", DType::kF32, {1});
    w.add_op(OpType::kReshape, "r", {x, 5}, {x});
    EXPECT_EQ(w.serialize(&out, &error), Status::kInvalidArgument);
  }
}

TEST(ModelFormat, SetMetaReplacesInPlace) {
  quant::DtqWriter w = test::make_tiny_conv_writer_s8();
  w.set_meta("role", "other");
  std::vector<uint8_t> bytes;
  ASSERT_EQ(w.serialize(&bytes), Status::kOk);
  AlignedBlob blob;
  ModelView m;
  ASSERT_EQ(parse_bytes(bytes, &blob, &m), Status::kOk);
  EXPECT_EQ(m.num_meta(), 3);
  EXPECT_STREQ(m.meta("role"), "other");
  const char* k = nullptr;
  m.meta_at(0, &k, nullptr);
  EXPECT_STREQ(k, "role");
}

std::string temp_dir() {
  const char* t = std::getenv("TMPDIR");
  std::string tmpl = std::string(t != nullptr ? t : "/tmp") + "/dtq_test_XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const char* d = mkdtemp(buf.data());
  return d != nullptr ? std::string(d) : std::string();
}

TEST(ModelFormat, ParsesReadOnlyMappingInPlace) {
  const std::string dir = temp_dir();
  ASSERT_FALSE(dir.empty());
  const std::string path = dir + "/tiny.dtq";
  std::string error;
  ASSERT_EQ(test::make_tiny_conv_writer_s8().write_file(path, &error), Status::kOk) << error;

  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  struct stat st;
  ASSERT_EQ(fstat(fd, &st), 0);
  const size_t size = static_cast<size_t>(st.st_size);
  void* map = mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  close(fd);
  ASSERT_NE(map, MAP_FAILED);
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(ModelView::parse(map, size, &m, &err), Status::kOk) << err.message();
  const TensorInfo w = m.tensor(m.find_tensor("fc5/kernel"));
  const uint8_t* base = static_cast<const uint8_t*>(map);
  EXPECT_GE(static_cast<const uint8_t*>(w.data), base);
  EXPECT_LE(static_cast<const uint8_t*>(w.data) + w.data_bytes, base + size);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(w.data) % 64, 0u);
  // The mapped file holds exactly what serialize() produces.
  EXPECT_EQ(std::vector<uint8_t>(base, base + size), test::make_tiny_conv_model_s8());
  munmap(map, size);

  // Atomic write leaves no temporary behind.
  ASSERT_EQ(test::make_tiny_conv_writer_f32().write_file(path, &error), Status::kOk) << error;
  int entries = 0;
  if (DIR* d = opendir(dir.c_str())) {
    while (const dirent* e = readdir(d)) {
      if (std::strcmp(e->d_name, ".") != 0 && std::strcmp(e->d_name, "..") != 0) ++entries;
    }
    closedir(d);
  }
  EXPECT_EQ(entries, 1);
  std::remove(path.c_str());
  rmdir(dir.c_str());
}

TEST(ModelFormat, WriteFileReportsIoErrors) {
  std::string error;
  EXPECT_EQ(test::make_tiny_conv_writer_s8().write_file("/nonexistent-dir/x.dtq", &error),
            Status::kDeviceError);
  EXPECT_EQ(error, "/nonexistent-dir/x.dtq: No such file or directory");
}

}  // namespace
}  // namespace deeptam
