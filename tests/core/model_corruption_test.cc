// Hostile .dtq bytes: every truncation, every single-bit flip, and oversized fields are rejected
// without reading outside the blob (run under ASan/UBSan in build/format-asan).
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "deeptam/model.h"
#include "lib/core/dtq_format.h"
#include "tests/support/model_fixtures.h"

namespace deeptam {
namespace {

using dtq::SectionKind;
using test::AlignedBlob;
using test::parse_bytes;

constexpr uint64_t kMax64 = std::numeric_limits<uint64_t>::max();

template <typename T>
void write_at(std::vector<uint8_t>* b, uint64_t off, const T& v) {
  std::memcpy(b->data() + off, &v, sizeof v);
}

uint64_t sec(const std::vector<uint8_t>& b, SectionKind k) {
  return test::section_offset(b, static_cast<uint32_t>(k));
}

// Byte offset of field `field` of section-table entry of kind `k`.
uint64_t section_entry(const std::vector<uint8_t>& b, SectionKind k) {
  dtq::FileHeader h;
  std::memcpy(&h, b.data(), sizeof h);
  for (uint32_t i = 0; i < h.section_count; ++i) {
    dtq::SectionEntry s;
    const uint64_t at = sizeof h + uint64_t{i} * sizeof s;
    std::memcpy(&s, b.data() + at, sizeof s);
    if (s.kind == static_cast<uint32_t>(k)) return at;
  }
  return 0;
}

// Applies `patch`, fixes all CRCs and expects kModelCorrupt with `needle` in the message.
template <typename Patch>
void expect_rejected(const std::vector<uint8_t>& good, Patch patch, const char* needle) {
  std::vector<uint8_t> b = good;
  patch(&b);
  test::fix_crcs(&b);
  AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  EXPECT_EQ(parse_bytes(b, &blob, &m, &err), Status::kModelCorrupt) << needle;
  EXPECT_NE(std::strstr(err.message(), needle), nullptr)
      << "message: '" << err.message() << "', expected to contain '" << needle << "'";
}

TEST(ModelCorruption, EveryTruncationIsRejected) {
  for (const std::vector<uint8_t>& good :
       {test::make_tiny_conv_model_s8(), test::make_minimal_model()}) {
    for (size_t len = 0; len < good.size(); ++len) {
      AlignedBlob blob(good.data(), len);
      ModelView m;
      ErrorInfo err;
      ASSERT_NE(ModelView::parse(blob.data(), len, &m, &err), Status::kOk) << "length " << len;
      ASSERT_NE(err.message()[0], '\0');
    }
  }
}

TEST(ModelCorruption, EverySingleBitFlipIsRejected) {
  for (const std::vector<uint8_t>& good :
       {test::make_tiny_conv_model_s8(), test::make_minimal_model()}) {
    AlignedBlob blob(good);
    ModelView m;
    ASSERT_EQ(ModelView::parse(blob.data(), blob.size(), &m), Status::kOk);
    for (size_t i = 0; i < good.size(); ++i) {
      for (int bit = 0; bit < 8; ++bit) {
        blob.data()[i] = static_cast<uint8_t>(good[i] ^ (1u << bit));
        ErrorInfo err;
        ASSERT_NE(ModelView::parse(blob.data(), blob.size(), &m, &err), Status::kOk)
            << "byte " << i << " bit " << bit;
      }
      blob.data()[i] = good[i];
    }
  }
}

// Flips behind the CRCs (CRCs recomputed): the result may be valid (a weight changed) or not;
// either way nothing may crash or read out of bounds, and accepted models stay consistent.
TEST(ModelCorruption, BitFlipsBehindValidCrcsNeverCrash) {
  const std::vector<uint8_t> good = test::make_tiny_conv_model_s8();
  const uint64_t data = sec(good, SectionKind::kData);
  int accepted = 0, rejected = 0;
  for (size_t i = 0; i < good.size() && i < data; ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<uint8_t> b = good;
      b[i] = static_cast<uint8_t>(b[i] ^ (1u << bit));
      test::fix_crcs(&b);
      AlignedBlob blob;
      ModelView m;
      ErrorInfo err;
      if (parse_bytes(b, &blob, &m, &err) == Status::kOk) {
        ++accepted;
        for (int32_t t = 0; t < m.num_tensors(); ++t) {
          const TensorInfo ti = m.tensor(t);
          ASSERT_LE(std::strlen(ti.name), b.size());
          if (ti.is_constant) {
            ASSERT_GE(static_cast<const uint8_t*>(ti.data), m.blob());
            ASSERT_LE(static_cast<const uint8_t*>(ti.data) + ti.data_bytes,
                      m.blob() + m.blob_bytes());
          }
        }
        for (int32_t k = 0; k < m.num_meta(); ++k) {
          const char* key = nullptr;
          const char* value = nullptr;
          m.meta_at(k, &key, &value);
          ASSERT_EQ(m.meta(key) != nullptr, true);
        }
      } else {
        ++rejected;
        ASSERT_TRUE(err.status() == Status::kModelCorrupt || err.status() == Status::kModelVersion);
        ASSERT_NE(err.message()[0], '\0') << "byte " << i << " bit " << bit;
      }
    }
  }
  EXPECT_GT(rejected, 0);
  RecordProperty("accepted", accepted);
}

TEST(ModelCorruption, OversizedHeaderAndSectionFieldsAreRejected) {
  const std::vector<uint8_t> g = test::make_tiny_conv_model_s8();
  expect_rejected(
      g, [](std::vector<uint8_t>* b) { write_at<uint32_t>(b, 24, 0xFFFFFFFFu); },
      "header: section_count 4294967295 outside [1, 16]");
  expect_rejected(
      g, [](std::vector<uint8_t>* b) { write_at<uint64_t>(b, 16, kMax64); },
      "header: file_bytes 18446744073709551615 does not match");
  expect_rejected(
      g, [](std::vector<uint8_t>* b) { write_at<uint32_t>(b, 12, 65); }, "header: header_bytes 65");
  expect_rejected(
      g, [](std::vector<uint8_t>* b) { (*b)[50] = 1; }, "header: reserved");
  expect_rejected(
      g, [](std::vector<uint8_t>* b) { write_at<uint32_t>(b, 28, 1); }, "header: flags");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint64_t>(b, section_entry(g, SectionKind::kTensors) + 8, kMax64 - 63);
      },
      "section TENSORS: [0xffffffffffffffc0, +");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint64_t>(b, section_entry(g, SectionKind::kData) + 16, kMax64);
      },
      "section DATA: [0x");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint64_t>(b, section_entry(g, SectionKind::kOps) + 8,
                           sec(g, SectionKind::kOps) + 4);
      },
      "section OPS: offset 0x");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, section_entry(g, SectionKind::kTensors) + 4, 0xFFFFFFFFu);
      },
      "section TENSORS: count 4294967295 outside");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, section_entry(g, SectionKind::kOps) + 4, 5);
      },
      "section OPS: 768 bytes for 5 records");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, section_entry(g, SectionKind::kIo), 42);
      },
      "section 5: unknown kind 42");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, section_entry(g, SectionKind::kIo),
                           static_cast<uint32_t>(SectionKind::kOps));
      },
      "duplicate OPS section");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        // OPS pointed at the TENSORS bytes: overlap.
        write_at<uint64_t>(b, section_entry(g, SectionKind::kOps) + 8,
                           sec(g, SectionKind::kTensors));
      },
      "overlaps");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, section_entry(g, SectionKind::kMeta) + 4, 2);
      },
      "META: 3 pairs present but count is 2");
}

TEST(ModelCorruption, OversizedTensorFieldsAreRejected) {
  const std::vector<uint8_t> g = test::make_tiny_conv_model_s8();
  const uint64_t t0 = sec(g, SectionKind::kTensors);  // tensor 0: "x", s8 activation [1,8,8,3]
  AlignedBlob blob;
  ModelView m;
  ASSERT_EQ(parse_bytes(g, &blob, &m), Status::kOk);
  const uint64_t tk =
      t0 + static_cast<uint64_t>(m.find_tensor("conv0y/kernel")) * sizeof(dtq::TensorRecord);
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        for (int d = 0; d < 4; ++d) write_at<int32_t>(b, t0 + 16 + 4 * d, 0x7FFFFFFF);
      },
      "tensor 'x': element count exceeds 2147483648");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<int32_t>(b, t0 + 20, -8); },
      "tensor 'x': dims[1] = -8 (must be >= 1)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, t0, 0xFFFFFFFFu); },
      "tensor 0: name_offset 0xffffffff outside STRINGS");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 4] = 9; }, "tensor 'x': invalid dtype 9");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 5] = 5; }, "tensor 'x': rank 5 > 4");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 6] = 7; }, "tensor 'x': invalid role 7");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 5] = 2; },
      "tensor 'x': dims[2] = 8 beyond rank 2 (must be 1)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, t0 + 8, 0xFFFFFFFFu); },
      "tensor 'x': quant_count 4294967295");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, t0 + 12, 0xFFFFFFFCu); },
      "tensor 'x': quant params [0xfffffffc, +8) outside QUANT");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, t0 + 12, 2); },
      "tensor 'x': quant offset 0x2 not 4-byte aligned");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 7] = 4; }, "tensor 'x': quant_axis 4 >= rank 4");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        const uint64_t q = sec(g, SectionKind::kQuant);  // x's scale, then zero point
        write_at<float>(b, q, -1.0f);
      },
      "tensor 'x': scale[0] = -1 (must be finite and > 0)");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<float>(b, sec(g, SectionKind::kQuant), std::numeric_limits<float>::infinity());
      },
      "tensor 'x': scale[0] = inf");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) { write_at<int32_t>(b, sec(g, SectionKind::kQuant) + 4, 128); },
      "tensor 'x': zero_point[0] = 128 outside [-128, 127] for s8");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint64_t>(b, t0 + 32, 64); },
      "tensor 'x': activation with data");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint64_t>(b, tk + 32, ~uint64_t{63}); },
      "tensor 'conv0y/kernel': data [0xffffffffffffffc0, +108) outside the DATA section");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint64_t>(b, tk + 40, ~uint64_t{0}); },
      "tensor 'conv0y/kernel': data_bytes 18446744073709551615 (expected 108 elements x 1 = 108)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, t0 + 52, 1); },
      "tensor 'x': flags 0x1");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 60] = 1; }, "tensor 'x': reserved");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[t0 + 8] = 0; },
      "tensor 'x': s8 activation without quantization parameters");
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        (*b)[t0 + 8] = 0;
        (*b)[t0 + 7] = 1;
      },
      "tensor 'x': quant_axis/quant_offset set without quant params");
}

TEST(ModelCorruption, OversizedOpAndIoFieldsAreRejected) {
  const std::vector<uint8_t> g = test::make_tiny_conv_model_s8();
  const uint64_t o0 = sec(g, SectionKind::kOps);
  const uint64_t io = sec(g, SectionKind::kIo);
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint16_t>(b, o0, 0xFFFF); },
      "op 0: invalid type 65535");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, o0 + 4, 0xFFFFFFF0u); },
      "op 0: name_offset 0xfffffff0 outside STRINGS");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[o0 + 2] = 200; },
      "op 0 'conv0y' (conv2d): num_inputs 200 > 8");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[o0 + 3] = 0; },
      "op 0 'conv0y' (conv2d): num_outputs 0 outside [1, 2]");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, o0 + 8, 0xFFFFFFFFu); },
      "op 0 'conv0y' (conv2d): inputs[0] = 4294967295 out of range");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, o0 + 8 + 4 * 7, 3); },
      "op 0 'conv0y' (conv2d): inputs[7] = 3 beyond num_inputs (must be 0)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, o0 + 44, 1); },
      "op 0 'conv0y' (conv2d): outputs[1] = 1 beyond num_outputs (must be 0)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<int32_t>(b, o0 + 48 + 4 * 15, 1); },
      "op 0 'conv0y' (conv2d): attrs[15] = 1 (unused, must be 0)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<int32_t>(b, o0 + 48, 0x7FFFFFFF); },
      "op 0 'conv0y' (conv2d): output dims [1,8,8,4] do not match computed [1,1,8,4]");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[o0 + 120] = 1; }, "op 0 'conv0y' (conv2d): reserved");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, io, 0xFFFFFFFFu); },
      "IO: num_inputs 4294967295 > 64");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, io + 4, 0); },
      "IO: num_outputs 0 outside [1, 64]");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, io + 4, 2); },
      "IO: 16 bytes for 1 inputs and 2 outputs (expected 20)");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, io + 8, 0x7FFFFFFFu); },
      "IO: input 0: tensor id 2147483647 out of range");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, io + 8, 1); },
      "IO: input 0: tensor 'conv0y/kernel' is a constant");
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { write_at<uint32_t>(b, io + 12, 0); },
      "IO: output 0: tensor 'x' is also a graph input");
}

TEST(ModelCorruption, StringsAndMetaMustBeTerminated) {
  const std::vector<uint8_t> g = test::make_minimal_model();
  // Overwrite the terminator of the last string ("flat") with a letter.
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        const uint64_t s = sec(g, SectionKind::kStrings);
        // strings: "x\0y\0flat\0"
        (*b)[s + 8] = 'X';
      },
      "op 0: name_offset 0x4 outside STRINGS or not NUL-terminated");
  const std::vector<uint8_t> t = test::make_tiny_conv_model_s8();
  expect_rejected(
      t,
      [&](std::vector<uint8_t>* b) {
        const uint64_t entry = section_entry(t, SectionKind::kMeta);
        dtq::SectionEntry s;
        std::memcpy(&s, b->data() + entry, sizeof s);
        (*b)[s.offset + s.bytes - 1] = 'Z';  // last value loses its NUL
      },
      "META: pair 2: value not NUL-terminated");
  expect_rejected(
      t,
      [&](std::vector<uint8_t>* b) {
        (*b)[sec(t, SectionKind::kMeta)] = 0;  // empty first key
      },
      "META: pair 0: empty key");
}

TEST(ModelCorruption, PaddingAndTrailingBytesAreChecked) {
  const std::vector<uint8_t> g = test::make_tiny_conv_model_s8();
  // The byte right after the section table (before META) is padding.
  expect_rejected(
      g, [&](std::vector<uint8_t>* b) { (*b)[64 + 7 * 32] = 1; },
      "padding before section META not zero");
  std::vector<uint8_t> longer = g;
  longer.resize(g.size() + 64, 0);
  write_at<uint64_t>(&longer, 16, longer.size());
  test::fix_crcs(&longer);
  AlignedBlob blob;
  ModelView m;
  EXPECT_EQ(parse_bytes(longer, &blob, &m), Status::kOk);  // zero tail is tolerated
  longer.back() = 1;
  ErrorInfo err;
  EXPECT_EQ(parse_bytes(longer, &blob, &m, &err), Status::kModelCorrupt);
  EXPECT_NE(std::strstr(err.message(), "trailing bytes"), nullptr) << err.message();
}

TEST(ModelCorruption, MissingRequiredSection) {
  const std::vector<uint8_t> g = test::make_tiny_conv_model_s8();
  // Drop the last table entry (DATA): constants then have no DATA section.
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, 24, 6);
        std::memset(b->data() + 64 + 6 * 32, 0, 32);
      },
      "");
  // IO is required.
  expect_rejected(
      g,
      [&](std::vector<uint8_t>* b) {
        write_at<uint32_t>(b, section_entry(g, SectionKind::kIo), 8);  // unknown kind
      },
      "unknown kind 8");
}

}  // namespace
}  // namespace deeptam
