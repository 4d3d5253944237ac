// Reader for numpy .npz archives (numpy.savez: zip entries STORED; numpy.savez_compressed:
// DEFLATE, decoded with zlib) of .npy arrays (format versions 1.0, 2.0 and 3.0).
//
// Supported dtypes: <f4, <f8, <i4, <i8, |u1, |i1 (C order); |b1 reads as |u1 (0/1) and |S<n>
// as |u1 with a trailing dimension n. Big-endian arrays, fortran_order=True,
// structured/object/other dtypes are rejected with a message naming the entry and the reason.
// Zip64 records (numpy writes zip64 local headers) are understood; every entry's CRC-32 and
// sizes are verified.
//
// Host code (quant/): allocates freely, never throws across its API.
#ifndef DEEPTAM_QUANT_NPZ_READER_H_
#define DEEPTAM_QUANT_NPZ_READER_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "deeptam/status.h"

namespace deeptam {
namespace quant {

/// Element type of an .npy array.
enum class NpyDType : uint8_t { kFloat32, kFloat64, kInt32, kInt64, kUInt8, kInt8, kFloat16 };

/// The numpy descr string ("<f4", "|u1", ...) of a dtype.
const char* npy_dtype_name(NpyDType t);
/// Bytes per element (1, 2, 4 or 8).
size_t npy_dtype_size(NpyDType t);

/// One array: shape outermost first (empty for a 0-d array), bytes little-endian in C order,
/// exactly num_elements() * npy_dtype_size(dtype) of them.
struct NpyArray {
  NpyDType dtype = NpyDType::kFloat32;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;
  int64_t num_elements() const;
};

/// The arrays of one archive, keyed by entry name without the ".npy" suffix (numpy's key,
/// e.g. "net_F1/conv1/kernel"). `names` keeps the archive order.
struct NpzFile {
  std::map<std::string, NpyArray> arrays;
  std::vector<std::string> names;

  /// The array called `name`, or nullptr.
  const NpyArray* find(const std::string& name) const;
  /// Copies array `name` as float32 (float64 is rounded to nearest float32) into *values and its
  /// shape into *shape (may be nullptr). kInvalidArgument: no such array; kUnsupported: an
  /// integer dtype (*error names it).
  Status get_float(const std::string& name, std::vector<float>* values, std::vector<int64_t>* shape,
                   std::string* error) const;
  /// Adds (or replaces) a float32 array `name` (appended to `names` when new).
  void add_float(const std::string& name, const std::vector<int64_t>& shape,
                 const std::vector<float>& values);
};

/// Reads the .npz file at `path` into *out (replacing its contents). kInvalidArgument: the file
/// cannot be opened; kModelCorrupt: not a zip, truncated, CRC/size mismatch, bad DEFLATE data or
/// a malformed .npy header; kUnsupported: an entry that is not .npy, a zip feature (encryption,
/// other compression methods, multi-disk), or an unsupported array (dtype, byte order, fortran
/// order). *error names the entry and the problem. Thread safe (no shared state).
Status read_npz(const std::string& path, NpzFile* out, std::string* error);

/// As read_npz(), from bytes in memory.
Status parse_npz(const uint8_t* data, size_t size, NpzFile* out, std::string* error);

/// Parses one .npy file held in memory. Errors as read_npz().
Status parse_npy(const uint8_t* data, size_t size, NpyArray* out, std::string* error);

/// Writes `npz` as numpy.savez does (STORED entries, .npy version 1.0, arrays in `names` order),
/// readable by numpy.load and read_npz(). kUnsupported beyond plain zip limits (4 GiB, 65535
/// arrays); kInvalidArgument when the file cannot be written (*error names it).
Status write_npz(const std::string& path, const NpzFile& npz, std::string* error);

/// Converts an array to float32 (kFloat32 copied, kFloat64 rounded). Other dtypes: kUnsupported.
Status npy_to_float(const NpyArray& a, std::vector<float>* values, std::string* error);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_NPZ_READER_H_
