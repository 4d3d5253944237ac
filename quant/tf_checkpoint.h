// Reader for TensorFlow V2 checkpoints (the "tensor bundle" format written by tf.train.Saver /
// tf.train.Checkpoint): `<prefix>.index` plus `<prefix>.data-0000K-of-0000N` shards.
//
// The .index is a LevelDB-style SSTable (data blocks of prefix-compressed keys with restart
// points, an index block, an empty metaindex block, a 48-byte footer with the magic
// 0xdb4775248b80fb57; every block is followed by a compression byte, 0 = none or 1 = snappy, and a
// masked CRC32C). Key "" holds a BundleHeaderProto; every other key is a tensor name mapped to a
// BundleEntryProto. Both protobufs are decoded by hand from the wire format. Every block CRC and
// every tensor's data CRC32C is verified.
//
// Host code (quant/): allocates freely, never throws across its API.
#ifndef DEEPTAM_QUANT_TF_CHECKPOINT_H_
#define DEEPTAM_QUANT_TF_CHECKPOINT_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "deeptam/status.h"

namespace deeptam {
namespace quant {

/// TensorFlow DataType enum values (tensorflow/core/framework/types.proto) that the reader names.
/// Other values are kept as read and reported by tf_dtype_name() as "dtype(N)".
enum TfDType : int32_t {
  kTfInvalid = 0,
  kTfFloat = 1,
  kTfDouble = 2,
  kTfInt32 = 3,
  kTfUInt8 = 4,
  kTfInt16 = 5,
  kTfInt8 = 6,
  kTfString = 7,
  kTfComplex64 = 8,
  kTfInt64 = 9,
  kTfBool = 10,
  kTfBFloat16 = 14,
  kTfUInt16 = 17,
  kTfComplex128 = 18,
  kTfHalf = 19,
  kTfUInt32 = 22,
  kTfUInt64 = 23,
};

/// "float32", "float64", "int32", "string", ... or "dtype(N)" for values not listed above.
std::string tf_dtype_name(int32_t dtype);

/// Bytes per element of a fixed-size dtype; 0 for string, invalid and unknown dtypes.
size_t tf_dtype_size(int32_t dtype);

/// The BundleHeaderProto stored under key "".
struct TfBundleHeader {
  int32_t num_shards = 0;
  int32_t endianness = 0;        ///< 0 = little (the only one the reader accepts), 1 = big
  int32_t version_producer = 0;  ///< VersionDef.producer (1 for every TF release so far)
  int32_t version_min_consumer = 0;
};

/// One BundleEntryProto, i.e. one tensor of the checkpoint.
struct TfTensorInfo {
  std::string name;
  int32_t dtype = kTfInvalid;  ///< a TfDType value (reference types are reported as stored)
  std::vector<int64_t> shape;  ///< outermost first; empty for a scalar
  int32_t shard_id = 0;
  int64_t offset = 0;          ///< byte offset in the shard
  int64_t size = 0;            ///< byte count in the shard
  uint32_t masked_crc32c = 0;  ///< masked CRC32C of the stored bytes (string: TF's layout)
  bool has_crc32c = false;
  bool partitioned = false;  ///< has TensorSliceProto slices (not readable by this reader)
  /// Number of elements (1 for a scalar). The parser guarantees it fits in int64.
  int64_t num_elements() const;
};

/// Parses a whole .index file held in memory: footer, block trailers (CRC, snappy), keys,
/// header and entries. On success `*tensors` holds every entry except the header, in key order.
/// Checks done here: footer magic and handles inside the file, block CRCs, snappy decoding,
/// restart arrays, strictly increasing keys, a header entry first, known wire types, non-negative
/// shapes/offsets/sizes, size == elements * dtype size for fixed-size dtypes, shard_id <
/// num_shards. Returns kModelCorrupt (message in *error) for malformed input, kUnsupported for a
/// big-endian bundle. Pure function of its input; thread safe. This is the fuzz entry point.
/// `verify_block_crc` = false skips the block CRC checks (LevelDB's verify_checksums option); it
/// exists so the fuzzer reaches the decoders behind the CRC, and production code leaves it on.
Status parse_tf_index(const uint8_t* data, size_t size, TfBundleHeader* header,
                      std::vector<TfTensorInfo>* tensors, std::string* error,
                      bool verify_block_crc = true);

/// CRC-32C (Castagnoli), as used by LevelDB and TensorFlow; `crc` continues a previous value.
uint32_t crc32c(const void* data, size_t bytes, uint32_t crc = 0);
/// LevelDB/TensorFlow CRC masking: ((crc >> 15) | (crc << 17)) + 0xa282ead8.
uint32_t crc32c_mask(uint32_t crc);

/// An opened checkpoint. open() reads and validates the .index completely and checks that every
/// shard file exists and holds every tensor's byte range; the shards themselves are read on
/// demand by the read_* calls, which verify the data CRC32C each time. The object owns no open
/// file handles between calls. After a successful open() the const methods may be called from
/// several threads at once.
class TfCheckpoint {
 public:
  /// `prefix` is the checkpoint path without extension, e.g. ".../variables/variables" or
  /// ".../first_attempt" (a trailing ".index" is accepted and stripped). Replaces any previous
  /// state. Returns kInvalidArgument if `<prefix>.index` or a shard file cannot be opened,
  /// kModelCorrupt for a malformed index or a tensor range beyond its shard, kUnsupported for
  /// a big-endian bundle. On failure the object is left empty and *error names the problem.
  Status open(const std::string& prefix, std::string* error);

  /// Every tensor (the header excluded), sorted by name. Empty before a successful open().
  const std::vector<TfTensorInfo>& tensors() const { return tensors_; }
  const TfBundleHeader& header() const { return header_; }
  /// The entry called `name`, or nullptr.
  const TfTensorInfo* find(const std::string& name) const;
  /// `<prefix>.data-0000K-of-0000N` for shard K.
  std::string shard_path(int32_t shard_id) const;

  /// Reads a float32 tensor into *values (row-major, TF layout) and its shape into *shape (may
  /// be nullptr). kInvalidArgument: no such tensor (or the shard went missing since open);
  /// kUnsupported: the tensor is not float32 or is partitioned; kModelCorrupt: short read or
  /// data CRC mismatch.
  Status read_float(const std::string& name, std::vector<float>* values,
                    std::vector<int64_t>* shape, std::string* error) const;

  /// Reads the stored bytes of a fixed-size dtype tensor (any dtype with tf_dtype_size() > 0),
  /// little-endian, after verifying the data CRC. Errors as read_float().
  Status read_raw(const std::string& name, std::vector<uint8_t>* bytes, std::string* error) const;

  /// Reads a string tensor (TF layout: varint64 lengths, masked CRC of the lengths, the bytes),
  /// verifying both the length checksum and the entry CRC. Errors as read_float().
  Status read_strings(const std::string& name, std::vector<std::string>* values,
                      std::string* error) const;

 private:
  Status read_bytes(const TfTensorInfo& t, std::vector<uint8_t>* bytes, std::string* error) const;
  const TfTensorInfo* lookup(const std::string& name, std::string* error) const;

  std::string prefix_;
  TfBundleHeader header_;
  std::vector<TfTensorInfo> tensors_;
};

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_TF_CHECKPOINT_H_
