// Small, valid .dtq models built with DtqWriter, and helpers to parse, patch and rebuild them.
// Used by the format tests, the fuzz seed generator and by other tests that need a model.
#ifndef DEEPTAM_TESTS_SUPPORT_MODEL_FIXTURES_H_
#define DEEPTAM_TESTS_SUPPORT_MODEL_FIXTURES_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "deeptam/model.h"
#include "quant/dtq_writer.h"

namespace deeptam {
namespace test {

/// The tiny multi-op graph as a writer, so tests can change it before serializing:
///   x [1,8,8,3] -> conv0 3x3 s1 SAME lrelu -> y0 [1,8,8,4]
///               -> conv1 3x3 s2 SAME relu  -> y1 [1,4,4,8]
///               -> tconv2 4x4 s2 (pad_top/left 1) -> y2 [1,8,8,4]
///   add3(y0, y2) -> y3;  concat4(y3, y0) -> y4 [1,8,8,8];  fc5(y4, channel-major) -> out
///   [1,1,1,10]
/// s8: s8 activations, per-channel s8 weights, s32 bias and requant tables. f32: all float.
quant::DtqWriter make_tiny_conv_writer_s8();
quant::DtqWriter make_tiny_conv_writer_f32();
/// Serialized versions of the writers above (about 9 KB and 30 KB).
std::vector<uint8_t> make_tiny_conv_model_s8();
std::vector<uint8_t> make_tiny_conv_model_f32();
/// The smallest valid model: one f32 reshape [1,2,2,1] -> [1,4] (about 0.7 KB).
std::vector<uint8_t> make_minimal_model();

/// Bytes copied into 64-byte aligned storage (ModelView::parse needs an aligned blob).
class AlignedBlob {
 public:
  AlignedBlob() = default;
  explicit AlignedBlob(const std::vector<uint8_t>& bytes) { assign(bytes.data(), bytes.size()); }
  AlignedBlob(const void* p, size_t n) { assign(p, n); }
  void assign(const void* p, size_t n);
  uint8_t* data() { return storage_.data() + pad_; }
  const uint8_t* data() const { return storage_.data() + pad_; }
  size_t size() const { return size_; }

 private:
  std::vector<uint8_t> storage_;
  size_t pad_ = 0;
  size_t size_ = 0;
};

/// Parses `bytes` (copied into aligned storage kept in `*storage`).
Status parse_bytes(const std::vector<uint8_t>& bytes, AlignedBlob* storage, ModelView* out,
                   ErrorInfo* err = nullptr);

/// A writer holding exactly the model's tensors, ops, IO and metadata; serializing it reproduces
/// a file written by DtqWriter bit for bit.
quant::DtqWriter writer_from_model(const ModelView& model);

/// Recomputes every section CRC, the section-table CRC and the header CRC of a (patched) blob, so
/// tests can reach the checks behind the CRCs. Tolerates garbage (skips out-of-range sections).
void fix_crcs(std::vector<uint8_t>* blob);

/// Absolute file offset of the first section of `kind` (dtq::SectionKind value), or 0.
uint64_t section_offset(const std::vector<uint8_t>& blob, uint32_t kind);

}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_MODEL_FIXTURES_H_
