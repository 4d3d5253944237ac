// libFuzzer target: parse_npz / parse_npy (quant/npz_reader.h) on arbitrary bytes must never
// crash, hang, read outside the buffer or allocate without bound; an accepted archive must hold
// self-consistent arrays (byte count = elements x dtype size, names unique and listed once).
// The input is parsed three ways: as an .npz, as a bare .npy, and as an .npz again after the
// CRC-32 of every STORED entry has been recomputed, so mutations of the .npy headers inside the
// zip get past the CRC check. Built with DEEPTAM_BUILD_FUZZERS=ON (clang).
#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "quant/npz_reader.h"

namespace {

uint16_t load16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t load32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
void store32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

void check_array(const deeptam::quant::NpyArray& a) {
  const int64_t n = a.num_elements();
  if (n < 0) std::abort();
  if (a.bytes.size() != static_cast<uint64_t>(n) * deeptam::quant::npy_dtype_size(a.dtype)) {
    std::abort();
  }
  std::vector<float> values;
  std::string error;
  if (deeptam::quant::npy_to_float(a, &values, &error) == deeptam::Status::kOk) {
    if (values.size() != static_cast<size_t>(n)) std::abort();
  } else if (error.empty()) {
    std::abort();
  }
}

void check_npz(const uint8_t* data, size_t size) {
  deeptam::quant::NpzFile npz;
  std::string error;
  if (deeptam::quant::parse_npz(data, size, &npz, &error) != deeptam::Status::kOk) {
    if (error.empty()) std::abort();  // every rejection names its reason
    return;
  }
  if (npz.names.size() != npz.arrays.size()) std::abort();
  for (const std::string& name : npz.names) {
    const deeptam::quant::NpyArray* a = npz.find(name);
    if (a == nullptr) std::abort();
    check_array(*a);
  }
}

void check_npy(const uint8_t* data, size_t size) {
  deeptam::quant::NpyArray a;
  std::string error;
  if (deeptam::quant::parse_npy(data, size, &a, &error) != deeptam::Status::kOk) {
    if (error.empty()) std::abort();
    return;
  }
  check_array(a);
}

// Recomputes the CRC-32 of STORED entries (central directory and local header) in place, where
// the records are in range. Zip64 sizes are not followed (the seeds are small).
void fix_stored_crcs(uint8_t* b, size_t size) {
  if (size < 22) return;
  size_t eocd = size;
  for (size_t i = size - 22 + 1; i-- > 0;) {
    if (load32(b + i) == 0x06054b50) {
      eocd = i;
      break;
    }
  }
  if (eocd == size) return;
  const uint32_t count = load16(b + eocd + 10);
  size_t pos = load32(b + eocd + 16);
  for (uint32_t k = 0; k < count; ++k) {
    if (pos > eocd || eocd - pos < 46 || load32(b + pos) != 0x02014b50) return;
    uint8_t* c = b + pos;
    const size_t name_len = load16(c + 28), extra_len = load16(c + 30),
                 comment_len = load16(c + 32);
    const uint32_t csize = load32(c + 20);
    const size_t local = load32(c + 42);
    pos += 46 + name_len + extra_len + comment_len;
    if (load16(c + 10) != 0 || local > size || size - local < 30) continue;
    uint8_t* l = b + local;
    const size_t data_at = local + 30 + load16(l + 26) + load16(l + 28);
    if (data_at > size || csize > size - data_at) continue;
    const auto crc = static_cast<uint32_t>(crc32(0L, b + data_at, static_cast<uInt>(csize)));
    store32(c + 16, crc);
    store32(l + 14, crc);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Exactly `size` bytes on the heap, so ASan flags any read past the end.
  std::vector<uint8_t> copy(data, data + size);
  check_npz(copy.data(), copy.size());
  check_npy(copy.data(), copy.size());
  fix_stored_crcs(copy.data(), copy.size());
  check_npz(copy.data(), copy.size());
  return 0;
}
