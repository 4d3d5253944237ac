// Writes TensorFlow V2 checkpoint bundles (.index SSTable + data shards) for tests: the
// protobuf and LevelDB-block encoders, and a one-call writer of float32 variables.
#ifndef DEEPTAM_TESTS_SUPPORT_TF_BUNDLE_WRITER_H_
#define DEEPTAM_TESTS_SUPPORT_TF_BUNDLE_WRITER_H_

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace deeptam {
namespace test {
namespace tf_bundle {

void put_varint(std::string* s, uint64_t v);
void put_fixed32(std::string* s, uint32_t v);
void pb_varint(std::string* s, uint32_t field, uint64_t v);
void pb_bytes(std::string* s, uint32_t field, const std::string& b);
/// BundleHeaderProto with num_shards and endianness (0 = little).
std::string header_proto(int32_t shards, int32_t endianness = 0);
/// BundleEntryProto.
std::string entry_proto(int32_t dtype, const std::vector<int64_t>& shape, int32_t shard,
                        int64_t offset, int64_t size, uint32_t masked_crc);
/// LevelDB block: prefix-compressed keys, a restart every `restart_interval` entries.
std::string build_block(const std::vector<std::pair<std::string, std::string>>& kv,
                        int restart_interval = 2);
/// A whole .index: the (sorted) entries split into data blocks of `per_block` entries each.
std::vector<uint8_t> build_index(const std::vector<std::pair<std::string, std::string>>& kv,
                                 size_t per_block = 3);
/// Masked CRC32C of bytes, as BundleEntryProto stores it.
uint32_t mcrc(const std::vector<uint8_t>& b);

template <typename T>
std::vector<uint8_t> as_bytes(const std::vector<T>& v) {
  std::vector<uint8_t> b(v.size() * sizeof(T));
  if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

/// Writes <prefix>.index and <prefix>.data-00000-of-00001 holding float32 variables
/// name -> (shape, values). Returns false if a file cannot be written.
bool write_float_bundle(
    const std::string& prefix,
    const std::map<std::string, std::pair<std::vector<int64_t>, std::vector<float>>>& vars);

}  // namespace tf_bundle
}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_TF_BUNDLE_WRITER_H_
