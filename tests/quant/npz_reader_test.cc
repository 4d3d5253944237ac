// .npz reader: numpy-made archives (embedded bytes written by Debian's numpy 1.24, the golden
// fixtures tests/golden/fixtures/*.npz, and a round trip through /usr/bin/python3 when it has
// numpy), plus corrupt and truncated archives and rejected .npy variants.
#include "quant/npz_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace deeptam {
namespace quant {
namespace {

namespace fs = std::filesystem;

// np.savez_compressed(f, f4=np.arange(6, dtype=np.float32).reshape(2, 3) * 0.5 - 1,
//   f8=np.array([1.5, -2.25, 1e-40]), i4=np.array([[-7, 8]], dtype=np.int32),
//   i8=np.array([-(1 << 40)]), u1=np.array([0, 255, 7], dtype=np.uint8),
//   i1=np.array([-128, 127], dtype=np.int8), scalar=np.float32(3.5),
//   empty=np.zeros((0, 4), dtype=np.float32))   (numpy 1.24.2: DEFLATE, zip64 local headers)
const char kCompressed[] =
    "\x50\x4b\x03\x04\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\x4b\x4a\x68\x01\x57\x00\x00\x00\x98\x00"
    "\x00\x00\x06\x00\x14\x00\x66\x34\x2e\x6e\x70\x79\x01\x00\x10\x00\x98\x00\x00\x00\x00\x00\x00\x00"
    "\x57\x00\x00\x00\x00\x00\x00\x00\x9b\xec\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c"
    "\x5c\xa4\x6e\xa5\xa0\x6e\x93\x66\xa2\xae\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92"
    "\x0a\x12\x77\x4b\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16\xa4\x02\xf9\x1a\x46\x3a\x0a\xc6\x9a\x3a\x0a"
    "\xb5\x0a\x64\x03\x2e\x06\x86\x86\xfd\x0c\x0c\x0c\x20\x0c\x02\xf6\x40\x3e\x10\x1f\xb0\x07\x00\x50"
    "\x4b\x03\x04\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\x27\x26\x47\xbf\x55\x00\x00\x00\x98\x00\x00"
    "\x00\x06\x00\x14\x00\x66\x38\x2e\x6e\x70\x79\x01\x00\x10\x00\x98\x00\x00\x00\x00\x00\x00\x00\x55"
    "\x00\x00\x00\x00\x00\x00\x00\x9b\xec\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c\x5c"
    "\xa4\x6e\xa5\xa0\x6e\x93\x66\xa1\xae\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92\x0a"
    "\x12\x77\x4b\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16\xa4\x02\xf9\x1a\xc6\x3a\x9a\x3a\x0a\xb5\x0a\x14"
    "\x00\x2e\x06\x30\xf8\x61\x0f\xa1\x99\x0e\xcc\x09\x2f\x57\x57\xcb\x59\x68\x0e\x00\x50\x4b\x03\x04"
    "\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\xcb\xbc\xe1\xdf\x4f\x00\x00\x00\x88\x00\x00\x00\x06\x00"
    "\x14\x00\x69\x34\x2e\x6e\x70\x79\x01\x00\x10\x00\x88\x00\x00\x00\x00\x00\x00\x00\x4f\x00\x00\x00"
    "\x00\x00\x00\x00\x9b\xec\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c\x5c\xa4\x6e\xa5"
    "\xa0\x6e\x93\x69\xa2\xae\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92\x0a\x12\x77\x4b"
    "\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16\xa4\x02\xf9\x1a\x86\x3a\x0a\x46\x9a\x3a\x0a\xb5\x0a\x64\x03"
    "\xae\x9f\xff\xff\xff\xe7\x60\x60\x60\x00\x00\x50\x4b\x03\x04\x14\x00\x00\x00\x08\x00\x00\x00\x21"
    "\x00\xb2\xbc\x00\x92\x4a\x00\x00\x00\x88\x00\x00\x00\x06\x00\x14\x00\x69\x38\x2e\x6e\x70\x79\x01"
    "\x00\x10\x00\x88\x00\x00\x00\x00\x00\x00\x00\x4a\x00\x00\x00\x00\x00\x00\x00\x9b\xec\x17\xea\x1b"
    "\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c\x5c\xa4\x6e\xa5\xa0\x6e\x93\x69\xa1\xae\xa3\xa0\x9e"
    "\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92\x0a\x12\x77\x4b\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16"
    "\xa4\x02\xf9\x1a\x86\x3a\x9a\x3a\x0a\xb5\x0a\x14\x00\x2e\x06\x10\xf8\xff\xff\x3f\x00\x50\x4b\x03"
    "\x04\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\xf4\xd2\x33\x16\x47\x00\x00\x00\x83\x00\x00\x00\x06"
    "\x00\x14\x00\x75\x31\x2e\x6e\x70\x79\x01\x00\x10\x00\x83\x00\x00\x00\x00\x00\x00\x00\x47\x00\x00"
    "\x00\x00\x00\x00\x00\x9b\xec\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c\x5c\xa4\x6e"
    "\xa5\xa0\x5e\x53\x6a\xa8\xae\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92\x0a\x12\x77"
    "\x4b\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16\xa4\x02\xf9\x1a\xc6\x3a\x9a\x3a\x0a\xb5\x0a\x14\x00\x2e"
    "\x86\xff\xec\x00\x50\x4b\x03\x04\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\x45\x81\xd4\xaa\x46\x00"
    "\x00\x00\x82\x00\x00\x00\x06\x00\x14\x00\x69\x31\x2e\x6e\x70\x79\x01\x00\x10\x00\x82\x00\x00\x00"
    "\x00\x00\x00\x00\x46\x00\x00\x00\x00\x00\x00\x00\x9b\xec\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad"
    "\x9e\x92\x5a\x9c\x5c\xa4\x6e\xa5\xa0\x5e\x93\x69\xa8\xae\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17"
    "\x9f\x5f\x94\x92\x0a\x12\x77\x4b\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16\xa4\x02\xf9\x1a\x46\x3a\x9a"
    "\x3a\x0a\xb5\x0a\x14\x00\xae\x86\x7a\x00\x50\x4b\x03\x04\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00"
    "\x61\xc3\x5b\x33\x46\x00\x00\x00\x84\x00\x00\x00\x0a\x00\x14\x00\x73\x63\x61\x6c\x61\x72\x2e\x6e"
    "\x70\x79\x01\x00\x10\x00\x84\x00\x00\x00\x00\x00\x00\x00\x46\x00\x00\x00\x00\x00\x00\x00\x9b\xec"
    "\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c\x5c\xa4\x6e\xa5\xa0\x6e\x93\x66\xa2\xae"
    "\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92\x0a\x12\x77\x4b\xcc\x29\x4e\x05\x8a\x17"
    "\x67\x24\x16\xa4\x02\xf9\x1a\x9a\x3a\x0a\xb5\x0a\x14\x01\x2e\x06\x86\x04\x07\x00\x50\x4b\x03\x04"
    "\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\xca\xa4\x3b\x6c\x46\x00\x00\x00\x80\x00\x00\x00\x09\x00"
    "\x14\x00\x65\x6d\x70\x74\x79\x2e\x6e\x70\x79\x01\x00\x10\x00\x80\x00\x00\x00\x00\x00\x00\x00\x46"
    "\x00\x00\x00\x00\x00\x00\x00\x9b\xec\x17\xea\x1b\x10\xc9\xc8\x50\xc6\x50\xad\x9e\x92\x5a\x9c\x5c"
    "\xa4\x6e\xa5\xa0\x6e\x93\x66\xa2\xae\xa3\xa0\x9e\x96\x5f\x54\x52\x94\x98\x17\x9f\x5f\x94\x92\x0a"
    "\x12\x77\x4b\xcc\x29\x4e\x05\x8a\x17\x67\x24\x16\xa4\x02\xf9\x1a\x06\x3a\x0a\x26\x9a\x3a\x0a\xb5"
    "\x0a\x64\x03\x2e\x00\x50\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\x4b\x4a\x68"
    "\x01\x57\x00\x00\x00\x98\x00\x00\x00\x06\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x01\x00"
    "\x00\x00\x00\x66\x34\x2e\x6e\x70\x79\x50\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x08\x00\x00\x00\x21"
    "\x00\x27\x26\x47\xbf\x55\x00\x00\x00\x98\x00\x00\x00\x06\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x80\x01\x8f\x00\x00\x00\x66\x38\x2e\x6e\x70\x79\x50\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x08"
    "\x00\x00\x00\x21\x00\xcb\xbc\xe1\xdf\x4f\x00\x00\x00\x88\x00\x00\x00\x06\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x80\x01\x1c\x01\x00\x00\x69\x34\x2e\x6e\x70\x79\x50\x4b\x01\x02\x14\x03\x14"
    "\x00\x00\x00\x08\x00\x00\x00\x21\x00\xb2\xbc\x00\x92\x4a\x00\x00\x00\x88\x00\x00\x00\x06\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x01\xa3\x01\x00\x00\x69\x38\x2e\x6e\x70\x79\x50\x4b\x01"
    "\x02\x14\x03\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\xf4\xd2\x33\x16\x47\x00\x00\x00\x83\x00\x00"
    "\x00\x06\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x01\x25\x02\x00\x00\x75\x31\x2e\x6e\x70"
    "\x79\x50\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\x45\x81\xd4\xaa\x46\x00\x00"
    "\x00\x82\x00\x00\x00\x06\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x01\xa4\x02\x00\x00\x69"
    "\x31\x2e\x6e\x70\x79\x50\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x08\x00\x00\x00\x21\x00\x61\xc3\x5b"
    "\x33\x46\x00\x00\x00\x84\x00\x00\x00\x0a\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x01\x22"
    "\x03\x00\x00\x73\x63\x61\x6c\x61\x72\x2e\x6e\x70\x79\x50\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x08"
    "\x00\x00\x00\x21\x00\xca\xa4\x3b\x6c\x46\x00\x00\x00\x80\x00\x00\x00\x09\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x80\x01\xa4\x03\x00\x00\x65\x6d\x70\x74\x79\x2e\x6e\x70\x79\x50\x4b\x05\x06"
    "\x00\x00\x00\x00\x08\x00\x08\x00\xa7\x01\x00\x00\x25\x04\x00\x00\x00\x00";

// np.savez(f, w=np.array([1.25, -0.5], dtype=np.float32))   (STORED)
const char kStored[] =
    "\x50\x4b\x03\x04\x14\x00\x00\x00\x00\x00\x00\x00\x21\x00\x21\x20\x05\xcd\x88\x00\x00\x00\x88\x00"
    "\x00\x00\x05\x00\x14\x00\x77\x2e\x6e\x70\x79\x01\x00\x10\x00\x88\x00\x00\x00\x00\x00\x00\x00\x88"
    "\x00\x00\x00\x00\x00\x00\x00\x93\x4e\x55\x4d\x50\x59\x01\x00\x76\x00\x7b\x27\x64\x65\x73\x63\x72"
    "\x27\x3a\x20\x27\x3c\x66\x34\x27\x2c\x20\x27\x66\x6f\x72\x74\x72\x61\x6e\x5f\x6f\x72\x64\x65\x72"
    "\x27\x3a\x20\x46\x61\x6c\x73\x65\x2c\x20\x27\x73\x68\x61\x70\x65\x27\x3a\x20\x28\x32\x2c\x29\x2c"
    "\x20\x7d\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20"
    "\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20"
    "\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x20\x0a\x00\x00\xa0\x3f\x00\x00\x00\xbf\x50"
    "\x4b\x01\x02\x14\x03\x14\x00\x00\x00\x00\x00\x00\x00\x21\x00\x21\x20\x05\xcd\x88\x00\x00\x00\x88"
    "\x00\x00\x00\x05\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x80\x01\x00\x00\x00\x00\x77\x2e\x6e"
    "\x70\x79\x50\x4b\x05\x06\x00\x00\x00\x00\x01\x00\x01\x00\x33\x00\x00\x00\xbf\x00\x00\x00\x00\x00";

std::vector<uint8_t> bytes_of(const char* s, size_t n_with_nul) {
  return std::vector<uint8_t>(s, s + n_with_nul - 1);
}

Status parse(const std::vector<uint8_t>& b, NpzFile* f, std::string* err) {
  return parse_npz(b.data(), b.size(), f, err);
}

template <typename T>
std::vector<T> values_of(const NpyArray& a) {
  std::vector<T> v(a.bytes.size() / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), a.bytes.data(), a.bytes.size());
  return v;
}

TEST(NpzReader, EmbeddedCompressedArchive) {
  NpzFile f;
  std::string err;
  ASSERT_EQ(parse(bytes_of(kCompressed, sizeof(kCompressed)), &f, &err), Status::kOk) << err;
  EXPECT_EQ(f.names,
            (std::vector<std::string>{"f4", "f8", "i4", "i8", "u1", "i1", "scalar", "empty"}));
  const NpyArray* a = f.find("f4");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->dtype, NpyDType::kFloat32);
  EXPECT_EQ(a->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(values_of<float>(*a), (std::vector<float>{-1.0f, -0.5f, 0.0f, 0.5f, 1.0f, 1.5f}));
  EXPECT_EQ(values_of<double>(*f.find("f8")), (std::vector<double>{1.5, -2.25, 1e-40}));
  EXPECT_EQ(f.find("i4")->shape, (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(values_of<int32_t>(*f.find("i4")), (std::vector<int32_t>{-7, 8}));
  EXPECT_EQ(values_of<int64_t>(*f.find("i8")), (std::vector<int64_t>{-(int64_t{1} << 40)}));
  EXPECT_EQ(f.find("u1")->dtype, NpyDType::kUInt8);
  EXPECT_EQ(f.find("u1")->bytes, (std::vector<uint8_t>{0, 255, 7}));
  EXPECT_EQ(f.find("i1")->dtype, NpyDType::kInt8);
  EXPECT_EQ(values_of<int8_t>(*f.find("i1")), (std::vector<int8_t>{-128, 127}));
  EXPECT_TRUE(f.find("scalar")->shape.empty());
  EXPECT_EQ(f.find("scalar")->num_elements(), 1);
  EXPECT_EQ(f.find("empty")->shape, (std::vector<int64_t>{0, 4}));
  EXPECT_TRUE(f.find("empty")->bytes.empty());

  std::vector<float> v;
  std::vector<int64_t> shape;
  ASSERT_EQ(f.get_float("f8", &v, &shape, &err), Status::kOk) << err;
  EXPECT_EQ(v, (std::vector<float>{1.5f, -2.25f, static_cast<float>(1e-40)}));  // f8 -> f4
  EXPECT_EQ(shape, (std::vector<int64_t>{3}));
  ASSERT_EQ(f.get_float("scalar", &v, &shape, &err), Status::kOk) << err;
  EXPECT_EQ(v, (std::vector<float>{3.5f}));
  EXPECT_TRUE(shape.empty());
  EXPECT_EQ(f.get_float("i4", &v, &shape, &err), Status::kUnsupported);
  EXPECT_NE(err.find("array 'i4': array has dtype <i4; a float32 value needs <f2, <f4 or <f8"),
            std::string::npos)
      << err;
  EXPECT_EQ(f.get_float("missing", &v, &shape, &err), Status::kInvalidArgument);
  EXPECT_NE(err.find("no array 'missing'"), std::string::npos) << err;
}

TEST(NpzReader, EmbeddedStoredArchive) {
  NpzFile f;
  std::string err;
  ASSERT_EQ(parse(bytes_of(kStored, sizeof(kStored)), &f, &err), Status::kOk) << err;
  std::vector<float> v;
  ASSERT_EQ(f.get_float("w", &v, nullptr, &err), Status::kOk) << err;
  EXPECT_EQ(v, (std::vector<float>{1.25f, -0.5f}));
}

TEST(NpzReader, CorruptAndTruncatedArchives) {
  const std::vector<uint8_t> good = bytes_of(kCompressed, sizeof(kCompressed));
  const std::vector<uint8_t> stored = bytes_of(kStored, sizeof(kStored));
  NpzFile f;
  std::string err;
  // Truncated anywhere: never accepted.
  for (size_t n = 0; n < good.size(); n += 7) {
    std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_EQ(parse(cut, &f, &err), Status::kModelCorrupt) << n;
    EXPECT_FALSE(err.empty());
  }
  std::vector<uint8_t> cut(good.begin(), good.end() - 30);
  EXPECT_EQ(parse(cut, &f, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("no end-of-central-directory record (truncated?)"), std::string::npos) << err;
  EXPECT_TRUE(f.arrays.empty());
  // Data cut from the front, directory intact: offsets point at the wrong bytes.
  cut.assign(good.begin() + 100, good.end());
  EXPECT_EQ(parse(cut, &f, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("(truncated?)"), std::string::npos) << err;
  // Not a zip.
  const std::vector<uint8_t> junk(200, 'x');
  EXPECT_EQ(parse(junk, &f, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("not a zip archive"), std::string::npos) << err;
  // A flipped byte in STORED data: CRC-32 mismatch.
  std::vector<uint8_t> bad = stored;
  bad[0x40 + 8] ^= 0x01;  // inside the .npy header text
  EXPECT_EQ(parse(bad, &f, &err), Status::kModelCorrupt);
  EXPECT_NE(err.find("zip entry 'w.npy': CRC-32 mismatch"), std::string::npos) << err;
  // Flipped bytes in DEFLATE data: a decode error or a CRC mismatch, never accepted.
  // The first entry's DEFLATE bytes: after its local header; size from the first central entry.
  const size_t data_at = 30 + good[26] + (good[27] << 8) + good[28] + (good[29] << 8);
  size_t first_cd = 0;
  while (!(good[first_cd] == 'P' && good[first_cd + 1] == 'K' && good[first_cd + 2] == 1 &&
           good[first_cd + 3] == 2)) {
    ++first_cd;
  }
  const size_t csize = good[first_cd + 20] + (good[first_cd + 21] << 8);
  ASSERT_GT(csize, 20u);
  size_t deflate_errors = 0, crc_errors = 0;
  // (The last byte is left out: its high bits can be padding after the final block.)
  for (size_t at = data_at; at + 1 < data_at + csize; ++at) {
    bad = good;
    bad[at] ^= 0x20;
    const Status s = parse(bad, &f, &err);
    EXPECT_NE(s, Status::kOk) << at;
    deflate_errors += err.find("DEFLATE") != std::string::npos;
    crc_errors += err.find("CRC-32 mismatch") != std::string::npos;
  }
  EXPECT_GT(deflate_errors, 0u);
  EXPECT_GT(crc_errors, 0u);
  // An unsupported compression method (bzip2 = 12) in the central directory.
  bad = stored;
  size_t cd = 0;
  for (size_t i = 0; i + 4 <= bad.size(); ++i) {
    if (bad[i] == 'P' && bad[i + 1] == 'K' && bad[i + 2] == 1 && bad[i + 3] == 2) cd = i;
  }
  ASSERT_NE(cd, 0u);
  bad[cd + 10] = 12;
  EXPECT_EQ(parse(bad, &f, &err), Status::kUnsupported);
  EXPECT_NE(err.find("uses compression method 12"), std::string::npos) << err;
}

std::vector<uint8_t> npy(const std::string& header_dict, size_t data_bytes, int major = 1) {
  std::string h = header_dict;
  const size_t pre = major == 1 ? 10 : 12;
  while ((pre + h.size() + 1) % 64 != 0) h += ' ';
  h += '\n';
  std::vector<uint8_t> b = {0x93, 'N', 'U', 'M', 'P', 'Y', static_cast<uint8_t>(major), 0};
  const auto n = static_cast<uint32_t>(h.size());
  b.push_back(static_cast<uint8_t>(n));
  b.push_back(static_cast<uint8_t>(n >> 8));
  if (major != 1) {
    b.push_back(static_cast<uint8_t>(n >> 16));
    b.push_back(static_cast<uint8_t>(n >> 24));
  }
  b.insert(b.end(), h.begin(), h.end());
  b.resize(b.size() + data_bytes, 0);
  return b;
}

// fp16 arrays (the training milestones) widen exactly: normal, subnormal, zero, inf and NaN.
TEST(NpyParser, Float16WidensExactly) {
  const uint16_t halves[] = {0x3C00, 0xC000, 0x3555, 0x0001, 0x03FF,
                             0x8000, 0x7BFF, 0x7C00, 0x7E00};
  std::vector<uint8_t> b = npy("{'descr': '<f2', 'fortran_order': False, 'shape': (9,), }", 0);
  for (uint16_t h : halves) {
    b.push_back(static_cast<uint8_t>(h));
    b.push_back(static_cast<uint8_t>(h >> 8));
  }
  NpyArray a;
  std::string err;
  ASSERT_EQ(parse_npy(b.data(), b.size(), &a, &err), Status::kOk) << err;
  EXPECT_EQ(a.dtype, NpyDType::kFloat16);
  std::vector<float> v;
  ASSERT_EQ(npy_to_float(a, &v, &err), Status::kOk) << err;
  ASSERT_EQ(v.size(), 9u);
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_EQ(v[1], -2.0f);
  EXPECT_EQ(v[2], 0.333251953125f);           // 0x3555
  EXPECT_EQ(v[3], std::ldexp(1.0f, -24));     // smallest subnormal
  EXPECT_EQ(v[4], std::ldexp(1023.0f, -24));  // largest subnormal
  EXPECT_EQ(v[5], 0.0f);
  EXPECT_TRUE(std::signbit(v[5]));
  EXPECT_EQ(v[6], 65504.0f);
  EXPECT_TRUE(std::isinf(v[7]));
  EXPECT_TRUE(std::isnan(v[8]));
}

TEST(NpyParser, HeadersAndRejections) {
  NpyArray a;
  std::string err;
  auto p = [&](const std::vector<uint8_t>& b) { return parse_npy(b.data(), b.size(), &a, &err); };
  for (int major : {1, 2, 3}) {
    ASSERT_EQ(p(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }", 24, major)),
              Status::kOk)
        << err;
    EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  }
  ASSERT_EQ(p(npy("{'descr': '<i8', 'fortran_order': False, 'shape': (5,), }", 40)), Status::kOk);
  EXPECT_EQ(a.dtype, NpyDType::kInt64);
  ASSERT_EQ(p(npy("{\"shape\": (), \"fortran_order\": False, \"descr\": \"|u1\"}", 1)), Status::kOk)
      << err;
  EXPECT_TRUE(a.shape.empty());

  EXPECT_EQ(p(npy("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", 48)),
            Status::kUnsupported);
  EXPECT_NE(err.find("fortran_order=True arrays are not supported"), std::string::npos) << err;
  EXPECT_EQ(p(npy("{'descr': '>f4', 'fortran_order': False, 'shape': (5,), }", 20)),
            Status::kUnsupported);
  EXPECT_NE(err.find("big-endian dtype '>f4' is not supported"), std::string::npos) << err;
  EXPECT_EQ(p(npy("{'descr': '<U3', 'fortran_order': False, 'shape': (1,), }", 12)),
            Status::kUnsupported);
  EXPECT_NE(err.find("unsupported dtype '<U3'"), std::string::npos) << err;
  EXPECT_EQ(p(npy("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (1,), }", 4)),
            Status::kUnsupported);
  EXPECT_NE(err.find("structured"), std::string::npos) << err;
  EXPECT_EQ(p(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }", 20)),
            Status::kModelCorrupt);
  EXPECT_NE(err.find("array data is truncated: 20 bytes for 6 elements of <f4"), std::string::npos)
      << err;
  EXPECT_EQ(p(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", 12)),
            Status::kModelCorrupt);
  EXPECT_NE(err.find("4 trailing bytes"), std::string::npos) << err;
  EXPECT_EQ(p(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999, "
                  "99999999999, 99999999999), }",
                  0)),
            Status::kModelCorrupt);
  EXPECT_EQ(p(npy("{'descr': '<f4', 'shape': (2,), }", 8)), Status::kModelCorrupt);
  EXPECT_NE(err.find("missing descr, fortran_order or shape"), std::string::npos) << err;
  EXPECT_EQ(p(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), 'x': 1}", 8)),
            Status::kModelCorrupt);
  EXPECT_NE(err.find("unexpected key 'x'"), std::string::npos) << err;
  std::vector<uint8_t> b = npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", 8);
  b[6] = 4;
  EXPECT_EQ(p(b), Status::kUnsupported);
  EXPECT_NE(err.find("unsupported .npy format version 4.0"), std::string::npos) << err;
  b[0] = 0;
  EXPECT_EQ(p(b), Status::kModelCorrupt);
  EXPECT_NE(err.find("bad magic"), std::string::npos) << err;
  // Every truncation of a valid header is rejected.
  b = npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", 8);
  for (size_t n = 0; n < b.size(); ++n) EXPECT_NE(parse_npy(b.data(), n, &a, &err), Status::kOk);
}

std::string golden_dir() { return std::string(DEEPTAM_SOURCE_DIR) + "/tests/golden/fixtures"; }

TEST(NpzReader, GoldenFixtures) {
  if (!fs::is_directory(golden_dir())) GTEST_SKIP() << "no " << golden_dir();
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(golden_dir())) {
    if (e.path().extension() != ".npz") continue;
    SCOPED_TRACE(e.path().string());
    ++files;
    NpzFile f;
    std::string err;
    ASSERT_EQ(read_npz(e.path().string(), &f, &err), Status::kOk) << err;
    ASSERT_FALSE(f.names.empty());
    size_t weights = 0;
    for (const std::string& name : f.names) {
      const NpyArray& a = *f.find(name);
      EXPECT_EQ(a.bytes.size(), static_cast<size_t>(a.num_elements()) * npy_dtype_size(a.dtype));
      if (name == "meta/config_json") {
        EXPECT_EQ(a.dtype, NpyDType::kUInt8);
        ASSERT_FALSE(a.bytes.empty());
        EXPECT_EQ(a.bytes.front(), '{');
        EXPECT_EQ(a.bytes.back(), '}');
        continue;
      }
      EXPECT_EQ(a.dtype, NpyDType::kFloat32) << name;  // the fixture README: all float32
      weights += name.rfind("net_", 0) == 0;
      std::vector<float> v;
      ASSERT_EQ(f.get_float(name, &v, nullptr, &err), Status::kOk) << err;
      for (float x : v) ASSERT_TRUE(std::isfinite(x)) << name;
    }
    EXPECT_GT(weights, 0u);
  }
  EXPECT_GE(files, 1u);
  // Shapes and sums from tests/golden/fixtures/README.md and numpy.
  const std::string path = golden_dir() + "/tracking_level1.npz";
  if (!fs::exists(path)) return;
  NpzFile f;
  std::string err;
  ASSERT_EQ(read_npz(path, &f, &err), Status::kOk) << err;
  EXPECT_EQ(f.names.size(), 96u);
  EXPECT_EQ(f.find("inputs/flow_input")->shape, (std::vector<int64_t>{1, 14, 60, 80}));
  EXPECT_EQ(f.find("inputs/depth_input")->shape, (std::vector<int64_t>{1, 2, 60, 80}));
  EXPECT_EQ(f.find("outputs/motion_fc1")->shape, (std::vector<int64_t>{1, 192}));
  EXPECT_EQ(f.find("outputs/predict_motion")->shape, (std::vector<int64_t>{1, 6}));
  EXPECT_EQ(f.find("net_F1/flowdepth/conv0y/kernel")->shape, (std::vector<int64_t>{3, 1, 14, 3}));
  std::vector<float> v;
  ASSERT_EQ(f.get_float("net_F1/flowdepth/conv0y/kernel", &v, nullptr, &err), Status::kOk);
  double sum = 0.0;
  for (float x : v) sum += static_cast<double>(x);
  EXPECT_NEAR(sum, 1.4032947552623227, 1e-9);
  ASSERT_EQ(f.get_float("inputs/flow_input", &v, nullptr, &err), Status::kOk);
  sum = 0.0;
  for (float x : v) sum += static_cast<double>(x);
  EXPECT_NEAR(sum, 11071.094220817089, 1e-6);
}

TEST(NpzReader, MissingFile) {
  NpzFile f;
  std::string err;
  EXPECT_EQ(read_npz("/nonexistent/x.npz", &f, &err), Status::kInvalidArgument);
  EXPECT_NE(err.find("cannot open '/nonexistent/x.npz'"), std::string::npos) << err;
}

// Round trip through numpy: the script writes arrays whose values follow a formula the test
// recomputes (x[i] = (i % 97) * 0.25 - 12, exact in every dtype used).
const char kScript[] = R"PY(
import sys, zipfile, io, numpy as np
from numpy.lib import format as npf
out = sys.argv[1]
def val(n, dt): return ((np.arange(n) % 97) * 0.25 - 12).astype(dt)
arrs = {
  'big/f4': val(300000, np.float32).reshape(500, 600),
  'f8': val(1000, np.float64).reshape(10, 10, 10),
  'i4': (np.arange(77, dtype=np.int32) - 30).reshape(7, 11),
  'i8': np.arange(5, dtype=np.int64) * (1 << 35),
  'u1': np.arange(256, dtype=np.uint8),
  'i1': (np.arange(256) - 128).astype(np.int8),
  'scalar': np.float64(-0.75),
  'zero': np.zeros((3, 0, 2), np.float32),
}
np.savez(out + '/stored.npz', **arrs)
np.savez_compressed(out + '/compressed.npz', **arrs)
# Header versions 2.0 and 3.0, written into a zip by hand.
with zipfile.ZipFile(out + '/versions.npz', 'w', zipfile.ZIP_DEFLATED) as z:
  for v in [(1, 0), (2, 0), (3, 0)]:
    b = io.BytesIO(); npf.write_array(b, val(12, np.float32).reshape(3, 4), version=v)
    z.writestr('v%d.npy' % v[0], b.getvalue())
np.savez(out + '/fortran.npz', a=np.asfortranarray(val(6, np.float32).reshape(2, 3)))
np.savez(out + '/bigendian.npz', a=val(6, '>f4'))
np.savez(out + '/unicode.npz', a=np.array(['x', 'yz']))
)PY";

bool have_numpy() { return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0; }

TEST(NpzReader, NumpyRoundTrip) {
  if (!have_numpy()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  const fs::path dir = fs::temp_directory_path() / ("deeptam_npz_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string script = (dir / "make.py").string();
  { std::ofstream(script) << kScript; }
  ASSERT_EQ(std::system(("/usr/bin/python3 " + script + " " + dir.string()).c_str()), 0);
  auto val = [](size_t i) { return static_cast<double>(i % 97) * 0.25 - 12.0; };
  for (const char* name : {"stored.npz", "compressed.npz"}) {
    SCOPED_TRACE(name);
    NpzFile f;
    std::string err;
    ASSERT_EQ(read_npz((dir / name).string(), &f, &err), Status::kOk) << err;
    EXPECT_EQ(f.names.size(), 8u);
    std::vector<float> v;
    std::vector<int64_t> shape;
    ASSERT_EQ(f.get_float("big/f4", &v, &shape, &err), Status::kOk) << err;
    EXPECT_EQ(shape, (std::vector<int64_t>{500, 600}));
    ASSERT_EQ(v.size(), 300000u);
    for (size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<float>(val(i))) << i;
    const NpyArray& f8 = *f.find("f8");
    EXPECT_EQ(f8.shape, (std::vector<int64_t>{10, 10, 10}));
    const std::vector<double> d = values_of<double>(f8);
    for (size_t i = 0; i < d.size(); ++i) ASSERT_EQ(d[i], val(i));
    ASSERT_EQ(f.get_float("f8", &v, nullptr, &err), Status::kOk);
    EXPECT_EQ(v[5], static_cast<float>(val(5)));
    const std::vector<int32_t> i4 = values_of<int32_t>(*f.find("i4"));
    ASSERT_EQ(i4.size(), 77u);
    EXPECT_EQ(i4[0], -30);
    EXPECT_EQ(i4[76], 46);
    EXPECT_EQ(values_of<int64_t>(*f.find("i8"))[4], int64_t{4} << 35);
    EXPECT_EQ(f.find("u1")->bytes[200], 200);
    EXPECT_EQ(values_of<int8_t>(*f.find("i1"))[0], -128);
    ASSERT_EQ(f.get_float("scalar", &v, &shape, &err), Status::kOk);
    EXPECT_EQ(v, (std::vector<float>{-0.75f}));
    EXPECT_EQ(f.find("zero")->shape, (std::vector<int64_t>{3, 0, 2}));
    EXPECT_EQ(f.find("zero")->num_elements(), 0);
  }
  {
    NpzFile f;
    std::string err;
    ASSERT_EQ(read_npz((dir / "versions.npz").string(), &f, &err), Status::kOk) << err;
    for (const char* n : {"v1", "v2", "v3"}) {
      std::vector<float> v;
      std::vector<int64_t> shape;
      ASSERT_EQ(f.get_float(n, &v, &shape, &err), Status::kOk) << err;
      EXPECT_EQ(shape, (std::vector<int64_t>{3, 4}));
      EXPECT_EQ(v[11], static_cast<float>(val(11)));
    }
  }
  const std::pair<const char*, const char*> rejected[] = {
      {"fortran.npz", "array 'a': fortran_order=True arrays are not supported"},
      {"bigendian.npz", "array 'a': big-endian dtype '>f4' is not supported"},
      {"unicode.npz", "array 'a': unsupported dtype '<U2'"},
  };
  for (const auto& [name, msg] : rejected) {
    NpzFile f;
    std::string err;
    EXPECT_EQ(read_npz((dir / name).string(), &f, &err), Status::kUnsupported) << name;
    EXPECT_NE(err.find(msg), std::string::npos) << err;
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace quant
}  // namespace deeptam
