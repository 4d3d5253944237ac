// libFuzzer target: ModelView::parse on arbitrary bytes must never crash, hang or read outside
// the blob; accepted models must be safe to walk through every accessor.
// Built with DEEPTAM_BUILD_FUZZERS=ON (clang): -fsanitize=fuzzer,address,undefined.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "deeptam/model.h"
#include "lib/core/dtq_format.h"

namespace {

volatile uint64_t g_sink;  // keeps the accessor walk from being optimized away

void walk(const deeptam::ModelView& m) {
  uint64_t acc = 0;
  for (int32_t i = 0; i < m.num_tensors(); ++i) {
    const deeptam::TensorInfo t = m.tensor(i);
    acc += std::strlen(t.name);
    acc += static_cast<uint64_t>(t.elements());
    for (int32_t k = 0; k < t.quant.count; ++k) {
      float s;
      std::memcpy(&s, &t.quant.scale[k], sizeof s);
      acc += static_cast<uint64_t>(s > 0.0f) + static_cast<uint64_t>(t.quant.zero_point[k]);
    }
    if (t.is_constant && t.data_bytes > 0) {
      const uint8_t* d = static_cast<const uint8_t*>(t.data);
      acc += d[0] + d[t.data_bytes - 1];
    }
    const deeptam::TensorView v = t.view();
    acc += static_cast<uint64_t>(v.elements());
    if (i < 64) acc += static_cast<uint64_t>(m.find_tensor(t.name));
  }
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const deeptam::OpInfo o = m.op(i);
    acc += std::strlen(o.name) + static_cast<uint64_t>(o.type);
    for (int32_t k = 0; k < o.num_inputs; ++k) acc += std::strlen(m.tensor(o.inputs[k]).name);
    for (int32_t k = 0; k < o.num_outputs; ++k) acc += std::strlen(m.tensor(o.outputs[k]).name);
  }
  for (int32_t i = 0; i < m.num_inputs(); ++i) acc += static_cast<uint64_t>(m.input(i));
  for (int32_t i = 0; i < m.num_outputs(); ++i) acc += static_cast<uint64_t>(m.output(i));
  for (int32_t i = 0; i < m.num_meta() && i < 64; ++i) {  // meta_at is O(i)
    const char* k = nullptr;
    const char* v = nullptr;
    m.meta_at(i, &k, &v);
    acc += std::strlen(k) + std::strlen(v);
    if (m.meta(k) == nullptr) std::abort();  // a listed key must be found
  }
  g_sink = acc;
}

// Recomputes the section, section-table and header CRCs in place (where the table is in range), so
// mutations reach the checks behind the CRCs instead of all dying at the first CRC compare.
void fix_crcs(uint8_t* b, size_t size) {
  using deeptam::dtq::FileHeader;
  using deeptam::dtq::SectionEntry;
  if (size < sizeof(FileHeader)) return;
  FileHeader h;
  std::memcpy(&h, b, sizeof h);
  const uint64_t count = h.section_count;
  if (count <= deeptam::dtq::kMaxSections && sizeof h + count * sizeof(SectionEntry) <= size) {
    for (uint64_t i = 0; i < count; ++i) {
      SectionEntry s;
      uint8_t* at = b + sizeof h + i * sizeof s;
      std::memcpy(&s, at, sizeof s);
      if (s.offset <= size && s.bytes <= size - s.offset) {
        s.crc32 = deeptam::dtq::crc32(b + s.offset, static_cast<size_t>(s.bytes));
        std::memcpy(at, &s, sizeof s);
      }
    }
    h.section_table_crc32 =
        deeptam::dtq::crc32(b + sizeof h, static_cast<size_t>(count * sizeof(SectionEntry)));
  }
  std::memcpy(b, &h, sizeof h);
  h.header_crc32 = deeptam::dtq::crc32(b, 36);
  std::memcpy(b, &h, sizeof h);
}

void parse_one(const void* blob, size_t size) {
  deeptam::ModelView m;
  deeptam::ErrorInfo err;
  const deeptam::Status s = deeptam::ModelView::parse(blob, size, &m, &err);
  if (s == deeptam::Status::kOk) {
    walk(m);
  } else if (err.message()[0] == '\0' || err.status() != s) {
    std::abort();  // every rejection carries a message
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Exactly `size` bytes at a 64-byte aligned address, so ASan flags any read past the end.
  void* blob = nullptr;
  if (posix_memalign(&blob, 64, size > 0 ? size : 1) != 0) return 0;
  if (size > 0) std::memcpy(blob, data, size);
  parse_one(blob, size);  // as given: exercises the CRC checks
  fix_crcs(static_cast<uint8_t*>(blob), size);
  parse_one(blob, size);  // CRCs made consistent: exercises every check behind them
  std::free(blob);
  return 0;
}
