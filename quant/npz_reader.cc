// .npz / .npy reader. Zip layout: PKWARE APPNOTE.TXT (local headers, central directory, end of
// central directory, zip64 records and extra field 0x0001); .npy layout: numpy
// doc/neps/nep-0001-npy-format (NEP 1): magic, version, header length, Python-literal dict.
#include "quant/npz_reader.h"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace deeptam {
namespace quant {
namespace {

constexpr uint32_t kLocalSig = 0x04034b50;
constexpr uint32_t kCentralSig = 0x02014b50;
constexpr uint32_t kEocdSig = 0x06054b50;
constexpr uint32_t kZip64EocdSig = 0x06064b50;
constexpr uint32_t kZip64LocatorSig = 0x07064b50;
constexpr size_t kEocdSize = 22;
constexpr size_t kCentralSize = 46;
constexpr size_t kLocalSize = 30;
// DEFLATE cannot expand by more than 1032:1; anything claiming more is corrupt.
constexpr uint64_t kMaxInflateRatio = 1032;

Status fail(Status s, std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return s;
}

uint16_t load16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (static_cast<uint16_t>(p[1]) << 8));
}
uint32_t load32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
uint64_t load64(const uint8_t* p) {
  return static_cast<uint64_t>(load32(p)) | (static_cast<uint64_t>(load32(p + 4)) << 32);
}

std::string printable(const std::string& s) {
  std::string out;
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
  return out;
}

uint32_t zlib_crc32(const uint8_t* p, size_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (n > 0) {
    const auto chunk = static_cast<uInt>(std::min<size_t>(n, 1u << 30));
    crc = crc32(crc, p, chunk);
    p += chunk;
    n -= chunk;
  }
  return static_cast<uint32_t>(crc);
}

// Raw DEFLATE (no zlib header) into *out, whose size is the recorded uncompressed size.
bool inflate_raw(const uint8_t* in, size_t in_size, std::vector<uint8_t>* out, std::string* why) {
  z_stream zs;
  std::memset(&zs, 0, sizeof(zs));
  if (inflateInit2(&zs, -15) != Z_OK) {
    *why = "zlib inflateInit2 failed";
    return false;
  }
  constexpr size_t kChunk = size_t{1} << 30;  // z_stream counts in 32-bit uInt
  size_t in_pos = 0, out_pos = 0;
  for (;;) {
    if (zs.avail_in == 0 && in_pos < in_size) {
      const size_t chunk = std::min(in_size - in_pos, kChunk);
      zs.next_in = const_cast<Bytef*>(in + in_pos);
      zs.avail_in = static_cast<uInt>(chunk);
      in_pos += chunk;
    }
    if (zs.avail_out == 0 && out_pos < out->size()) {
      const size_t chunk = std::min(out->size() - out_pos, kChunk);
      zs.next_out = out->data() + out_pos;
      zs.avail_out = static_cast<uInt>(chunk);
      out_pos += chunk;
    }
    const int rc = inflate(&zs, Z_NO_FLUSH);
    if (rc == Z_STREAM_END) break;
    if (rc == Z_OK) continue;
    if (rc == Z_BUF_ERROR && zs.avail_in == 0 && in_pos == in_size) {
      *why = "DEFLATE data is truncated";
    } else if (rc == Z_BUF_ERROR && zs.avail_out == 0 && out_pos == out->size()) {
      *why = "DEFLATE data is longer than the recorded uncompressed size " +
             std::to_string(out->size());
    } else {
      *why = std::string("DEFLATE decode failed: ") + (zs.msg != nullptr ? zs.msg : zError(rc));
    }
    inflateEnd(&zs);
    return false;
  }
  const uint64_t produced = zs.total_out;
  inflateEnd(&zs);
  if (produced != out->size()) {
    *why = "DEFLATE produced " + std::to_string(produced) + " bytes, the zip records " +
           std::to_string(out->size());
    return false;
  }
  return true;
}

// ---------------------------------------------------------------- .npy header dict

struct HeaderParser {
  const char* p;
  const char* end;
  void ws() {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')) ++p;
  }
  bool eat(char c) {
    ws();
    if (p < end && *p == c) {
      ++p;
      return true;
    }
    return false;
  }
  bool string(std::string* s) {
    ws();
    if (p >= end || (*p != '\'' && *p != '"')) return false;
    const char q = *p++;
    s->clear();
    while (p < end && *p != q) {
      if (*p == '\\') return false;  // numpy never escapes inside these keys and values
      *s += *p++;
    }
    if (p >= end) return false;
    ++p;
    return true;
  }
  bool word(const char* w) {
    ws();
    const size_t n = std::strlen(w);
    if (static_cast<size_t>(end - p) < n || std::memcmp(p, w, n) != 0) return false;
    p += n;
    return true;
  }
  bool integer(int64_t* v) {
    ws();
    if (p >= end || *p < '0' || *p > '9') return false;
    int64_t r = 0;
    while (p < end && *p >= '0' && *p <= '9') {
      const int d = *p - '0';
      if (r > (std::numeric_limits<int64_t>::max() - d) / 10) return false;
      r = r * 10 + d;
      ++p;
    }
    if (p < end && *p == 'L') ++p;  // Python 2 longs
    *v = r;
    return true;
  }
};

bool parse_descr(const std::string& d, NpyDType* t, std::string* why, Status* s) {
  *s = Status::kUnsupported;
  if (d.size() == 3 && (d[1] == 'u' || d[1] == 'i') && d[2] == '1' &&
      (d[0] == '|' || d[0] == '<' || d[0] == '>')) {
    *t = d[1] == 'u' ? NpyDType::kUInt8 : NpyDType::kInt8;
    return true;
  }
  if (d == "<f2") {
    *t = NpyDType::kFloat16;
    return true;
  }
  if (d == "<f4") {
    *t = NpyDType::kFloat32;
    return true;
  }
  if (d == "<f8") {
    *t = NpyDType::kFloat64;
    return true;
  }
  if (d == "<i4") {
    *t = NpyDType::kInt32;
    return true;
  }
  if (d == "<i8") {
    *t = NpyDType::kInt64;
    return true;
  }
  if (!d.empty() && d[0] == '>') {
    *why = "big-endian dtype '" + printable(d) + "' is not supported (save it little-endian)";
  } else {
    *why = "unsupported dtype '" + printable(d) + "' (supported: <f2 <f4 <f8 <i4 <i8 |u1 |i1)";
  }
  return false;
}

}  // namespace

const char* npy_dtype_name(NpyDType t) {
  switch (t) {
    case NpyDType::kFloat16:
      return "<f2";
    case NpyDType::kFloat32:
      return "<f4";
    case NpyDType::kFloat64:
      return "<f8";
    case NpyDType::kInt32:
      return "<i4";
    case NpyDType::kInt64:
      return "<i8";
    case NpyDType::kUInt8:
      return "|u1";
    case NpyDType::kInt8:
      return "|i1";
  }
  return "?";
}

size_t npy_dtype_size(NpyDType t) {
  switch (t) {
    case NpyDType::kFloat16:
      return 2;
    case NpyDType::kFloat32:
    case NpyDType::kInt32:
      return 4;
    case NpyDType::kFloat64:
    case NpyDType::kInt64:
      return 8;
    case NpyDType::kUInt8:
    case NpyDType::kInt8:
      return 1;
  }
  return 0;
}

int64_t NpyArray::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

Status parse_npy(const uint8_t* data, size_t size, NpyArray* out, std::string* error) {
  *out = NpyArray{};
  static const uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (size < 10 || std::memcmp(data, kMagic, 6) != 0) {
    return fail(Status::kModelCorrupt, error, "not an .npy file (bad magic)");
  }
  const uint8_t major = data[6], minor = data[7];
  if (major < 1 || major > 3 || minor != 0) {
    return fail(Status::kUnsupported, error,
                "unsupported .npy format version " + std::to_string(major) + "." +
                    std::to_string(minor) + " (supported: 1.0, 2.0, 3.0)");
  }
  size_t header_len = 0, data_at = 0;
  if (major == 1) {
    header_len = load16(data + 8);
    data_at = 10;
  } else {
    if (size < 12) return fail(Status::kModelCorrupt, error, ".npy header is truncated");
    header_len = load32(data + 8);
    data_at = 12;
  }
  if (header_len > size - data_at) {
    return fail(Status::kModelCorrupt, error,
                ".npy header of " + std::to_string(header_len) + " bytes is truncated");
  }
  HeaderParser hp{reinterpret_cast<const char*>(data + data_at),
                  reinterpret_cast<const char*>(data + data_at + header_len)};
  data_at += header_len;
  bool have_descr = false, have_fortran = false, have_shape = false, fortran = false;
  std::string descr;
  const auto bad = [&](const std::string& what) {
    return fail(Status::kModelCorrupt, error, "malformed .npy header: " + what);
  };
  if (!hp.eat('{')) return bad("expected '{'");
  while (!hp.eat('}')) {
    std::string key;
    if (!hp.string(&key)) return bad("expected a quoted key");
    if (!hp.eat(':')) return bad("expected ':' after '" + printable(key) + "'");
    if (key == "descr") {
      hp.ws();
      if (hp.p < hp.end && *hp.p == '[') {
        return fail(Status::kUnsupported, error, "structured (record) dtypes are not supported");
      }
      if (!hp.string(&descr)) return bad("descr is not a string");
      have_descr = true;
    } else if (key == "fortran_order") {
      if (hp.word("True")) {
        fortran = true;
      } else if (!hp.word("False")) {
        return bad("fortran_order is not True or False");
      }
      have_fortran = true;
    } else if (key == "shape") {
      if (!hp.eat('(')) return bad("shape is not a tuple");
      out->shape.clear();
      while (!hp.eat(')')) {
        int64_t d = 0;
        if (!hp.integer(&d)) return bad("shape holds a non-integer");
        out->shape.push_back(d);
        if (!hp.eat(',')) {
          if (!hp.eat(')')) return bad("expected ',' or ')' in shape");
          break;
        }
      }
      have_shape = true;
    } else {
      return bad("unexpected key '" + printable(key) + "'");
    }
    if (!hp.eat(',')) {
      if (!hp.eat('}')) return bad("expected ',' or '}'");
      break;
    }
  }
  if (!have_descr || !have_fortran || !have_shape) {
    return bad("missing descr, fortran_order or shape");
  }
  // |b1 reads as 0/1 bytes (kUInt8); |S<n> (fixed-width bytes) as kUInt8 with a trailing
  // dimension n, so 0-d string attributes such as b'angleaxis3' become a byte vector.
  int64_t str_len = 0;
  if (descr == "|b1") {
    descr = "|u1";
  } else if (descr.size() > 2 && descr.size() < 12 && descr[0] == '|' && descr[1] == 'S' &&
             descr.find_first_not_of("0123456789", 2) == std::string::npos) {
    str_len = std::stoll(descr.substr(2));
    descr = "|u1";
  }
  std::string why;
  Status s = Status::kOk;
  if (!parse_descr(descr, &out->dtype, &why, &s)) return fail(s, error, why);
  if (str_len > 0) out->shape.push_back(str_len);
  if (fortran) {
    return fail(Status::kUnsupported, error,
                "fortran_order=True arrays are not supported (save with C order)");
  }
  const size_t es = npy_dtype_size(out->dtype);
  int64_t elems = 1;
  for (int64_t d : out->shape) {
    if (d != 0 && elems > std::numeric_limits<int64_t>::max() / d) {
      return bad("element count overflows");
    }
    elems *= d;
  }
  const uint64_t payload = size - data_at;
  const auto es64 = static_cast<uint64_t>(es);
  const auto elems_u = static_cast<uint64_t>(elems);
  if (elems_u > payload / es64 + 1 || elems_u * es64 > payload) {
    return fail(Status::kModelCorrupt, error,
                "array data is truncated: " + std::to_string(payload) + " bytes for " +
                    std::to_string(elems) + " elements of " + npy_dtype_name(out->dtype));
  }
  if (elems_u * es64 != payload) {
    return fail(Status::kModelCorrupt, error,
                std::to_string(payload - elems_u * es64) + " trailing bytes after the array data");
  }
  out->bytes.assign(data + data_at, data + size);
  return Status::kOk;
}

namespace {

// IEEE 754 binary16 -> binary32, exact (every half is a float): the training scripts store
// weights as fp16 milestones.
float half_to_float(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  const uint32_t exp = (h >> 10) & 0x1Fu;
  uint32_t mant = h & 0x3FFu;
  uint32_t bits = 0;
  if (exp == 0x1Fu) {
    bits = sign | 0x7F800000u | (mant << 13);  // inf / NaN
  } else if (exp != 0) {
    bits = sign | ((exp + 112u) << 23) | (mant << 13);
  } else if (mant != 0) {  // subnormal: normalise
    uint32_t e = 113;
    while ((mant & 0x400u) == 0) {
      mant <<= 1;
      --e;
    }
    bits = sign | (e << 23) | ((mant & 0x3FFu) << 13);
  } else {
    bits = sign;
  }
  float f = 0.0f;
  std::memcpy(&f, &bits, 4);
  return f;
}

}  // namespace

Status npy_to_float(const NpyArray& a, std::vector<float>* values, std::string* error) {
  values->clear();
  const auto n = static_cast<size_t>(a.num_elements());
  if (a.dtype == NpyDType::kFloat32) {
    values->resize(n);
    if (n != 0) std::memcpy(values->data(), a.bytes.data(), n * 4);
    return Status::kOk;
  }
  if (a.dtype == NpyDType::kFloat16) {
    values->resize(n);
    for (size_t i = 0; i < n; ++i) {
      uint16_t h = 0;
      std::memcpy(&h, a.bytes.data() + 2 * i, 2);
      (*values)[i] = half_to_float(h);
    }
    return Status::kOk;
  }
  if (a.dtype == NpyDType::kFloat64) {
    values->resize(n);
    for (size_t i = 0; i < n; ++i) {
      double d = 0.0;
      std::memcpy(&d, a.bytes.data() + 8 * i, 8);
      (*values)[i] = static_cast<float>(d);
    }
    return Status::kOk;
  }
  return fail(Status::kUnsupported, error,
              std::string("array has dtype ") + npy_dtype_name(a.dtype) +
                  "; a float32 value needs <f2, <f4 or <f8");
}

const NpyArray* NpzFile::find(const std::string& name) const {
  auto it = arrays.find(name);
  return it == arrays.end() ? nullptr : &it->second;
}

Status NpzFile::get_float(const std::string& name, std::vector<float>* values,
                          std::vector<int64_t>* shape, std::string* error) const {
  const NpyArray* a = find(name);
  if (a == nullptr) {
    values->clear();
    return fail(Status::kInvalidArgument, error,
                "no array '" + printable(name) + "' in the .npz (" + std::to_string(arrays.size()) +
                    " arrays)");
  }
  std::string why;
  const Status s = npy_to_float(*a, values, &why);
  if (s != Status::kOk) return fail(s, error, "array '" + printable(name) + "': " + why);
  if (shape != nullptr) *shape = a->shape;
  return Status::kOk;
}

Status parse_npz(const uint8_t* data, size_t size, NpzFile* out, std::string* error) {
  out->arrays.clear();
  out->names.clear();
  if (data == nullptr || size < kEocdSize) {
    return fail(Status::kModelCorrupt, error,
                "not a zip archive: " + std::to_string(size) +
                    " bytes, no end-of-central-directory record (truncated?)");
  }
  // The EOCD record ends the file, followed only by a comment of at most 65535 bytes.
  size_t eocd = std::string::npos;
  const size_t lowest = size - kEocdSize > 65535 ? size - kEocdSize - 65535 : 0;
  for (size_t i = size - kEocdSize + 1; i-- > lowest;) {
    if (load32(data + i) == kEocdSig && i + kEocdSize + load16(data + i + 20) == size) {
      eocd = i;
      break;
    }
  }
  if (eocd == std::string::npos) {
    return fail(Status::kModelCorrupt, error,
                "not a zip archive: no end-of-central-directory record (truncated?)");
  }
  const uint8_t* e = data + eocd;
  if (load16(e + 4) != 0 || load16(e + 6) != 0) {
    return fail(Status::kUnsupported, error, "multi-disk zip archives are not supported");
  }
  uint64_t count = load16(e + 10);
  uint64_t cd_size = load32(e + 12);
  uint64_t cd_offset = load32(e + 16);
  if (count == 0xffff || cd_size == 0xffffffffu || cd_offset == 0xffffffffu) {
    if (eocd < 20 || load32(data + eocd - 20) != kZip64LocatorSig) {
      return fail(Status::kModelCorrupt, error, "zip64 archive without a zip64 locator");
    }
    const uint64_t z64 = load64(data + eocd - 20 + 8);
    if (z64 > eocd - 20 || eocd - 20 - z64 < 56 || load32(data + z64) != kZip64EocdSig) {
      return fail(Status::kModelCorrupt, error, "zip64 end-of-central-directory record is bad");
    }
    count = load64(data + z64 + 32);
    cd_size = load64(data + z64 + 40);
    cd_offset = load64(data + z64 + 48);
  }
  if (cd_offset > eocd || cd_size > eocd - cd_offset) {
    return fail(Status::kModelCorrupt, error,
                "central directory (offset " + std::to_string(cd_offset) + ", size " +
                    std::to_string(cd_size) + ") lies outside the file (truncated?)");
  }
  if (count > cd_size / kCentralSize) {
    return fail(Status::kModelCorrupt, error,
                std::to_string(count) + " entries cannot fit in a central directory of " +
                    std::to_string(cd_size) + " bytes");
  }
  size_t pos = static_cast<size_t>(cd_offset);
  const size_t cd_end = static_cast<size_t>(cd_offset + cd_size);
  std::vector<uint8_t> inflated;
  for (uint64_t i = 0; i < count; ++i) {
    if (cd_end - pos < kCentralSize || load32(data + pos) != kCentralSig) {
      return fail(Status::kModelCorrupt, error,
                  "central directory entry " + std::to_string(i) + " is malformed");
    }
    const uint8_t* c = data + pos;
    const uint16_t flags = load16(c + 8);
    const uint16_t method = load16(c + 10);
    const uint32_t crc = load32(c + 16);
    uint64_t csize = load32(c + 20);
    uint64_t usize = load32(c + 24);
    const size_t name_len = load16(c + 28), extra_len = load16(c + 30),
                 comment_len = load16(c + 32);
    uint64_t local = load32(c + 42);
    if (cd_end - pos - kCentralSize < name_len + extra_len + comment_len) {
      return fail(Status::kModelCorrupt, error,
                  "central directory entry " + std::to_string(i) + " is truncated");
    }
    const std::string fname(reinterpret_cast<const char*>(c + kCentralSize), name_len);
    const std::string who = "zip entry '" + printable(fname) + "'";
    // Zip64 extended information: the 64-bit values of the fields stored as 0xffffffff.
    const uint8_t* x = c + kCentralSize + name_len;
    const uint8_t* x_end = x + extra_len;
    while (x_end - x >= 4) {
      const uint16_t id = load16(x), len = load16(x + 2);
      if (static_cast<size_t>(x_end - x - 4) < len) {
        return fail(Status::kModelCorrupt, error, who + ": malformed extra field");
      }
      if (id == 0x0001) {
        const uint8_t* f = x + 4;
        const uint8_t* f_end = f + len;
        for (uint64_t* v : {&usize, &csize, &local}) {
          if (*v != 0xffffffffu) continue;
          if (f_end - f < 8) {
            return fail(Status::kModelCorrupt, error, who + ": short zip64 extra field");
          }
          *v = load64(f);
          f += 8;
        }
      }
      x += 4 + len;
    }
    pos += kCentralSize + name_len + extra_len + comment_len;
    if ((flags & 1u) != 0) {
      return fail(Status::kUnsupported, error, who + " is encrypted");
    }
    if (method != 0 && method != 8) {
      return fail(Status::kUnsupported, error,
                  who + " uses compression method " + std::to_string(method) +
                      " (supported: 0 stored, 8 deflate)");
    }
    // The local header repeats the name and has its own extra field; data follows it.
    if (local > size || size - local < kLocalSize || load32(data + local) != kLocalSig) {
      return fail(
          Status::kModelCorrupt, error,
          who + ": local header at offset " + std::to_string(local) + " is missing (truncated?)");
    }
    const uint8_t* l = data + local;
    const size_t l_name = load16(l + 26), l_extra = load16(l + 28);
    const uint64_t data_at = local + kLocalSize + l_name + l_extra;
    if (data_at > size || csize > size - data_at) {
      return fail(Status::kModelCorrupt, error,
                  who + ": " + std::to_string(csize) + " bytes of data at offset " +
                      std::to_string(data_at) + " run past the end of the file (truncated?)");
    }
    if (l_name != name_len || std::memcmp(l + kLocalSize, fname.data(), name_len) != 0) {
      return fail(Status::kModelCorrupt, error, who + ": local header names another file");
    }
    if (!fname.empty() && fname.back() == '/' && usize == 0) continue;  // a directory
    const uint8_t* payload = data + data_at;
    size_t payload_size = static_cast<size_t>(csize);
    if (method == 0) {
      if (csize != usize) {
        return fail(Status::kModelCorrupt, error,
                    who + ": stored entry with different sizes (" + std::to_string(csize) + " vs " +
                        std::to_string(usize) + ")");
      }
    } else {
      if (usize > csize * kMaxInflateRatio + 1024 ||
          usize > std::numeric_limits<size_t>::max() / 2) {
        return fail(Status::kModelCorrupt, error,
                    who + ": uncompressed size " + std::to_string(usize) + " is impossible for " +
                        std::to_string(csize) + " DEFLATE bytes");
      }
      inflated.assign(static_cast<size_t>(usize), 0);
      std::string why;
      if (!inflate_raw(payload, payload_size, &inflated, &why)) {
        return fail(Status::kModelCorrupt, error, who + ": " + why);
      }
      payload = inflated.data();
      payload_size = inflated.size();
    }
    const uint32_t got = zlib_crc32(payload, payload_size);
    if (got != crc) {
      char buf[80];
      std::snprintf(buf, sizeof(buf), "CRC-32 mismatch (recorded 0x%08x, data gives 0x%08x)",
                    static_cast<unsigned>(crc), static_cast<unsigned>(got));
      return fail(Status::kModelCorrupt, error, who + ": " + buf);
    }
    const std::string suffix = ".npy";
    if (fname.size() < suffix.size() ||
        fname.compare(fname.size() - suffix.size(), suffix.size(), suffix) != 0) {
      return fail(Status::kUnsupported, error, who + " is not an .npy array");
    }
    const std::string key = fname.substr(0, fname.size() - suffix.size());
    NpyArray arr;
    std::string why;
    const Status s = parse_npy(payload, payload_size, &arr, &why);
    if (s != Status::kOk) return fail(s, error, "array '" + printable(key) + "': " + why);
    if (!out->arrays.emplace(key, std::move(arr)).second) {
      return fail(Status::kModelCorrupt, error,
                  "array '" + printable(key) + "' appears twice in the archive");
    }
    out->names.push_back(key);
  }
  return Status::kOk;
}

Status read_npz(const std::string& path, NpzFile* out, std::string* error) {
  out->arrays.clear();
  out->names.clear();
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    return fail(Status::kInvalidArgument, error,
                "cannot open '" + path + "': " + std::strerror(errno));
  }
  std::vector<uint8_t> bytes;
  bool ok = fseeko(f, 0, SEEK_END) == 0;
  const off_t n = ok ? ftello(f) : -1;
  ok = n >= 0 && fseeko(f, 0, SEEK_SET) == 0;
  if (ok) {
    bytes.resize(static_cast<size_t>(n));
    ok = bytes.empty() || std::fread(bytes.data(), 1, bytes.size(), f) == bytes.size();
  }
  std::fclose(f);
  if (!ok) return fail(Status::kInvalidArgument, error, "cannot read '" + path + "'");
  std::string why;
  const Status s = parse_npz(bytes.data(), bytes.size(), out, &why);
  if (s != Status::kOk) return fail(s, error, "'" + path + "': " + why);
  return Status::kOk;
}

namespace {

void put_le(std::string* s, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::string npy_bytes(const NpyArray& a) {
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + ", ";
  if (a.shape.size() > 1) shape.resize(shape.size() - 2);
  if (a.shape.size() == 1) shape.resize(shape.size() - 1);
  shape += ")";
  std::string header = std::string("{'descr': '") + npy_dtype_name(a.dtype) +
                       "', 'fortran_order': False, 'shape': " + shape + ", }";
  // numpy pads the header with spaces and a newline so that the data starts 64-byte aligned
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  put_le(&out, header.size(), 2);
  out += header;
  out.append(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
  return out;
}

}  // namespace

Status write_npz(const std::string& path, const NpzFile& npz, std::string* error) {
  std::string body, directory;
  for (const std::string& name : npz.names) {
    const NpyArray* a = npz.find(name);
    if (a == nullptr) {
      *error = "write_npz: '" + name + "' is listed but has no array";
      return Status::kInvalidArgument;
    }
    if (a->bytes.size() != static_cast<size_t>(a->num_elements()) * npy_dtype_size(a->dtype)) {
      *error = "write_npz: array '" + name + "' has " + std::to_string(a->bytes.size()) +
               " bytes, not elements * dtype size";
      return Status::kInvalidArgument;
    }
    const std::string entry = name + ".npy";
    const std::string data = npy_bytes(*a);
    if (body.size() + data.size() >= 0xffffffffull || entry.size() > 0xffff) {
      *error = "write_npz: '" + name + "' would need zip64 (archives stay under 4 GiB)";
      return Status::kUnsupported;
    }
    const uint32_t crc = zlib_crc32(reinterpret_cast<const uint8_t*>(data.data()), data.size());
    const uint64_t offset = body.size();
    // Local header, then the central directory record: STORED, no extra fields, 1980-01-01.
    // Both carry the same fields from "version needed" to the name length.
    const auto common = [&](std::string* out) {
      put_le(out, 20, 2);    // version needed
      put_le(out, 0, 2);     // flags
      put_le(out, 0, 2);     // method: STORED
      put_le(out, 0, 2);     // time
      put_le(out, 0x21, 2);  // date
      put_le(out, crc, 4);
      put_le(out, data.size(), 4);  // compressed size
      put_le(out, data.size(), 4);  // uncompressed size
      put_le(out, entry.size(), 2);
    };
    put_le(&body, 0x04034b50, 4);
    common(&body);
    put_le(&body, 0, 2);  // extra length
    body += entry;
    body += data;
    put_le(&directory, 0x02014b50, 4);
    put_le(&directory, 20, 2);  // version made by
    common(&directory);
    for (int i = 0; i < 4; ++i) put_le(&directory, 0, 2);  // extra, comment, disk, internal attr
    put_le(&directory, 0, 4);                              // external attributes
    put_le(&directory, offset, 4);
    directory += entry;
  }
  std::string end;
  put_le(&end, 0x06054b50, 4);
  put_le(&end, 0, 2);
  put_le(&end, 0, 2);
  put_le(&end, npz.names.size(), 2);
  put_le(&end, npz.names.size(), 2);
  put_le(&end, directory.size(), 4);
  put_le(&end, body.size(), 4);
  put_le(&end, 0, 2);
  if (npz.names.size() > 0xffff) {
    *error = "write_npz: more than 65535 arrays";
    return Status::kUnsupported;
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  bool ok = f != nullptr;
  for (const std::string* part : {&body, &directory, &end}) {
    ok = ok && std::fwrite(part->data(), 1, part->size(), f) == part->size();
  }
  if (f != nullptr) ok = std::fclose(f) == 0 && ok;
  if (!ok) {
    *error = "cannot write '" + path + "': " + std::strerror(errno);
    return Status::kInvalidArgument;
  }
  return Status::kOk;
}

void NpzFile::add_float(const std::string& name, const std::vector<int64_t>& shape,
                        const std::vector<float>& values) {
  NpyArray& a = arrays[name];
  if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  a.dtype = NpyDType::kFloat32;
  a.shape = shape;
  a.bytes.resize(values.size() * sizeof(float));
  if (!values.empty()) std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
}

}  // namespace quant
}  // namespace deeptam
