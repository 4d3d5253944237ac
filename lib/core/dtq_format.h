// On-disk layout of .dtq model files, version 1 (docs/model-format.md is the prose version).
// Shared by the reader (lib/core/model.cc) and the writer (quant/dtq_writer.cc).
// All integers little-endian; records are plain structs copied with memcpy (never cast in place,
// so a hostile file cannot cause unaligned or out-of-bounds reads).
#ifndef DEEPTAM_LIB_CORE_DTQ_FORMAT_H_
#define DEEPTAM_LIB_CORE_DTQ_FORMAT_H_

#include <cstddef>
#include <cstdint>

namespace deeptam {
namespace dtq {

constexpr char kMagic[8] = {'D', 'T', 'Q', 'M', 'O', 'D', 'E', 'L'};
constexpr uint16_t kVersionMajor = 1;  // readers reject any other major version
constexpr uint16_t kVersionMinor = 0;  // readers accept any minor version (additive changes)
constexpr uint32_t kDataAlignment = 64;
constexpr uint32_t kSectionAlignment = 64;
constexpr uint32_t kMaxSections = 16;
constexpr uint32_t kMaxTensors = 1u << 16;
constexpr uint32_t kMaxOps = 1u << 15;
constexpr int64_t kMaxTensorElements = int64_t{1} << 31;

/// File bytes [0, 64).
struct FileHeader {
  char magic[8];
  uint16_t version_major;
  uint16_t version_minor;
  uint32_t header_bytes;         ///< sizeof(FileHeader) == 64
  uint64_t file_bytes;           ///< total size of the file
  uint32_t section_count;        ///< entries in the section table that follows the header
  uint32_t flags;                ///< 0 in version 1
  uint32_t section_table_crc32;  ///< CRC-32 of the section table bytes
  uint32_t header_crc32;         ///< CRC-32 of header bytes [0, 36), i.e. all fields above
  uint8_t reserved[24];          ///< zero (bytes [40, 64))
};
static_assert(sizeof(FileHeader) == 64, "FileHeader layout");

enum class SectionKind : uint32_t {
  kMeta = 1,     ///< key\0value\0 pairs (UTF-8); count = number of pairs
  kStrings = 2,  ///< NUL-terminated names referenced by tensors and ops
  kTensors = 3,  ///< TensorRecord[count]
  kOps = 4,      ///< OpRecord[count], in execution (topological) order
  kQuant = 5,    ///< per tensor: float scale[n] then int32 zero_point[n], 4-byte aligned
  kData = 6,     ///< constant tensor bytes, each at a 64-byte aligned file offset
  kIo = 7,       ///< uint32 num_inputs, uint32 num_outputs, then that many tensor ids
};

/// Section table entry, 32 bytes. Sections start at 64-byte aligned offsets and do not overlap.
struct SectionEntry {
  uint32_t kind;  ///< SectionKind
  uint32_t count;
  uint64_t offset;  ///< absolute file offset
  uint64_t bytes;
  uint32_t crc32;  ///< CRC-32 (IEEE, zlib polynomial) of the section bytes
  uint32_t reserved;
};
static_assert(sizeof(SectionEntry) == 32, "SectionEntry layout");

enum class TensorRole : uint8_t {
  kActivation = 0,  ///< produced by an op or a graph input; lives in the arena or caller memory
  kConstant = 1,    ///< weights, biases, tables; bytes in the DATA section, used in place
};

/// Tensor table entry, 64 bytes.
struct TensorRecord {
  uint32_t name_offset;   ///< into STRINGS, NUL-terminated
  uint8_t dtype;          ///< DType
  uint8_t rank;           ///< 0..4; dims beyond rank are 1
  uint8_t role;           ///< TensorRole
  uint8_t quant_axis;     ///< axis of per-channel params (< rank)
  uint32_t quant_count;   ///< 0 (none), 1 (per tensor) or dims[quant_axis]
  uint32_t quant_offset;  ///< byte offset into QUANT of scale[quant_count], zp[quant_count] follow
  int32_t dims[4];        ///< logical shape, outermost first (NHWC for rank 4; OHWI weights)
  uint64_t data_offset;   ///< constants: absolute file offset, 64-byte aligned; else 0
  uint64_t data_bytes;    ///< constants: elements * dtype size; else 0
  uint32_t packing;       ///< weight packing id (0 = plain OHWI); see docs/model-format.md
  uint32_t flags;         ///< 0 in version 1
  uint8_t reserved[8];
};
static_assert(sizeof(TensorRecord) == 64, "TensorRecord layout");

/// Op list entry, 128 bytes.
struct OpRecord {
  uint16_t type;  ///< OpType
  uint8_t num_inputs;
  uint8_t num_outputs;
  uint32_t name_offset;  ///< into STRINGS
  uint32_t inputs[8];    ///< tensor ids; entries >= num_inputs are 0
  uint32_t outputs[2];
  int32_t attrs[16];  ///< meaning per op (lib/ops/<op>.cc); unused words are 0
  uint8_t reserved[16];
};
static_assert(sizeof(OpRecord) == 128, "OpRecord layout");

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), as zlib's crc32(). `crc` chains calls.
uint32_t crc32(const void* data, size_t bytes, uint32_t crc = 0);

}  // namespace dtq
}  // namespace deeptam

#endif  // DEEPTAM_LIB_CORE_DTQ_FORMAT_H_
