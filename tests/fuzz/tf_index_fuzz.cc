// libFuzzer target: parse_tf_index (quant/tf_checkpoint.h) on arbitrary bytes must never crash,
// hang, read outside the buffer or allocate without bound; an accepted index must describe
// self-consistent entries (sorted unique names, shard ids in range, sizes matching shapes).
// Built with DEEPTAM_BUILD_FUZZERS=ON (clang): -fsanitize=fuzzer,address,undefined. Seeds: the
// .index files of shared/data/tf_checkpoints (snappy and uncompressed blocks).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "quant/tf_checkpoint.h"

namespace {

void check(const uint8_t* data, size_t size, bool verify_crc) {
  deeptam::quant::TfBundleHeader header;
  std::vector<deeptam::quant::TfTensorInfo> tensors;
  std::string error;
  const deeptam::Status s =
      deeptam::quant::parse_tf_index(data, size, &header, &tensors, &error, verify_crc);
  if (s != deeptam::Status::kOk) {
    if (error.empty()) std::abort();  // every rejection names its reason
    return;
  }
  if (header.num_shards < 1 || header.endianness != 0) std::abort();
  for (size_t i = 0; i < tensors.size(); ++i) {
    const deeptam::quant::TfTensorInfo& t = tensors[i];
    if (i > 0 && !(tensors[i - 1].name < t.name)) std::abort();
    if (t.name.empty() || t.shard_id < 0 || t.shard_id >= header.num_shards) std::abort();
    if (t.offset < 0 || t.size < 0) std::abort();
    const size_t es = deeptam::quant::tf_dtype_size(t.dtype);
    if (es != 0 && !t.partitioned && t.num_elements() * static_cast<int64_t>(es) != t.size) {
      std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  check(data, size, /*verify_crc=*/true);
  // Without the block CRCs the mutations reach the snappy, block and protobuf decoders.
  check(data, size, /*verify_crc=*/false);
  return 0;
}
