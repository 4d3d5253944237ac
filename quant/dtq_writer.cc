// DtqWriter: serializes tensors, ops and metadata into the .dtq v1 layout (lib/core/dtq_format.h,
// docs/model-format.md). Output bytes are a pure function of the calls made: no timestamps, no
// uninitialized padding, sections always in the same order.
#include "quant/dtq_writer.h"

#include <cstdio>
#include <cstring>
#include <map>

#include "host/io/durable_file.h"
#include "lib/core/dtq_format.h"

namespace deeptam {
namespace quant {
namespace {

using dtq::FileHeader;
using dtq::OpRecord;
using dtq::SectionEntry;
using dtq::SectionKind;
using dtq::TensorRecord;

Status fail(std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return Status::kInvalidArgument;
}

size_t align_up(size_t v, size_t a) { return (v + a - 1) / a * a; }

template <typename T>
void append(std::vector<uint8_t>* out, const T& v) {
  const size_t at = out->size();
  out->resize(at + sizeof v);
  std::memcpy(out->data() + at, &v, sizeof v);
}

bool valid_text(const std::string& s) { return s.find('\0') == std::string::npos; }

}  // namespace

int32_t DtqWriter::add_activation(const std::string& name, DType dtype, std::vector<int32_t> dims,
                                  QuantSpec quant) {
  tensors_.push_back(Tensor{name, dtype, std::move(dims), std::move(quant), false, {}, 0});
  return static_cast<int32_t>(tensors_.size() - 1);
}

int32_t DtqWriter::add_constant(const std::string& name, DType dtype, std::vector<int32_t> dims,
                                std::vector<uint8_t> bytes, QuantSpec quant, uint32_t packing) {
  tensors_.push_back(
      Tensor{name, dtype, std::move(dims), std::move(quant), true, std::move(bytes), packing});
  return static_cast<int32_t>(tensors_.size() - 1);
}

int32_t DtqWriter::add_constant_f32(const std::string& name, std::vector<int32_t> dims,
                                    const std::vector<float>& values, QuantSpec quant) {
  std::vector<uint8_t> bytes(values.size() * sizeof(float));
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return add_constant(name, DType::kF32, std::move(dims), std::move(bytes), std::move(quant));
}

int32_t DtqWriter::add_constant_s32(const std::string& name, std::vector<int32_t> dims,
                                    const std::vector<int32_t>& values) {
  std::vector<uint8_t> bytes(values.size() * sizeof(int32_t));
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return add_constant(name, DType::kS32, std::move(dims), std::move(bytes));
}

int32_t DtqWriter::add_constant_s8(const std::string& name, std::vector<int32_t> dims,
                                   const std::vector<int8_t>& values, QuantSpec quant) {
  std::vector<uint8_t> bytes(values.size());
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return add_constant(name, DType::kS8, std::move(dims), std::move(bytes), std::move(quant));
}

void DtqWriter::add_op(OpType type, const std::string& name, std::vector<int32_t> inputs,
                       std::vector<int32_t> outputs, std::vector<int32_t> attrs) {
  ops_.push_back(Op{type, name, std::move(inputs), std::move(outputs), std::move(attrs)});
}

void DtqWriter::set_meta(const std::string& key, const std::string& value) {
  for (auto& kv : meta_) {
    if (kv.first == key) {
      kv.second = value;
      return;
    }
  }
  meta_.emplace_back(key, value);
}

Status DtqWriter::serialize(std::vector<uint8_t>* out, std::string* error) const {
  if (out == nullptr) return fail(error, "serialize: out is null");
  const int64_t num_tensors = static_cast<int64_t>(tensors_.size());
  if (num_tensors > static_cast<int64_t>(dtq::kMaxTensors)) {
    return fail(error, "too many tensors: " + std::to_string(num_tensors));
  }
  if (ops_.size() > dtq::kMaxOps)
    return fail(error, "too many ops: " + std::to_string(ops_.size()));
  const auto valid_id = [&](int32_t id) { return id >= 0 && id < num_tensors; };

  // STRINGS: each distinct name once, in first-use order (tensors, then ops).
  std::vector<uint8_t> strings;
  std::map<std::string, uint32_t> string_at;
  const auto intern = [&](const std::string& s) -> uint32_t {
    const auto it = string_at.find(s);
    if (it != string_at.end()) return it->second;
    const uint32_t at = static_cast<uint32_t>(strings.size());
    strings.insert(strings.end(), s.begin(), s.end());
    strings.push_back(0);
    string_at.emplace(s, at);
    return at;
  };

  std::vector<TensorRecord> trecs(tensors_.size());
  std::vector<uint8_t> quant;
  std::vector<const Tensor*> constants;
  for (size_t i = 0; i < tensors_.size(); ++i) {
    const Tensor& t = tensors_[i];
    const std::string where = "tensor " + std::to_string(i) + " '" + t.name + "': ";
    if (t.name.empty() || !valid_text(t.name))
      return fail(error, where + "empty name or NUL in name");
    const size_t dsize = dtype_size(t.dtype);
    if (dsize == 0) return fail(error, where + "invalid dtype");
    if (t.dims.size() > static_cast<size_t>(kMaxRank)) return fail(error, where + "rank > 4");
    int64_t elements = 1;
    for (int32_t d : t.dims) {
      if (d < 1) return fail(error, where + "dims must be >= 1");
      elements *= d;
      if (elements > dtq::kMaxTensorElements) return fail(error, where + "too many elements");
    }
    TensorRecord& r = trecs[i];
    std::memset(&r, 0, sizeof r);
    r.name_offset = intern(t.name);
    r.dtype = static_cast<uint8_t>(t.dtype);
    r.rank = static_cast<uint8_t>(t.dims.size());
    r.role = static_cast<uint8_t>(t.constant ? dtq::TensorRole::kConstant
                                             : dtq::TensorRole::kActivation);
    for (int d = 0; d < kMaxRank; ++d) {
      r.dims[d] = d < static_cast<int>(t.dims.size()) ? t.dims[static_cast<size_t>(d)] : 1;
    }
    const size_t qn = t.quant.scale.size();
    if (qn != t.quant.zero_point.size())
      return fail(error, where + "scale/zero_point sizes differ");
    if (qn > 0) {
      if (t.quant.axis < 0 ||
          t.quant.axis >= (t.dims.empty() ? 1 : static_cast<int32_t>(t.dims.size()))) {
        return fail(error, where + "quant axis out of range");
      }
      if (qn > 1 && static_cast<int64_t>(qn) != t.dims[static_cast<size_t>(t.quant.axis)]) {
        return fail(error, where + "per-channel quant count must equal dims[axis]");
      }
      r.quant_axis = static_cast<uint8_t>(t.quant.axis);
      r.quant_count = static_cast<uint32_t>(qn);
      r.quant_offset = static_cast<uint32_t>(quant.size());
      for (float s : t.quant.scale) append(&quant, s);
      for (int32_t z : t.quant.zero_point) append(&quant, z);
    }
    r.packing = t.packing;
    if (t.constant) {
      if (static_cast<uint64_t>(t.bytes.size()) != static_cast<uint64_t>(elements) * dsize) {
        return fail(error, where + "constant has " + std::to_string(t.bytes.size()) +
                               " bytes, shape needs " +
                               std::to_string(elements * static_cast<int64_t>(dsize)));
      }
      r.data_bytes = t.bytes.size();
      constants.push_back(&t);
    } else if (t.packing != 0) {
      return fail(error, where + "activations cannot be packed");
    }
  }

  std::vector<OpRecord> orecs(ops_.size());
  for (size_t i = 0; i < ops_.size(); ++i) {
    const Op& op = ops_[i];
    const std::string where = "op " + std::to_string(i) + " '" + op.name + "': ";
    if (op.type == OpType::kInvalid || op.type >= OpType::kCount)
      return fail(error, where + "invalid type");
    if (!valid_text(op.name)) return fail(error, where + "NUL in name");
    if (op.inputs.size() > static_cast<size_t>(kMaxOpInputs))
      return fail(error, where + "too many inputs");
    if (op.outputs.empty() || op.outputs.size() > static_cast<size_t>(kMaxOpOutputs)) {
      return fail(error, where + "needs 1 or 2 outputs");
    }
    if (op.attrs.size() > static_cast<size_t>(kMaxOpAttrs)) {
      return fail(error, where + "more than " + std::to_string(kMaxOpAttrs) + " attrs");
    }
    OpRecord& r = orecs[i];
    std::memset(&r, 0, sizeof r);
    r.type = static_cast<uint16_t>(op.type);
    r.num_inputs = static_cast<uint8_t>(op.inputs.size());
    r.num_outputs = static_cast<uint8_t>(op.outputs.size());
    r.name_offset = intern(op.name);
    for (size_t k = 0; k < op.inputs.size(); ++k) {
      if (!valid_id(op.inputs[k])) return fail(error, where + "input id out of range");
      r.inputs[k] = static_cast<uint32_t>(op.inputs[k]);
    }
    for (size_t k = 0; k < op.outputs.size(); ++k) {
      if (!valid_id(op.outputs[k])) return fail(error, where + "output id out of range");
      r.outputs[k] = static_cast<uint32_t>(op.outputs[k]);
    }
    for (size_t k = 0; k < op.attrs.size(); ++k) r.attrs[k] = op.attrs[k];
  }

  std::vector<uint8_t> io;
  append(&io, static_cast<uint32_t>(inputs_.size()));
  append(&io, static_cast<uint32_t>(outputs_.size()));
  for (int32_t id : inputs_) {
    if (!valid_id(id)) return fail(error, "graph input id out of range");
    append(&io, static_cast<uint32_t>(id));
  }
  for (int32_t id : outputs_) {
    if (!valid_id(id)) return fail(error, "graph output id out of range");
    append(&io, static_cast<uint32_t>(id));
  }

  std::vector<uint8_t> meta;
  for (const auto& kv : meta_) {
    if (kv.first.empty() || !valid_text(kv.first) || !valid_text(kv.second)) {
      return fail(error, "meta key '" + kv.first + "': empty key or NUL in key/value");
    }
    meta.insert(meta.end(), kv.first.begin(), kv.first.end());
    meta.push_back(0);
    meta.insert(meta.end(), kv.second.begin(), kv.second.end());
    meta.push_back(0);
  }

  // Fixed section order: small tables first, DATA (the bulk, mapped in place) last.
  struct Sec {
    SectionKind kind;
    uint32_t count;
    size_t bytes;
    uint64_t offset;
  };
  Sec secs[] = {
      {SectionKind::kMeta, static_cast<uint32_t>(meta_.size()), meta.size(), 0},
      {SectionKind::kStrings, 0, strings.size(), 0},
      {SectionKind::kTensors, static_cast<uint32_t>(trecs.size()),
       trecs.size() * sizeof(TensorRecord), 0},
      {SectionKind::kOps, static_cast<uint32_t>(orecs.size()), orecs.size() * sizeof(OpRecord), 0},
      {SectionKind::kQuant, 0, quant.size(), 0},
      {SectionKind::kIo, 0, io.size(), 0},
      {SectionKind::kData, 0, 0, 0},
  };
  constexpr size_t kNumSecs = sizeof secs / sizeof secs[0];
  size_t pos = sizeof(FileHeader) + kNumSecs * sizeof(SectionEntry);
  for (Sec& s : secs) {
    pos = align_up(pos, dtq::kSectionAlignment);
    s.offset = pos;
    if (s.kind == SectionKind::kData) {
      size_t rel = 0;
      size_t ci = 0;
      for (size_t i = 0; i < tensors_.size(); ++i) {
        if (!tensors_[i].constant) continue;
        rel = align_up(rel, dtq::kDataAlignment);
        trecs[i].data_offset = pos + rel;
        rel += constants[ci++]->bytes.size();
      }
      s.bytes = rel;
    }
    pos += s.bytes;
  }
  const size_t file_bytes = pos;

  std::vector<uint8_t> file(file_bytes, 0);
  const auto put = [&](uint64_t at, const void* p, size_t n) {
    if (n > 0) std::memcpy(file.data() + at, p, n);
  };
  SectionEntry table[kNumSecs];
  std::memset(table, 0, sizeof table);
  for (size_t k = 0; k < kNumSecs; ++k) {
    const Sec& s = secs[k];
    switch (s.kind) {
      case SectionKind::kMeta:
        put(s.offset, meta.data(), meta.size());
        break;
      case SectionKind::kStrings:
        put(s.offset, strings.data(), strings.size());
        break;
      case SectionKind::kTensors:
        put(s.offset, trecs.data(), s.bytes);
        break;
      case SectionKind::kOps:
        put(s.offset, orecs.data(), s.bytes);
        break;
      case SectionKind::kQuant:
        put(s.offset, quant.data(), quant.size());
        break;
      case SectionKind::kIo:
        put(s.offset, io.data(), io.size());
        break;
      case SectionKind::kData:
        for (size_t i = 0; i < tensors_.size(); ++i) {
          if (tensors_[i].constant)
            put(trecs[i].data_offset, tensors_[i].bytes.data(), tensors_[i].bytes.size());
        }
        break;
    }
    table[k].kind = static_cast<uint32_t>(s.kind);
    table[k].count = s.count;
    table[k].offset = s.offset;
    table[k].bytes = s.bytes;
    table[k].crc32 = dtq::crc32(file.data() + s.offset, s.bytes);
  }
  put(sizeof(FileHeader), table, sizeof table);

  FileHeader h;
  std::memset(&h, 0, sizeof h);
  std::memcpy(h.magic, dtq::kMagic, sizeof h.magic);
  h.version_major = dtq::kVersionMajor;
  h.version_minor = dtq::kVersionMinor;
  h.header_bytes = sizeof(FileHeader);
  h.file_bytes = file_bytes;
  h.section_count = static_cast<uint32_t>(kNumSecs);
  h.section_table_crc32 = dtq::crc32(table, sizeof table);
  std::memcpy(file.data(), &h, sizeof h);
  h.header_crc32 = dtq::crc32(file.data(), 36);  // all fields before header_crc32
  std::memcpy(file.data(), &h, sizeof h);
  *out = std::move(file);
  return Status::kOk;
}

Status DtqWriter::write_file(const std::string& path, std::string* error) const {
  std::vector<uint8_t> bytes;
  DEEPTAM_RETURN_IF_ERROR(serialize(&bytes, error));
  std::string why;
  if (io::write_file_atomic(path, bytes.data(), bytes.size(), &why) != Status::kOk) {
    if (error != nullptr) *error = why;
    return Status::kDeviceError;
  }
  return Status::kOk;
}

}  // namespace quant
}  // namespace deeptam
