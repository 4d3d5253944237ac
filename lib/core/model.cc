// ModelView: validation and zero-copy access of .dtq blobs (layout: lib/core/dtq_format.h, prose:
// docs/model-format.md). Every record is memcpy'd out of the blob before use; nothing is cast in
// place, and every offset is checked against the blob size before it is dereferenced.
#include "deeptam/model.h"

#include <cmath>
#include <cstdint>
#include <cstring>

#include "lib/core/dtq_format.h"
#include "lib/core/op_validate.h"

namespace deeptam {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              ".dtq records are read with memcpy: little-endian hosts only");
static_assert(sizeof(float) == 4, "IEEE-754 binary32 required");

namespace {

using dtq::FileHeader;
using dtq::OpRecord;
using dtq::SectionEntry;
using dtq::SectionKind;
using dtq::TensorRecord;

// Graph IO is small in practice; the bound keeps the IO cross-checks linear in the op count.
constexpr uint32_t kMaxGraphInputs = 64;
constexpr uint32_t kMaxGraphOutputs = 64;
constexpr int kNumKinds = 8;            // SectionKind values 1..7
constexpr size_t kHeaderCrcBytes = 36;  // FileHeader bytes [0, 36) are covered by header_crc32

const char* section_name(uint32_t kind) {
  switch (static_cast<SectionKind>(kind)) {
    case SectionKind::kMeta:
      return "META";
    case SectionKind::kStrings:
      return "STRINGS";
    case SectionKind::kTensors:
      return "TENSORS";
    case SectionKind::kOps:
      return "OPS";
    case SectionKind::kQuant:
      return "QUANT";
    case SectionKind::kData:
      return "DATA";
    case SectionKind::kIo:
      return "IO";
  }
  return "?";
}

template <typename T>
T load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// [off, off + len) inside [0, size), without overflow.
bool in_bounds(uint64_t off, uint64_t len, uint64_t size) {
  return off <= size && len <= size - off;
}

bool all_zero(const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

unsigned long long ull(uint64_t v) { return static_cast<unsigned long long>(v); }

TensorRecord tensor_record(const uint8_t* tensors, int32_t i) {
  return load<TensorRecord>(tensors + static_cast<size_t>(i) * sizeof(TensorRecord));
}

OpRecord op_record(const uint8_t* ops, int32_t i) {
  return load<OpRecord>(ops + static_cast<size_t>(i) * sizeof(OpRecord));
}

// Fixed-size bitset over tensor ids (8 KiB on the stack; lib/ has no heap).
class TensorBits {
 public:
  TensorBits() { std::memset(words_, 0, sizeof words_); }
  void set(uint32_t i) { words_[i >> 6] |= uint64_t{1} << (i & 63u); }
  bool test(uint32_t i) const { return (words_[i >> 6] >> (i & 63u)) & 1u; }
  uint64_t* words() { return words_; }

 private:
  uint64_t words_[dtq::kMaxTensors / 64];
};

}  // namespace

TensorView TensorInfo::view() const {
  TensorView v;
  v.data = const_cast<void*>(data);
  v.dtype = dtype;
  int32_t d[kMaxRank] = {1, 1, 1, 1};
  for (int i = 0; i < rank && i < kMaxRank; ++i) d[kMaxRank - rank + i] = dims[i];
  v.n = d[0];
  v.h = d[1];
  v.w = d[2];
  v.c = d[3];
  v.pixel_stride = v.c;
  v.quant = quant;
  return v;
}

TensorInfo ModelView::tensor(int32_t index) const {
  const TensorRecord r = tensor_record(tensors_, index);
  TensorInfo t;
  t.name = reinterpret_cast<const char*>(strings_ + r.name_offset);
  t.dtype = static_cast<DType>(r.dtype);
  t.rank = r.rank;
  for (int i = 0; i < kMaxRank; ++i) t.dims[i] = r.dims[i];
  if (r.quant_count > 0) {
    // QUANT starts 64-aligned in a 64-aligned blob and quant_offset is 4-aligned: the arrays
    // are properly aligned for float / int32 access.
    t.quant.scale = reinterpret_cast<const float*>(quant_ + r.quant_offset);
    t.quant.zero_point =
        reinterpret_cast<const int32_t*>(quant_ + r.quant_offset + 4u * r.quant_count);
    t.quant.count = static_cast<int32_t>(r.quant_count);
    t.quant.axis = r.quant_axis;
  }
  t.is_constant = r.role == static_cast<uint8_t>(dtq::TensorRole::kConstant);
  if (t.is_constant) {
    t.data = blob_ + r.data_offset;
    t.data_bytes = static_cast<size_t>(r.data_bytes);
  }
  t.packing = r.packing;
  return t;
}

int32_t ModelView::find_tensor(const char* name) const {
  if (name == nullptr) return -1;
  for (int32_t i = 0; i < num_tensors_; ++i) {
    const TensorRecord r = tensor_record(tensors_, i);
    if (std::strcmp(reinterpret_cast<const char*>(strings_ + r.name_offset), name) == 0) return i;
  }
  return -1;
}

OpInfo ModelView::op(int32_t index) const {
  const OpRecord r = op_record(ops_, index);
  OpInfo o;
  o.type = static_cast<OpType>(r.type);
  o.name = reinterpret_cast<const char*>(strings_ + r.name_offset);
  o.num_inputs = r.num_inputs;
  o.num_outputs = r.num_outputs;
  for (int i = 0; i < kMaxOpInputs; ++i) o.inputs[i] = static_cast<int32_t>(r.inputs[i]);
  for (int i = 0; i < kMaxOpOutputs; ++i) o.outputs[i] = static_cast<int32_t>(r.outputs[i]);
  for (int i = 0; i < kMaxOpAttrs; ++i) o.attrs[i] = r.attrs[i];
  return o;
}

int32_t ModelView::input(int32_t i) const {
  return static_cast<int32_t>(load<uint32_t>(io_ + 8 + 4 * static_cast<size_t>(i)));
}

int32_t ModelView::output(int32_t i) const {
  return static_cast<int32_t>(load<uint32_t>(io_ + 8 + 4 * static_cast<size_t>(num_inputs_ + i)));
}

void ModelView::meta_at(int32_t i, const char** key, const char** value) const {
  const char* p = reinterpret_cast<const char*>(meta_);
  for (int32_t k = 0; k < i; ++k) {
    p += std::strlen(p) + 1;  // key
    p += std::strlen(p) + 1;  // value
  }
  if (key != nullptr) *key = p;
  if (value != nullptr) *value = p + std::strlen(p) + 1;
}

const char* ModelView::meta(const char* key) const {
  if (key == nullptr) return nullptr;
  const char* p = reinterpret_cast<const char*>(meta_);
  for (int32_t k = 0; k < num_meta_; ++k) {
    const char* v = p + std::strlen(p) + 1;
    if (std::strcmp(p, key) == 0) return v;
    p = v + std::strlen(v) + 1;
  }
  return nullptr;
}

namespace internal {

// All checks of one parse; `m` is filled section by section as it is validated.
class ModelParser {
 public:
  ModelParser(const uint8_t* b, size_t size, ErrorInfo* e) : b_(b), size_(size), e_(e) {}

  Status run(ModelView* m);

 private:
  Status header_and_sections();
  Status header();
  Status section_table(size_t table_end, SectionEntry* entries);
  Status section_layout(size_t table_end, SectionEntry* entries);
  Status section_counts();
  Status meta(ModelView* m);
  Status tensors(const ModelView& m);
  Status io(const ModelView& m);
  Status ops(const ModelView& m);
  Status quant(const TensorRecord& r, const char* name);

  bool name_ok(uint32_t off) const {
    return off < strings_bytes_ && std::memchr(strings_ + off, 0, strings_bytes_ - off) != nullptr;
  }
  const char* str(uint32_t off) const { return reinterpret_cast<const char*>(strings_ + off); }
  const SectionEntry* section(SectionKind k) const {
    const int i = static_cast<int>(k);
    return present_[i] ? &by_kind_[i] : nullptr;
  }
  const uint8_t* section_ptr(SectionKind k) const {
    const SectionEntry* s = section(k);
    return s != nullptr ? b_ + s->offset : nullptr;
  }
  size_t section_bytes(SectionKind k) const {
    const SectionEntry* s = section(k);
    return s != nullptr ? static_cast<size_t>(s->bytes) : 0;
  }

  const uint8_t* b_;
  size_t size_;
  ErrorInfo* e_;
  FileHeader h_{};
  SectionEntry by_kind_[kNumKinds] = {};
  bool present_[kNumKinds] = {};
  const uint8_t* strings_ = nullptr;
  size_t strings_bytes_ = 0;
  const uint8_t* quant_ = nullptr;
  size_t quant_bytes_ = 0;
};

Status ModelParser::header_and_sections() {
  DEEPTAM_RETURN_IF_ERROR(header());
  const size_t table_end = sizeof(FileHeader) + size_t{h_.section_count} * sizeof(SectionEntry);
  SectionEntry entries[dtq::kMaxSections];
  DEEPTAM_RETURN_IF_ERROR(section_table(table_end, entries));
  DEEPTAM_RETURN_IF_ERROR(section_layout(table_end, entries));
  DEEPTAM_RETURN_IF_ERROR(section_counts());
  strings_ = section_ptr(SectionKind::kStrings);
  strings_bytes_ = section_bytes(SectionKind::kStrings);
  quant_ = section_ptr(SectionKind::kQuant);
  quant_bytes_ = section_bytes(SectionKind::kQuant);
  return Status::kOk;
}

// The fixed header: magic, version, CRC, sizes, flags, section count.
Status ModelParser::header() {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  if (size_ < sizeof(FileHeader)) {
    return e_->set(kCorrupt, "file too small: %zu bytes (the header alone is %zu)", size_,
                   sizeof(FileHeader));
  }
  h_ = load<FileHeader>(b_);
  if (std::memcmp(h_.magic, dtq::kMagic, sizeof h_.magic) != 0) {
    return e_->set(kCorrupt, "header: bad magic (not a .dtq file)");
  }
  if (h_.version_major != dtq::kVersionMajor) {
    return e_->set(Status::kModelVersion, "version %u.%u not supported (this reader: %u.x)",
                   h_.version_major, h_.version_minor, dtq::kVersionMajor);
  }
  const uint32_t hcrc = dtq::crc32(b_, kHeaderCrcBytes);
  if (hcrc != h_.header_crc32) {
    return e_->set(kCorrupt, "header: CRC mismatch (stored 0x%08x, computed 0x%08x)",
                   h_.header_crc32, hcrc);
  }
  if (h_.header_bytes != sizeof(FileHeader)) {
    return e_->set(kCorrupt, "header: header_bytes %u (expected %zu)", h_.header_bytes,
                   sizeof(FileHeader));
  }
  if (h_.file_bytes != size_) {
    return e_->set(kCorrupt, "header: file_bytes %llu does not match the blob size %zu",
                   ull(h_.file_bytes), size_);
  }
  if (h_.flags != 0) return e_->set(kCorrupt, "header: flags 0x%x (must be 0)", h_.flags);
  if (!all_zero(h_.reserved, sizeof h_.reserved)) {
    return e_->set(kCorrupt, "header: reserved bytes not 0");
  }
  if (h_.section_count == 0 || h_.section_count > dtq::kMaxSections) {
    return e_->set(kCorrupt, "header: section_count %u outside [1, %u]", h_.section_count,
                   dtq::kMaxSections);
  }
  return Status::kOk;
}

// The section table: its CRC and each entry's kind, alignment and bounds.
Status ModelParser::section_table(size_t table_end, SectionEntry* entries) {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  const size_t table_bytes = size_t{h_.section_count} * sizeof(SectionEntry);
  if (table_end > size_) {
    return e_->set(kCorrupt, "section table (%u entries) extends past the end of the file",
                   h_.section_count);
  }
  const uint32_t tcrc = dtq::crc32(b_ + sizeof(FileHeader), table_bytes);
  if (tcrc != h_.section_table_crc32) {
    return e_->set(kCorrupt, "section table: CRC mismatch (stored 0x%08x, computed 0x%08x)",
                   h_.section_table_crc32, tcrc);
  }

  for (uint32_t i = 0; i < h_.section_count; ++i) {
    const SectionEntry s = load<SectionEntry>(b_ + sizeof(FileHeader) + i * sizeof(SectionEntry));
    entries[i] = s;
    if (s.kind < 1 || s.kind >= kNumKinds) {
      return e_->set(kCorrupt, "section %u: unknown kind %u", i, s.kind);
    }
    const char* nm = section_name(s.kind);
    if (present_[s.kind]) return e_->set(kCorrupt, "section %u: duplicate %s section", i, nm);
    if (s.reserved != 0) return e_->set(kCorrupt, "section %s: reserved word not 0", nm);
    if (s.offset % dtq::kSectionAlignment != 0) {
      return e_->set(kCorrupt, "section %s: offset 0x%llx not %u-byte aligned", nm, ull(s.offset),
                     dtq::kSectionAlignment);
    }
    if (s.offset < table_end) {
      return e_->set(kCorrupt, "section %s: offset 0x%llx overlaps the header or section table", nm,
                     ull(s.offset));
    }
    if (!in_bounds(s.offset, s.bytes, size_)) {
      return e_->set(kCorrupt,
                     "section %s: [0x%llx, +%llu) extends past the end of the file (%zu bytes)", nm,
                     ull(s.offset), ull(s.bytes), size_);
    }
    present_[s.kind] = true;
    by_kind_[s.kind] = s;
  }
  return Status::kOk;
}

// Sections in offset order: no overlaps, zero gaps and tail, and each section's CRC.
Status ModelParser::section_layout(size_t table_end, SectionEntry* entries) {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  // Sort by offset (at most 16 entries), then check overlaps and that the gaps are zero: CRCs
  // cover the sections, so zero gaps make every byte of the file checked.
  for (uint32_t i = 1; i < h_.section_count; ++i) {
    for (uint32_t j = i; j > 0 && entries[j].offset < entries[j - 1].offset; --j) {
      const SectionEntry t = entries[j];
      entries[j] = entries[j - 1];
      entries[j - 1] = t;
    }
  }
  size_t pos = table_end;
  const char* prev = "section table";
  for (uint32_t i = 0; i < h_.section_count; ++i) {
    const SectionEntry& s = entries[i];
    if (s.bytes == 0) continue;  // empty sections occupy nothing
    if (s.offset < pos) {
      return e_->set(kCorrupt, "section %s overlaps %s", section_name(s.kind), prev);
    }
    if (!all_zero(b_ + pos, static_cast<size_t>(s.offset) - pos)) {
      return e_->set(kCorrupt, "padding before section %s not zero", section_name(s.kind));
    }
    pos = static_cast<size_t>(s.offset + s.bytes);
    prev = section_name(s.kind);
  }
  if (!all_zero(b_ + pos, size_ - pos)) {
    return e_->set(kCorrupt, "trailing bytes after section %s not zero", prev);
  }
  for (int k = 1; k < kNumKinds; ++k) {
    if (!present_[k]) continue;
    const SectionEntry& s = by_kind_[k];
    const uint32_t c = dtq::crc32(b_ + s.offset, static_cast<size_t>(s.bytes));
    if (c != s.crc32) {
      return e_->set(kCorrupt, "section %s: CRC mismatch (stored 0x%08x, computed 0x%08x)",
                     section_name(s.kind), s.crc32, c);
    }
  }
  return Status::kOk;
}

// The required sections, and each section's record count against its size.
Status ModelParser::section_counts() {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  const SectionKind required[] = {SectionKind::kStrings, SectionKind::kTensors, SectionKind::kOps,
                                  SectionKind::kIo};
  for (SectionKind k : required) {
    if (section(k) == nullptr) {
      return e_->set(kCorrupt, "missing %s section", section_name(static_cast<uint32_t>(k)));
    }
  }
  for (int k = 1; k < kNumKinds; ++k) {
    if (!present_[k]) continue;
    const SectionEntry& s = by_kind_[k];
    const char* nm = section_name(s.kind);
    switch (static_cast<SectionKind>(k)) {
      case SectionKind::kTensors:
        if (s.count < 1 || s.count > dtq::kMaxTensors) {
          return e_->set(kCorrupt, "section TENSORS: count %u outside [1, %u]", s.count,
                         dtq::kMaxTensors);
        }
        if (s.bytes != uint64_t{s.count} * sizeof(TensorRecord)) {
          return e_->set(kCorrupt, "section TENSORS: %llu bytes for %u records (expected %llu)",
                         ull(s.bytes), s.count, ull(uint64_t{s.count} * sizeof(TensorRecord)));
        }
        break;
      case SectionKind::kOps:
        if (s.count < 1 || s.count > dtq::kMaxOps) {
          return e_->set(kCorrupt, "section OPS: count %u outside [1, %u]", s.count, dtq::kMaxOps);
        }
        if (s.bytes != uint64_t{s.count} * sizeof(OpRecord)) {
          return e_->set(kCorrupt, "section OPS: %llu bytes for %u records (expected %llu)",
                         ull(s.bytes), s.count, ull(uint64_t{s.count} * sizeof(OpRecord)));
        }
        break;
      case SectionKind::kMeta:
        if (s.count > s.bytes / 2) {
          return e_->set(kCorrupt, "section META: count %u too large for %llu bytes", s.count,
                         ull(s.bytes));
        }
        break;
      case SectionKind::kQuant:
        if (s.bytes % 4 != 0) {
          return e_->set(kCorrupt, "section QUANT: size %llu not a multiple of 4", ull(s.bytes));
        }
        if (s.count != 0) return e_->set(kCorrupt, "section %s: count %u (must be 0)", nm, s.count);
        break;
      default:
        if (s.count != 0) return e_->set(kCorrupt, "section %s: count %u (must be 0)", nm, s.count);
        break;
    }
  }
  return Status::kOk;
}

Status ModelParser::meta(ModelView* m) {
  const SectionEntry* s = section(SectionKind::kMeta);
  if (s == nullptr) return Status::kOk;
  const uint8_t* p = b_ + s->offset;
  const size_t n = static_cast<size_t>(s->bytes);
  size_t pos = 0;
  uint32_t pairs = 0;
  while (pos < n) {
    const void* kend = std::memchr(p + pos, 0, n - pos);
    if (kend == nullptr)
      return e_->set(Status::kModelCorrupt, "META: pair %u: key not NUL-terminated", pairs);
    const size_t klen = static_cast<size_t>(static_cast<const uint8_t*>(kend) - (p + pos));
    if (klen == 0) return e_->set(Status::kModelCorrupt, "META: pair %u: empty key", pairs);
    pos += klen + 1;
    const void* vend = pos < n ? std::memchr(p + pos, 0, n - pos) : nullptr;
    if (vend == nullptr) {
      return e_->set(Status::kModelCorrupt, "META: pair %u: value not NUL-terminated", pairs);
    }
    pos = static_cast<size_t>(static_cast<const uint8_t*>(vend) - p) + 1;
    ++pairs;
  }
  if (pairs != s->count) {
    return e_->set(Status::kModelCorrupt, "META: %u pairs present but count is %u", pairs,
                   s->count);
  }
  m->meta_ = p;
  m->meta_bytes_ = n;
  m->num_meta_ = static_cast<int32_t>(pairs);
  return Status::kOk;
}

Status ModelParser::quant(const TensorRecord& r, const char* name) {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  const DType dt = static_cast<DType>(r.dtype);
  if (r.quant_count == 0) {
    if (r.quant_axis != 0 || r.quant_offset != 0) {
      return e_->set(kCorrupt, "tensor '%.64s': quant_axis/quant_offset set without quant params",
                     name);
    }
    return Status::kOk;
  }
  if (dt == DType::kF32) {
    return e_->set(kCorrupt, "tensor '%.64s': f32 tensor with quantization parameters", name);
  }
  if (r.quant_count == 1) {
    if (r.quant_axis >= (r.rank > 0 ? r.rank : 1)) {
      return e_->set(kCorrupt, "tensor '%.64s': quant_axis %u >= rank %u", name, r.quant_axis,
                     r.rank);
    }
  } else {
    if (r.quant_axis >= r.rank) {
      return e_->set(kCorrupt, "tensor '%.64s': quant_axis %u >= rank %u", name, r.quant_axis,
                     r.rank);
    }
    const int32_t d = r.dims[r.quant_axis];
    if (static_cast<int64_t>(r.quant_count) != d) {
      return e_->set(kCorrupt, "tensor '%.64s': quant_count %u (expected 0, 1 or dims[%u] = %d)",
                     name, r.quant_count, r.quant_axis, d);
    }
  }
  if (r.quant_offset % 4 != 0) {
    return e_->set(kCorrupt, "tensor '%.64s': quant offset 0x%x not 4-byte aligned", name,
                   r.quant_offset);
  }
  const uint64_t qbytes = uint64_t{r.quant_count} * 8;
  if (!in_bounds(r.quant_offset, qbytes, quant_bytes_)) {
    return e_->set(kCorrupt, "tensor '%.64s': quant params [0x%x, +%llu) outside QUANT (%zu bytes)",
                   name, r.quant_offset, ull(qbytes), quant_bytes_);
  }
  const uint8_t* q = quant_ + r.quant_offset;
  int32_t lo = 0, hi = 0;
  if (dt == DType::kS8) {
    lo = -128;
    hi = 127;
  } else if (dt == DType::kU8) {
    lo = 0;
    hi = 255;
  }
  for (uint32_t i = 0; i < r.quant_count; ++i) {
    const float s = load<float>(q + 4 * i);
    if (!(std::isfinite(s) && s > 0.0f)) {
      return e_->set(kCorrupt, "tensor '%.64s': scale[%u] = %g (must be finite and > 0)", name, i,
                     static_cast<double>(s));
    }
    const int32_t zp = load<int32_t>(q + 4 * (r.quant_count + i));
    if (zp < lo || zp > hi) {
      return e_->set(kCorrupt, "tensor '%.64s': zero_point[%u] = %d outside [%d, %d] for %s", name,
                     i, zp, lo, hi, dtype_name(dt));
    }
  }
  return Status::kOk;
}

Status ModelParser::tensors(const ModelView& m) {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  const SectionEntry* data = section(SectionKind::kData);
  for (int32_t i = 0; i < m.num_tensors_; ++i) {
    const TensorRecord r = tensor_record(m.tensors_, i);
    if (!name_ok(r.name_offset)) {
      return e_->set(kCorrupt, "tensor %d: name_offset 0x%x outside STRINGS or not NUL-terminated",
                     i, r.name_offset);
    }
    const char* nm = str(r.name_offset);
    if (nm[0] == '\0') return e_->set(kCorrupt, "tensor %d: empty name", i);
    const DType dt = static_cast<DType>(r.dtype);
    if (dtype_size(dt) == 0)
      return e_->set(kCorrupt, "tensor '%.64s': invalid dtype %u", nm, r.dtype);
    if (r.rank > kMaxRank)
      return e_->set(kCorrupt, "tensor '%.64s': rank %u > %d", nm, r.rank, kMaxRank);
    int64_t elements = 1;
    for (int d = 0; d < kMaxRank; ++d) {
      if (d < r.rank) {
        if (r.dims[d] < 1) {
          return e_->set(kCorrupt, "tensor '%.64s': dims[%d] = %d (must be >= 1)", nm, d,
                         r.dims[d]);
        }
        elements *= r.dims[d];  // <= 2^31 * (2^31 - 1): no overflow
        if (elements > dtq::kMaxTensorElements) {
          return e_->set(kCorrupt, "tensor '%.64s': element count exceeds %lld", nm,
                         static_cast<long long>(dtq::kMaxTensorElements));
        }
      } else if (r.dims[d] != 1) {
        return e_->set(kCorrupt, "tensor '%.64s': dims[%d] = %d beyond rank %u (must be 1)", nm, d,
                       r.dims[d], r.rank);
      }
    }
    if (r.role > 1) return e_->set(kCorrupt, "tensor '%.64s': invalid role %u", nm, r.role);
    if (r.flags != 0)
      return e_->set(kCorrupt, "tensor '%.64s': flags 0x%x (must be 0)", nm, r.flags);
    if (!all_zero(r.reserved, sizeof r.reserved)) {
      return e_->set(kCorrupt, "tensor '%.64s': reserved bytes not 0", nm);
    }
    DEEPTAM_RETURN_IF_ERROR(quant(r, nm));
    const uint64_t expect_bytes = static_cast<uint64_t>(elements) * dtype_size(dt);
    if (r.role == static_cast<uint8_t>(dtq::TensorRole::kConstant)) {
      if (r.data_offset % dtq::kDataAlignment != 0) {
        return e_->set(kCorrupt, "tensor '%.64s': data offset 0x%llx not %u-byte aligned", nm,
                       ull(r.data_offset), dtq::kDataAlignment);
      }
      if (r.data_bytes != expect_bytes) {
        return e_->set(
            kCorrupt, "tensor '%.64s': data_bytes %llu (expected %lld elements x %zu = %llu)", nm,
            ull(r.data_bytes), static_cast<long long>(elements), dtype_size(dt), ull(expect_bytes));
      }
      if (data == nullptr) {
        return e_->set(kCorrupt, "tensor '%.64s': constant but the file has no DATA section", nm);
      }
      if (r.data_offset < data->offset ||
          !in_bounds(r.data_offset - data->offset, r.data_bytes, data->bytes)) {
        return e_->set(
            kCorrupt,
            "tensor '%.64s': data [0x%llx, +%llu) outside the DATA section [0x%llx, 0x%llx)", nm,
            ull(r.data_offset), ull(r.data_bytes), ull(data->offset),
            ull(data->offset + data->bytes));
      }
    } else {
      if (r.data_offset != 0 || r.data_bytes != 0) {
        return e_->set(kCorrupt, "tensor '%.64s': activation with data (offset 0x%llx, %llu bytes)",
                       nm, ull(r.data_offset), ull(r.data_bytes));
      }
      if (r.packing != 0) {
        return e_->set(kCorrupt, "tensor '%.64s': activation with packing %u (must be 0)", nm,
                       r.packing);
      }
      if ((dt == DType::kS8 || dt == DType::kU8) && r.quant_count == 0) {
        return e_->set(kCorrupt, "tensor '%.64s': %s activation without quantization parameters",
                       nm, dtype_name(dt));
      }
    }
  }
  return Status::kOk;
}

Status ModelParser::io(const ModelView& m) {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  const SectionEntry* s = section(SectionKind::kIo);
  const uint8_t* p = b_ + s->offset;
  if (s->bytes < 8) return e_->set(kCorrupt, "IO: section has %llu bytes (< 8)", ull(s->bytes));
  const uint32_t ni = load<uint32_t>(p), no = load<uint32_t>(p + 4);
  if (ni > kMaxGraphInputs) return e_->set(kCorrupt, "IO: num_inputs %u > %u", ni, kMaxGraphInputs);
  if (no < 1 || no > kMaxGraphOutputs) {
    return e_->set(kCorrupt, "IO: num_outputs %u outside [1, %u]", no, kMaxGraphOutputs);
  }
  if (s->bytes != 8 + 4 * uint64_t{ni + no}) {
    return e_->set(kCorrupt, "IO: %llu bytes for %u inputs and %u outputs (expected %llu)",
                   ull(s->bytes), ni, no, ull(8 + 4 * uint64_t{ni + no}));
  }
  for (uint32_t i = 0; i < ni + no; ++i) {
    const bool is_in = i < ni;
    const uint32_t k = is_in ? i : i - ni;
    const char* what = is_in ? "input" : "output";
    const uint32_t id = load<uint32_t>(p + 8 + 4 * i);
    if (id >= static_cast<uint32_t>(m.num_tensors_)) {
      return e_->set(kCorrupt, "IO: %s %u: tensor id %u out of range (%d tensors)", what, k, id,
                     m.num_tensors_);
    }
    const TensorRecord r = tensor_record(m.tensors_, static_cast<int32_t>(id));
    if (r.role != static_cast<uint8_t>(dtq::TensorRole::kActivation)) {
      return e_->set(kCorrupt, "IO: %s %u: tensor '%.64s' is a constant", what, k,
                     str(r.name_offset));
    }
    for (uint32_t j = is_in ? 0 : ni; j < i; ++j) {
      if (load<uint32_t>(p + 8 + 4 * j) == id) {
        return e_->set(kCorrupt, "IO: %s %u: tensor '%.64s' listed twice", what, k,
                       str(r.name_offset));
      }
    }
    if (!is_in) {
      for (uint32_t j = 0; j < ni; ++j) {
        if (load<uint32_t>(p + 8 + 4 * j) == id) {
          return e_->set(kCorrupt, "IO: output %u: tensor '%.64s' is also a graph input", k,
                         str(r.name_offset));
        }
      }
    }
  }
  return Status::kOk;
}

Status ModelParser::ops(const ModelView& m) {
  constexpr Status kCorrupt = Status::kModelCorrupt;
  TensorBits defined;  // graph inputs and outputs of ops executed so far
  for (int32_t i = 0; i < m.num_inputs(); ++i) defined.set(static_cast<uint32_t>(m.input(i)));
  const uint32_t nt = static_cast<uint32_t>(m.num_tensors_);
  for (int32_t i = 0; i < m.num_ops_; ++i) {
    const OpRecord r = op_record(m.ops_, i);
    if (r.type == 0 || r.type >= static_cast<uint16_t>(OpType::kCount)) {
      return e_->set(kCorrupt, "op %d: invalid type %u", i, r.type);
    }
    if (!name_ok(r.name_offset)) {
      return e_->set(kCorrupt, "op %d: name_offset 0x%x outside STRINGS or not NUL-terminated", i,
                     r.name_offset);
    }
    const char* nm = str(r.name_offset);
    const char* tn = op_type_name(static_cast<OpType>(r.type));
    if (r.num_inputs > kMaxOpInputs) {
      return e_->set(kCorrupt, "op %d '%.64s' (%s): num_inputs %u > %d", i, nm, tn, r.num_inputs,
                     kMaxOpInputs);
    }
    if (r.num_outputs < 1 || r.num_outputs > kMaxOpOutputs) {
      return e_->set(kCorrupt, "op %d '%.64s' (%s): num_outputs %u outside [1, %d]", i, nm, tn,
                     r.num_outputs, kMaxOpOutputs);
    }
    if (!all_zero(r.reserved, sizeof r.reserved)) {
      return e_->set(kCorrupt, "op %d '%.64s' (%s): reserved bytes not 0", i, nm, tn);
    }
    for (int k = 0; k < kMaxOpInputs; ++k) {
      const uint32_t id = r.inputs[k];
      if (k >= r.num_inputs) {
        if (id != 0) {
          return e_->set(kCorrupt,
                         "op %d '%.64s' (%s): inputs[%d] = %u beyond num_inputs (must be 0)", i, nm,
                         tn, k, id);
        }
        continue;
      }
      if (id >= nt) {
        return e_->set(kCorrupt, "op %d '%.64s' (%s): inputs[%d] = %u out of range (%u tensors)", i,
                       nm, tn, k, id, nt);
      }
      const TensorRecord t = tensor_record(m.tensors_, static_cast<int32_t>(id));
      if (t.role != static_cast<uint8_t>(dtq::TensorRole::kConstant) && !defined.test(id)) {
        return e_->set(kCorrupt,
                       "op %d '%.64s' (%s): input %d '%.64s' is not a constant, a graph input or "
                       "the output of an earlier op",
                       i, nm, tn, k, str(t.name_offset));
      }
    }
    for (int k = 0; k < kMaxOpOutputs; ++k) {
      const uint32_t id = r.outputs[k];
      if (k >= r.num_outputs) {
        if (id != 0) {
          return e_->set(kCorrupt,
                         "op %d '%.64s' (%s): outputs[%d] = %u beyond num_outputs (must be 0)", i,
                         nm, tn, k, id);
        }
        continue;
      }
      if (id >= nt) {
        return e_->set(kCorrupt, "op %d '%.64s' (%s): outputs[%d] = %u out of range (%u tensors)",
                       i, nm, tn, k, id, nt);
      }
      const TensorRecord t = tensor_record(m.tensors_, static_cast<int32_t>(id));
      const char* onm = str(t.name_offset);
      if (t.role == static_cast<uint8_t>(dtq::TensorRole::kConstant)) {
        return e_->set(kCorrupt, "op %d '%.64s' (%s): output %d writes constant '%.64s'", i, nm, tn,
                       k, onm);
      }
      if (defined.test(id)) {
        bool graph_input = false;
        for (int32_t j = 0; j < m.num_inputs(); ++j)
          graph_input |= m.input(j) == static_cast<int32_t>(id);
        return e_->set(kCorrupt,
                       graph_input
                           ? "op %d '%.64s' (%s): output %d writes graph input '%.64s'"
                           : "op %d '%.64s' (%s): output %d '%.64s' already produced earlier",
                       i, nm, tn, k, onm);
      }
      defined.set(id);
    }
    // Constants never enter `defined` (they are not op outputs or graph inputs), so their bits
    // double as the memo of already scanned requant tables.
    DEEPTAM_RETURN_IF_ERROR(internal::validate_op(m, i, m.op(i), e_, defined.words()));
  }
  for (int32_t i = 0; i < m.num_outputs(); ++i) {
    const uint32_t id = static_cast<uint32_t>(m.output(i));
    if (!defined.test(id)) {
      return e_->set(kCorrupt, "IO: output %d '%.64s' is never produced", i,
                     m.tensor(static_cast<int32_t>(id)).name);
    }
  }
  return Status::kOk;
}

Status ModelParser::run(ModelView* out) {
  DEEPTAM_RETURN_IF_ERROR(header_and_sections());
  ModelView m;
  m.blob_ = b_;
  m.blob_bytes_ = size_;
  m.version_major_ = h_.version_major;
  m.version_minor_ = h_.version_minor;
  m.strings_ = strings_;
  m.strings_bytes_ = strings_bytes_;
  m.quant_ = quant_;
  m.quant_bytes_ = quant_bytes_;
  m.tensors_ = section_ptr(SectionKind::kTensors);
  m.num_tensors_ = static_cast<int32_t>(section(SectionKind::kTensors)->count);
  m.ops_ = section_ptr(SectionKind::kOps);
  m.num_ops_ = static_cast<int32_t>(section(SectionKind::kOps)->count);
  DEEPTAM_RETURN_IF_ERROR(meta(&m));
  DEEPTAM_RETURN_IF_ERROR(tensors(m));
  DEEPTAM_RETURN_IF_ERROR(io(m));
  m.io_ = section_ptr(SectionKind::kIo);
  m.num_inputs_ = static_cast<int32_t>(load<uint32_t>(m.io_));
  m.num_outputs_ = static_cast<int32_t>(load<uint32_t>(m.io_ + 4));
  DEEPTAM_RETURN_IF_ERROR(ops(m));
  *out = m;
  return Status::kOk;
}

}  // namespace internal

Status ModelView::parse(const void* blob, size_t size, ModelView* out, ErrorInfo* err) {
  ErrorInfo local;
  ErrorInfo* e = err != nullptr ? err : &local;
  e->clear();
  if (out == nullptr) return e->set(Status::kInvalidArgument, "parse: out is null");
  if (blob == nullptr) {
    return e->set(size == 0 ? Status::kModelCorrupt : Status::kInvalidArgument,
                  "parse: blob is null (%zu bytes)", size);
  }
  if (reinterpret_cast<uintptr_t>(blob) % dtq::kDataAlignment != 0) {
    return e->set(Status::kMisaligned, "model blob at %p is not %u-byte aligned", blob,
                  dtq::kDataAlignment);
  }
  internal::ModelParser p(static_cast<const uint8_t*>(blob), size, e);
  return p.run(out);
}

}  // namespace deeptam
