// TensorFlow V2 checkpoint (tensor bundle) reader. Format references: LevelDB doc/table_format.md
// (blocks, trailers, footer), tensorflow/core/util/tensor_bundle/tensor_bundle.{h,cc} and
// tensor_bundle.proto (BundleHeaderProto, BundleEntryProto, the string-tensor layout).
#include "quant/tf_checkpoint.h"

#include <snappy.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace deeptam {
namespace quant {
namespace {

constexpr uint64_t kTableMagic = 0xdb4775248b80fb57ull;
constexpr size_t kFooterSize = 48;       // 2 BlockHandles padded to 40 bytes + 8-byte magic
constexpr size_t kBlockTrailerSize = 5;  // 1-byte compression type + 4-byte masked CRC32C
constexpr uint8_t kNoCompression = 0;
constexpr uint8_t kSnappyCompression = 1;
// A decompressed block may not exceed this; snappy cannot expand by more than ~22x anyway.
constexpr size_t kMaxBlockBytes = size_t{1} << 30;
// Sum of all tensor name lengths; real checkpoints are far below (DeepTAM: ~50 KB).
constexpr size_t kMaxNameBytes = size_t{64} << 20;

constexpr std::array<uint32_t, 256> make_crc32c_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0x82F63B78u ^ (c >> 1)) : (c >> 1);
    t[i] = c;
  }
  return t;
}
constexpr std::array<uint32_t, 256> kCrc32cTable = make_crc32c_table();

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08" PRIx32, v);
  return buf;
}

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  return out + "'";
}

Status fail(Status s, std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return s;
}

uint32_t load32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

uint64_t load64(const uint8_t* p) {
  return static_cast<uint64_t>(load32(p)) | (static_cast<uint64_t>(load32(p + 4)) << 32);
}

// Bounds-checked little-endian/varint reader over [p, end).
struct Cursor {
  const uint8_t* p;
  const uint8_t* end;
  size_t left() const { return static_cast<size_t>(end - p); }
  bool varint64(uint64_t* v) {
    uint64_t r = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p == end) return false;
      const uint8_t b = *p++;
      if (shift == 63 && (b & 0x7e) != 0) return false;  // more than 64 bits
      r |= static_cast<uint64_t>(b & 0x7f) << shift;
      if ((b & 0x80) == 0) {
        *v = r;
        return true;
      }
    }
    return false;
  }
  bool varint32(uint32_t* v) {
    uint64_t r = 0;
    const uint8_t* start = p;
    if (!varint64(&r) || r > 0xffffffffu || p - start > 5) return false;
    *v = static_cast<uint32_t>(r);
    return true;
  }
};

// ---------------------------------------------------------------- protobuf wire format

struct Field {
  uint32_t number = 0;
  uint32_t wire = 0;
  uint64_t varint = 0;            // wire 0, and wire 1/5 values
  const uint8_t* data = nullptr;  // wire 2
  size_t len = 0;
};

// Reads the next field; false with *why set on malformed input.
bool next_field(Cursor* c, Field* f, std::string* why) {
  uint64_t tag = 0;
  if (!c->varint64(&tag)) {
    *why = "truncated field tag";
    return false;
  }
  if ((tag >> 3) == 0 || (tag >> 3) > 0x1fffffff) {
    *why = "invalid field number " + std::to_string(tag >> 3);
    return false;
  }
  f->number = static_cast<uint32_t>(tag >> 3);
  f->wire = static_cast<uint32_t>(tag & 7);
  switch (f->wire) {
    case 0:
      if (!c->varint64(&f->varint)) {
        *why = "truncated varint in field " + std::to_string(f->number);
        return false;
      }
      return true;
    case 1:
      if (c->left() < 8) {
        *why = "truncated fixed64 in field " + std::to_string(f->number);
        return false;
      }
      f->varint = load64(c->p);
      c->p += 8;
      return true;
    case 2: {
      uint64_t len = 0;
      if (!c->varint64(&len) || len > c->left()) {
        *why = "length of field " + std::to_string(f->number) + " runs past the message";
        return false;
      }
      f->data = c->p;
      f->len = static_cast<size_t>(len);
      c->p += f->len;
      return true;
    }
    case 5:
      if (c->left() < 4) {
        *why = "truncated fixed32 in field " + std::to_string(f->number);
        return false;
      }
      f->varint = load32(c->p);
      c->p += 4;
      return true;
    default:
      *why = "unsupported wire type " + std::to_string(f->wire) + " in field " +
             std::to_string(f->number);
      return false;
  }
}

bool expect_wire(const Field& f, uint32_t wire, const char* what, std::string* why) {
  if (f.wire == wire) return true;
  *why = std::string(what) + " (field " + std::to_string(f.number) + ") has wire type " +
         std::to_string(f.wire) + ", expected " + std::to_string(wire);
  return false;
}

// Proto int32 fields are varints of the sign-extended 64-bit value.
bool to_int32(uint64_t v, int32_t* out) {
  const auto s = static_cast<int64_t>(v);
  if (s < std::numeric_limits<int32_t>::min() || s > std::numeric_limits<int32_t>::max()) {
    return false;
  }
  *out = static_cast<int32_t>(s);
  return true;
}

bool parse_version(const uint8_t* p, size_t n, TfBundleHeader* h, std::string* why) {
  Cursor c{p, p + n};
  Field f;
  while (c.left() > 0) {
    if (!next_field(&c, &f, why)) return false;
    if (f.number == 1 || f.number == 2) {
      if (!expect_wire(f, 0, f.number == 1 ? "VersionDef.producer" : "VersionDef.min_consumer",
                       why)) {
        return false;
      }
      int32_t v = 0;
      if (!to_int32(f.varint, &v)) {
        *why = "VersionDef field out of int32 range";
        return false;
      }
      (f.number == 1 ? h->version_producer : h->version_min_consumer) = v;
    }
    // Field 3 (bad_consumers) and unknown fields are skipped.
  }
  return true;
}

bool parse_header(const uint8_t* p, size_t n, TfBundleHeader* h, std::string* why) {
  *h = TfBundleHeader{};
  Cursor c{p, p + n};
  Field f;
  while (c.left() > 0) {
    if (!next_field(&c, &f, why)) return false;
    if (f.number == 1) {
      if (!expect_wire(f, 0, "num_shards", why)) return false;
      if (!to_int32(f.varint, &h->num_shards)) {
        *why = "num_shards out of int32 range";
        return false;
      }
    } else if (f.number == 2) {
      if (!expect_wire(f, 0, "endianness", why)) return false;
      if (!to_int32(f.varint, &h->endianness)) {
        *why = "endianness out of int32 range";
        return false;
      }
    } else if (f.number == 3) {
      if (!expect_wire(f, 2, "version", why)) return false;
      if (!parse_version(f.data, f.len, h, why)) return false;
    }
  }
  return true;
}

bool parse_dim(const uint8_t* p, size_t n, int64_t* size, std::string* why) {
  *size = 0;
  Cursor c{p, p + n};
  Field f;
  while (c.left() > 0) {
    if (!next_field(&c, &f, why)) return false;
    if (f.number == 1) {
      if (!expect_wire(f, 0, "Dim.size", why)) return false;
      *size = static_cast<int64_t>(f.varint);
    }
    // Field 2 (name) is skipped.
  }
  return true;
}

bool parse_shape(const uint8_t* p, size_t n, TfTensorInfo* t, std::string* why) {
  Cursor c{p, p + n};
  Field f;
  while (c.left() > 0) {
    if (!next_field(&c, &f, why)) return false;
    if (f.number == 2) {
      if (!expect_wire(f, 2, "TensorShapeProto.dim", why)) return false;
      int64_t d = 0;
      if (!parse_dim(f.data, f.len, &d, why)) return false;
      t->shape.push_back(d);
    } else if (f.number == 3) {
      if (!expect_wire(f, 0, "TensorShapeProto.unknown_rank", why)) return false;
      if (f.varint != 0) {
        *why = "shape has unknown rank";
        return false;
      }
    }
  }
  return true;
}

bool parse_entry(const uint8_t* p, size_t n, TfTensorInfo* t, std::string* why) {
  Cursor c{p, p + n};
  Field f;
  while (c.left() > 0) {
    if (!next_field(&c, &f, why)) return false;
    switch (f.number) {
      case 1:
        if (!expect_wire(f, 0, "dtype", why)) return false;
        if (!to_int32(f.varint, &t->dtype)) {
          *why = "dtype out of int32 range";
          return false;
        }
        break;
      case 2:
        if (!expect_wire(f, 2, "shape", why)) return false;
        if (!parse_shape(f.data, f.len, t, why)) return false;
        break;
      case 3:
        if (!expect_wire(f, 0, "shard_id", why)) return false;
        if (!to_int32(f.varint, &t->shard_id)) {
          *why = "shard_id out of int32 range";
          return false;
        }
        break;
      case 4:
        if (!expect_wire(f, 0, "offset", why)) return false;
        t->offset = static_cast<int64_t>(f.varint);
        break;
      case 5:
        if (!expect_wire(f, 0, "size", why)) return false;
        t->size = static_cast<int64_t>(f.varint);
        break;
      case 6:
        if (!expect_wire(f, 5, "crc32c", why)) return false;
        t->masked_crc32c = static_cast<uint32_t>(f.varint);
        t->has_crc32c = true;
        break;
      case 7:
        if (!expect_wire(f, 2, "slices", why)) return false;
        t->partitioned = true;
        break;
      default:
        break;  // unknown fields are skipped, as protobuf does
    }
  }
  return true;
}

// ---------------------------------------------------------------- SSTable blocks

struct Handle {
  uint64_t offset = 0;
  uint64_t size = 0;
};

bool parse_handle(Cursor* c, Handle* h) { return c->varint64(&h->offset) && c->varint64(&h->size); }

std::string handle_str(const Handle& h) {
  return "offset " + std::to_string(h.offset) + ", size " + std::to_string(h.size);
}

// Reads, CRC-checks and (if needed) decompresses the block at `h`. `what` names the block in
// messages. `limit` is where the blocks end (the footer's offset).
Status read_block(const uint8_t* data, size_t limit, const Handle& h, const std::string& what,
                  bool verify_crc, std::string* contents, std::string* error) {
  if (h.offset > limit || h.size > limit - h.offset ||
      kBlockTrailerSize > limit - h.offset - h.size) {
    return fail(Status::kModelCorrupt, error,
                what + " (" + handle_str(h) + ") extends past the end of the table (" +
                    std::to_string(limit) + " bytes before the footer): truncated .index?");
  }
  const uint8_t* b = data + h.offset;
  const auto n = static_cast<size_t>(h.size);
  const uint8_t type = b[n];
  const uint32_t stored = load32(b + n + 1);
  const uint32_t computed = crc32c_mask(crc32c(b, n + 1));
  if (verify_crc && stored != computed) {
    return fail(Status::kModelCorrupt, error,
                what + " (" + handle_str(h) + "): block CRC32C mismatch (stored " + hex32(stored) +
                    ", computed " + hex32(computed) + ")");
  }
  if (type == kNoCompression) {
    contents->assign(reinterpret_cast<const char*>(b), n);
    return Status::kOk;
  }
  if (type == kSnappyCompression) {
    const char* src = reinterpret_cast<const char*>(b);
    size_t out_len = 0;
    if (!snappy::GetUncompressedLength(src, n, &out_len)) {
      return fail(Status::kModelCorrupt, error,
                  what + " (" + handle_str(h) + "): snappy decode failed (bad length preamble)");
    }
    if (out_len > kMaxBlockBytes || out_len / 32 > n + 64) {
      return fail(Status::kModelCorrupt, error,
                  what + " (" + handle_str(h) + "): snappy decode failed (claims " +
                      std::to_string(out_len) + " bytes from " + std::to_string(n) + ")");
    }
    contents->resize(out_len);
    if (!snappy::RawUncompress(src, n, &(*contents)[0])) {
      return fail(Status::kModelCorrupt, error,
                  what + " (" + handle_str(h) + "): snappy decode failed (corrupt data)");
    }
    return Status::kOk;
  }
  return fail(Status::kModelCorrupt, error,
              what + " (" + handle_str(h) + "): unknown compression type " + std::to_string(type));
}

// Decodes every entry of a block and calls visit(key, value, value_len) on each, in order:
// prefix-compressed keys, restart array validated (every restart point is an entry boundary
// whose key is stored whole), keys strictly increasing within the block. Holds one key at a time
// and compares only the bytes after the shared prefix, so hostile blocks cost linear time.
template <typename Visit>
Status decode_block(const std::string& contents, const std::string& what, std::string* error,
                    Visit visit) {
  const auto* b = reinterpret_cast<const uint8_t*>(contents.data());
  const size_t n = contents.size();
  if (n < 4) {
    return fail(Status::kModelCorrupt, error,
                what + ": block of " + std::to_string(n) + " bytes has no restart count");
  }
  const uint32_t num_restarts = load32(b + n - 4);
  if (num_restarts > (n - 4) / 4) {
    return fail(Status::kModelCorrupt, error,
                what + ": restart count " + std::to_string(num_restarts) +
                    " does not fit in a block of " + std::to_string(n) + " bytes");
  }
  const size_t restarts_at = n - 4 - 4 * static_cast<size_t>(num_restarts);
  const uint8_t* restarts = b + restarts_at;
  Cursor c{b, b + restarts_at};
  uint32_t ri = 0;
  std::string key;
  while (c.left() > 0) {
    const auto pos = static_cast<size_t>(c.p - b);
    bool is_restart = false;
    if (ri < num_restarts) {
      const uint32_t r = load32(restarts + 4 * ri);
      if (r < pos) {
        return fail(Status::kModelCorrupt, error,
                    what + ": restart point " + std::to_string(r) + " is not at an entry boundary");
      }
      is_restart = (r == pos);
    }
    if (pos == 0 && !is_restart) {
      return fail(Status::kModelCorrupt, error, what + ": first restart point is not 0");
    }
    uint32_t shared = 0, non_shared = 0, value_len = 0;
    if (!c.varint32(&shared) || !c.varint32(&non_shared) || !c.varint32(&value_len)) {
      return fail(Status::kModelCorrupt, error,
                  what + ": truncated entry header at offset " + std::to_string(pos));
    }
    if (is_restart && shared != 0) {
      return fail(
          Status::kModelCorrupt, error,
          what + ": entry at restart point " + std::to_string(pos) + " shares a key prefix");
    }
    if (shared > key.size()) {
      return fail(Status::kModelCorrupt, error,
                  what + ": entry at offset " + std::to_string(pos) + " shares " +
                      std::to_string(shared) + " key bytes but the previous key has " +
                      std::to_string(key.size()));
    }
    if (non_shared > c.left() || value_len > c.left() - non_shared) {
      return fail(
          Status::kModelCorrupt, error,
          what + ": entry at offset " + std::to_string(pos) + " runs past the end of the block");
    }
    const char* delta = reinterpret_cast<const char*>(c.p);
    if (pos != 0) {
      // new key = key[0, shared) + delta; it must sort strictly after key.
      const int cmp = key.compare(shared, std::string::npos, delta, non_shared);
      if (cmp >= 0) {
        return fail(Status::kModelCorrupt, error,
                    what + ": key at offset " + std::to_string(pos) +
                        " does not sort after the previous key");
      }
    }
    key.resize(shared);
    key.append(delta, non_shared);
    c.p += non_shared;
    DEEPTAM_RETURN_IF_ERROR(visit(key, c.p, static_cast<size_t>(value_len)));
    c.p += value_len;
    if (is_restart) ++ri;
  }
  for (; ri < num_restarts; ++ri) {
    // An empty block still carries the restart point 0 (LevelDB's BlockBuilder).
    if (!(restarts_at == 0 && load32(restarts + 4 * ri) == 0)) {
      return fail(Status::kModelCorrupt, error,
                  what + ": restart point " + std::to_string(load32(restarts + 4 * ri)) +
                      " is past the last entry");
    }
  }
  return Status::kOk;
}

Status check_header(const TfBundleHeader& h, std::string* error) {
  if (h.endianness == 1) {
    return fail(Status::kUnsupported, error,
                "big-endian tensor bundle: only little-endian checkpoints are supported");
  }
  if (h.endianness != 0) {
    return fail(Status::kModelCorrupt, error,
                "BundleHeaderProto: invalid endianness " + std::to_string(h.endianness));
  }
  if (h.num_shards < 1 || h.num_shards > 99999) {
    return fail(Status::kModelCorrupt, error,
                "BundleHeaderProto: invalid num_shards " + std::to_string(h.num_shards));
  }
  if (h.version_min_consumer > 1) {
    return fail(Status::kUnsupported, error,
                "tensor bundle needs a reader of version >= " +
                    std::to_string(h.version_min_consumer) + " (this reader is 1)");
  }
  return Status::kOk;
}

// Checks one tensor entry after parsing.
Status validate_entry(TfTensorInfo* t, const TfBundleHeader& h, std::string* error) {
  const std::string who = "tensor " + quoted(t->name);
  int64_t elems = 1;
  for (size_t i = 0; i < t->shape.size(); ++i) {
    const int64_t d = t->shape[i];
    if (d < 0) {
      return fail(Status::kModelCorrupt, error,
                  who + ": dimension " + std::to_string(i) + " is " + std::to_string(d));
    }
    if (d != 0 && elems > std::numeric_limits<int64_t>::max() / d) {
      return fail(Status::kModelCorrupt, error, who + ": element count overflows int64");
    }
    elems *= d;
  }
  if (t->offset < 0 || t->size < 0 || t->offset > std::numeric_limits<int64_t>::max() - t->size) {
    return fail(Status::kModelCorrupt, error,
                who + ": invalid byte range (offset " + std::to_string(t->offset) + ", size " +
                    std::to_string(t->size) + ")");
  }
  if (t->shard_id < 0 || t->shard_id >= h.num_shards) {
    return fail(Status::kModelCorrupt, error,
                who + ": shard_id " + std::to_string(t->shard_id) + " but the bundle has " +
                    std::to_string(h.num_shards) + " shard(s)");
  }
  const size_t es = tf_dtype_size(t->dtype);
  if (es != 0 && !t->partitioned) {
    const auto es64 = static_cast<int64_t>(es);
    if (elems > std::numeric_limits<int64_t>::max() / es64 || elems * es64 != t->size) {
      return fail(Status::kModelCorrupt, error,
                  who + ": size " + std::to_string(t->size) + " bytes does not match " +
                      tf_dtype_name(t->dtype) + " shape with " + std::to_string(elems) +
                      " elements");
    }
  }
  return Status::kOk;
}

std::string shape_str(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

// Whole-file and range readers (host stdio; 64-bit offsets via fseeko).
Status file_size(const std::string& path, int64_t* size, std::string* why) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *why = std::strerror(errno);
    return Status::kInvalidArgument;
  }
  const bool ok = fseeko(f, 0, SEEK_END) == 0;
  const off_t end = ok ? ftello(f) : -1;
  std::fclose(f);
  if (end < 0) {
    *why = "cannot determine file size";
    return Status::kInvalidArgument;
  }
  *size = static_cast<int64_t>(end);
  return Status::kOk;
}

Status read_range(const std::string& path, int64_t offset, int64_t size, std::vector<uint8_t>* out,
                  std::string* why) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *why = std::strerror(errno);
    return Status::kInvalidArgument;
  }
  out->resize(static_cast<size_t>(size));
  const bool seek_ok = fseeko(f, static_cast<off_t>(offset), SEEK_SET) == 0;
  const size_t got = seek_ok && size > 0 ? std::fread(out->data(), 1, out->size(), f) : 0;
  std::fclose(f);
  if (!seek_ok || got != out->size()) {
    *why = "short read: got " + std::to_string(got) + " of " + std::to_string(size) +
           " bytes at offset " + std::to_string(offset);
    return Status::kModelCorrupt;
  }
  return Status::kOk;
}

}  // namespace

uint32_t crc32c(const void* data, size_t bytes, uint32_t crc) {
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = crc ^ 0xFFFFFFFFu;
  for (size_t i = 0; i < bytes; ++i) c = kCrc32cTable[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

uint32_t crc32c_mask(uint32_t crc) { return ((crc >> 15) | (crc << 17)) + 0xa282ead8u; }

std::string tf_dtype_name(int32_t dtype) {
  switch (dtype) {
    case kTfFloat:
      return "float32";
    case kTfDouble:
      return "float64";
    case kTfInt32:
      return "int32";
    case kTfUInt8:
      return "uint8";
    case kTfInt16:
      return "int16";
    case kTfInt8:
      return "int8";
    case kTfString:
      return "string";
    case kTfComplex64:
      return "complex64";
    case kTfInt64:
      return "int64";
    case kTfBool:
      return "bool";
    case kTfBFloat16:
      return "bfloat16";
    case kTfUInt16:
      return "uint16";
    case kTfComplex128:
      return "complex128";
    case kTfHalf:
      return "float16";
    case kTfUInt32:
      return "uint32";
    case kTfUInt64:
      return "uint64";
    default:
      return "dtype(" + std::to_string(dtype) + ")";
  }
}

size_t tf_dtype_size(int32_t dtype) {
  switch (dtype) {
    case kTfUInt8:
    case kTfInt8:
    case kTfBool:
      return 1;
    case kTfInt16:
    case kTfUInt16:
    case kTfBFloat16:
    case kTfHalf:
      return 2;
    case kTfFloat:
    case kTfInt32:
    case kTfUInt32:
      return 4;
    case kTfDouble:
    case kTfInt64:
    case kTfUInt64:
    case kTfComplex64:
      return 8;
    case kTfComplex128:
      return 16;
    default:
      return 0;
  }
}

int64_t TfTensorInfo::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

Status parse_tf_index(const uint8_t* data, size_t size, TfBundleHeader* header,
                      std::vector<TfTensorInfo>* tensors, std::string* error,
                      bool verify_block_crc) {
  tensors->clear();
  *header = TfBundleHeader{};
  if (data == nullptr || size < kFooterSize) {
    return fail(Status::kModelCorrupt, error,
                ".index is " + std::to_string(size) + " bytes, shorter than the " +
                    std::to_string(kFooterSize) + "-byte table footer: truncated .index?");
  }
  const size_t limit = size - kFooterSize;
  const uint8_t* footer = data + limit;
  const uint64_t magic = load64(footer + kFooterSize - 8);
  if (magic != kTableMagic) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "0x%016" PRIx64, magic);
    return fail(Status::kModelCorrupt, error,
                std::string("bad magic ") + buf +
                    " in .index footer (expected 0xdb4775248b80fb57): not a TF V2 checkpoint "
                    "index, or truncated");
  }
  Cursor fc{footer, footer + kFooterSize - 8};
  Handle meta_h, index_h;
  if (!parse_handle(&fc, &meta_h) || !parse_handle(&fc, &index_h)) {
    return fail(Status::kModelCorrupt, error, ".index footer: malformed block handles");
  }
  std::string meta_block, index_block;
  DEEPTAM_RETURN_IF_ERROR(
      read_block(data, limit, meta_h, "metaindex block", verify_block_crc, &meta_block, error));
  DEEPTAM_RETURN_IF_ERROR(
      read_block(data, limit, index_h, "index block", verify_block_crc, &index_block, error));
  struct IndexEntry {
    std::string key;
    Handle handle;
  };
  std::vector<IndexEntry> index_entries;
  size_t index_key_bytes = 0;
  DEEPTAM_RETURN_IF_ERROR(
      decode_block(meta_block, "metaindex block", error,
                   [](const std::string&, const uint8_t*, size_t) { return Status::kOk; }));
  DEEPTAM_RETURN_IF_ERROR(decode_block(
      index_block, "index block", error, [&](const std::string& key, const uint8_t* v, size_t n) {
        Cursor hc{v, v + n};
        Handle h;
        if (!parse_handle(&hc, &h) || hc.left() != 0) {
          return fail(Status::kModelCorrupt, error,
                      "index block entry " + std::to_string(index_entries.size()) +
                          ": malformed block handle");
        }
        index_key_bytes += key.size();
        if (index_key_bytes > kMaxNameBytes) {
          return fail(Status::kModelCorrupt, error,
                      "index block keys exceed " + std::to_string(kMaxNameBytes) + " bytes");
        }
        index_entries.push_back(IndexEntry{key, h});
        return Status::kOk;
      }));

  bool have_header = false;
  bool have_key = false;
  std::string last_key;
  size_t name_bytes = 0;
  uint64_t next_block_min = 0;  // data blocks are laid out in order and never overlap
  std::string block;
  std::string why;
  for (size_t bi = 0; bi < index_entries.size(); ++bi) {
    const Handle& h = index_entries[bi].handle;
    const std::string what =
        "data block " + std::to_string(bi) + " at offset " + std::to_string(h.offset);
    if (h.offset < next_block_min) {
      return fail(Status::kModelCorrupt, error, what + " overlaps the previous data block");
    }
    DEEPTAM_RETURN_IF_ERROR(read_block(data, limit, h, what, verify_block_crc, &block, error));
    next_block_min = h.offset + h.size + kBlockTrailerSize;
    bool first_in_block = true;
    DEEPTAM_RETURN_IF_ERROR(
        decode_block(block, what, error, [&](const std::string& key, const uint8_t* v, size_t n) {
          // Within a block decode_block checks the order; across blocks it is checked here.
          if (first_in_block && have_key && !(last_key < key)) {
            return fail(Status::kModelCorrupt, error,
                        what + ": key " + quoted(key) + " does not sort after " + quoted(last_key) +
                            " (end of the previous block)");
          }
          first_in_block = false;
          have_key = true;
          if (key.empty()) {
            if (!parse_header(v, n, header, &why)) {
              return fail(Status::kModelCorrupt, error, "BundleHeaderProto: " + why);
            }
            have_header = true;
            return check_header(*header, error);
          }
          if (!have_header) {
            return fail(Status::kModelCorrupt, error,
                        "missing BundleHeaderProto under key \"\" before " + quoted(key));
          }
          // Bounds memory and time on hostile input (long shared prefixes repeated).
          name_bytes += key.size();
          if (name_bytes > kMaxNameBytes) {
            return fail(Status::kModelCorrupt, error,
                        "tensor names exceed " + std::to_string(kMaxNameBytes) + " bytes in all");
          }
          last_key = key;
          TfTensorInfo t;
          t.name = key;
          if (!parse_entry(v, n, &t, &why)) {
            return fail(Status::kModelCorrupt, error,
                        "BundleEntryProto of " + quoted(key) + ": " + why);
          }
          const Status vs = validate_entry(&t, *header, error);
          if (vs != Status::kOk) return vs;
          tensors->push_back(std::move(t));
          return Status::kOk;
        }));
    // LevelDB's index key is a separator >= every key of its block.
    if (!first_in_block && index_entries[bi].key < last_key) {
      return fail(Status::kModelCorrupt, error,
                  "index block entry " + std::to_string(bi) + ": separator key " +
                      quoted(index_entries[bi].key) + " sorts before the block's last key " +
                      quoted(last_key));
    }
  }
  if (!have_header) {
    tensors->clear();
    return fail(Status::kModelCorrupt, error,
                "missing BundleHeaderProto under key \"\" (no entries in the table)");
  }
  return Status::kOk;
}

std::string TfCheckpoint::shard_path(int32_t shard_id) const {
  char buf[48];
  std::snprintf(buf, sizeof(buf), ".data-%05d-of-%05d", static_cast<int>(shard_id),
                static_cast<int>(header_.num_shards));
  return prefix_ + buf;
}

Status TfCheckpoint::open(const std::string& prefix, std::string* error) {
  prefix_ = prefix;
  header_ = TfBundleHeader{};
  tensors_.clear();
  const std::string ext = ".index";
  if (prefix_.size() > ext.size() &&
      prefix_.compare(prefix_.size() - ext.size(), ext.size(), ext) == 0) {
    prefix_.resize(prefix_.size() - ext.size());
  }
  const std::string index_path = prefix_ + ext;
  std::string why;
  int64_t index_size = 0;
  Status s = file_size(index_path, &index_size, &why);
  std::vector<uint8_t> index;
  if (s == Status::kOk) s = read_range(index_path, 0, index_size, &index, &why);
  if (s != Status::kOk) {
    return fail(s, error, "cannot read checkpoint index '" + index_path + "': " + why);
  }
  TfBundleHeader header;
  std::vector<TfTensorInfo> tensors;
  s = parse_tf_index(index.data(), index.size(), &header, &tensors, &why);
  if (s != Status::kOk) return fail(s, error, "'" + index_path + "': " + why);
  header_ = header;

  std::vector<int64_t> shard_sizes(static_cast<size_t>(header.num_shards), -1);
  for (const TfTensorInfo& t : tensors) {
    int64_t& ssize = shard_sizes[static_cast<size_t>(t.shard_id)];
    const std::string path = shard_path(t.shard_id);
    if (ssize < 0) {
      s = file_size(path, &ssize, &why);
      if (s != Status::kOk) {
        header_ = TfBundleHeader{};
        return fail(
            s, error,
            "missing shard file '" + path + "' (needed by tensor " + quoted(t.name) + "): " + why);
      }
    }
    if (t.offset > ssize || t.size > ssize - t.offset) {
      header_ = TfBundleHeader{};
      return fail(Status::kModelCorrupt, error,
                  "tensor " + quoted(t.name) + ": bytes [" + std::to_string(t.offset) + ", " +
                      std::to_string(t.offset + t.size) + ") extend past the end of shard '" +
                      path + "' (" + std::to_string(ssize) + " bytes)");
    }
  }
  tensors_ = std::move(tensors);
  return Status::kOk;
}

const TfTensorInfo* TfCheckpoint::find(const std::string& name) const {
  auto it =
      std::lower_bound(tensors_.begin(), tensors_.end(), name,
                       [](const TfTensorInfo& t, const std::string& n) { return t.name < n; });
  return (it != tensors_.end() && it->name == name) ? &*it : nullptr;
}

const TfTensorInfo* TfCheckpoint::lookup(const std::string& name, std::string* error) const {
  const TfTensorInfo* t = find(name);
  if (t == nullptr && error != nullptr) {
    *error = "no tensor " + quoted(name) + " in checkpoint '" + prefix_ + "' (" +
             std::to_string(tensors_.size()) + " tensors)";
  }
  return t;
}

Status TfCheckpoint::read_bytes(const TfTensorInfo& t, std::vector<uint8_t>* bytes,
                                std::string* error) const {
  if (t.partitioned) {
    return fail(Status::kUnsupported, error,
                "tensor " + quoted(t.name) + " is partitioned into slices (not supported)");
  }
  std::string why;
  const std::string path = shard_path(t.shard_id);
  const Status s = read_range(path, t.offset, t.size, bytes, &why);
  if (s != Status::kOk) {
    return fail(s, error, "tensor " + quoted(t.name) + " in shard '" + path + "': " + why);
  }
  return Status::kOk;
}

Status TfCheckpoint::read_raw(const std::string& name, std::vector<uint8_t>* bytes,
                              std::string* error) const {
  const TfTensorInfo* t = lookup(name, error);
  if (t == nullptr) return Status::kInvalidArgument;
  if (tf_dtype_size(t->dtype) == 0) {
    return fail(Status::kUnsupported, error,
                "tensor " + quoted(name) + " has dtype " + tf_dtype_name(t->dtype) +
                    ", which has no fixed element size");
  }
  DEEPTAM_RETURN_IF_ERROR(read_bytes(*t, bytes, error));
  const uint32_t computed = crc32c_mask(crc32c(bytes->data(), bytes->size()));
  if (computed != t->masked_crc32c) {
    bytes->clear();
    return fail(Status::kModelCorrupt, error,
                "tensor " + quoted(name) + ": data CRC32C mismatch (index says " +
                    hex32(t->masked_crc32c) + ", shard bytes give " + hex32(computed) + ")");
  }
  return Status::kOk;
}

Status TfCheckpoint::read_float(const std::string& name, std::vector<float>* values,
                                std::vector<int64_t>* shape, std::string* error) const {
  values->clear();
  const TfTensorInfo* t = lookup(name, error);
  if (t == nullptr) return Status::kInvalidArgument;
  if (t->dtype != kTfFloat) {
    return fail(Status::kUnsupported, error,
                "tensor " + quoted(name) + " has dtype " + tf_dtype_name(t->dtype) + " (shape " +
                    shape_str(t->shape) + "); read_float needs float32");
  }
  std::vector<uint8_t> bytes;
  DEEPTAM_RETURN_IF_ERROR(read_raw(name, &bytes, error));
  static_assert(sizeof(float) == 4, "float32");
  values->resize(bytes.size() / 4);
  // TF writes host order and the reader only accepts little-endian bundles; hosts are LE.
  if (!bytes.empty()) std::memcpy(values->data(), bytes.data(), bytes.size());
  if (shape != nullptr) *shape = t->shape;
  return Status::kOk;
}

Status TfCheckpoint::read_strings(const std::string& name, std::vector<std::string>* values,
                                  std::string* error) const {
  values->clear();
  const TfTensorInfo* t = lookup(name, error);
  if (t == nullptr) return Status::kInvalidArgument;
  const std::string who = "tensor " + quoted(name);
  if (t->dtype != kTfString) {
    return fail(Status::kUnsupported, error,
                who + " has dtype " + tf_dtype_name(t->dtype) + "; read_strings needs string");
  }
  std::vector<uint8_t> bytes;
  DEEPTAM_RETURN_IF_ERROR(read_bytes(*t, &bytes, error));
  const int64_t n = t->num_elements();
  Cursor c{bytes.data(), bytes.data() + bytes.size()};
  if (n > static_cast<int64_t>(bytes.size())) {
    return fail(Status::kModelCorrupt, error,
                who + ": " + std::to_string(n) + " strings cannot fit in " +
                    std::to_string(bytes.size()) + " bytes");
  }
  std::vector<uint64_t> lengths(static_cast<size_t>(n));
  uint32_t crc = 0;
  for (uint64_t& len : lengths) {
    if (!c.varint64(&len) || len > 0xffffffffu) {
      return fail(Status::kModelCorrupt, error, who + ": malformed string length");
    }
    uint8_t le[4];
    for (int k = 0; k < 4; ++k) le[k] = static_cast<uint8_t>(len >> (8 * k));
    crc = crc32c(le, 4, crc);
  }
  if (c.left() < 4) {
    return fail(Status::kModelCorrupt, error, who + ": missing string length checksum");
  }
  const uint32_t length_checksum = load32(c.p);
  if (length_checksum != crc32c_mask(crc)) {
    return fail(Status::kModelCorrupt, error,
                who + ": string length checksum mismatch (stored " + hex32(length_checksum) +
                    ", computed " + hex32(crc32c_mask(crc)) + ")");
  }
  crc = crc32c(c.p, 4, crc);
  c.p += 4;
  values->reserve(lengths.size());
  for (uint64_t len : lengths) {
    if (len > c.left()) {
      values->clear();
      return fail(Status::kModelCorrupt, error, who + ": string bytes run past the entry size");
    }
    values->emplace_back(reinterpret_cast<const char*>(c.p), static_cast<size_t>(len));
    crc = crc32c(c.p, static_cast<size_t>(len), crc);
    c.p += len;
  }
  if (c.left() != 0) {
    values->clear();
    return fail(Status::kModelCorrupt, error,
                who + ": " + std::to_string(c.left()) + " trailing bytes after the strings");
  }
  if (crc32c_mask(crc) != t->masked_crc32c) {
    values->clear();
    return fail(Status::kModelCorrupt, error,
                who + ": data CRC32C mismatch (index says " + hex32(t->masked_crc32c) +
                    ", shard bytes give " + hex32(crc32c_mask(crc)) + ")");
  }
  return Status::kOk;
}

}  // namespace quant
}  // namespace deeptam
