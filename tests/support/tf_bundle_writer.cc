#include "support/tf_bundle_writer.h"

#include <fstream>

#include "quant/tf_checkpoint.h"

namespace deeptam {
namespace test {
namespace tf_bundle {

using quant::crc32c;
using quant::crc32c_mask;

void put_varint(std::string* s, uint64_t v) {
  while (v >= 0x80) {
    s->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  s->push_back(static_cast<char>(v));
}
void put_fixed32(std::string* s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s->push_back(static_cast<char>(v >> (8 * i)));
}
void pb_varint(std::string* s, uint32_t field, uint64_t v) {
  put_varint(s, field << 3);
  put_varint(s, v);
}
void pb_bytes(std::string* s, uint32_t field, const std::string& b) {
  put_varint(s, (field << 3) | 2);
  put_varint(s, b.size());
  s->append(b);
}

std::string header_proto(int32_t shards, int32_t endianness) {
  std::string h, ver;
  pb_varint(&h, 1, static_cast<uint64_t>(shards));
  if (endianness != 0) pb_varint(&h, 2, static_cast<uint64_t>(endianness));
  pb_varint(&ver, 1, 1);
  pb_bytes(&h, 3, ver);
  return h;
}

std::string entry_proto(int32_t dtype, const std::vector<int64_t>& shape, int32_t shard,
                        int64_t offset, int64_t size, uint32_t masked_crc) {
  std::string e, sh;
  pb_varint(&e, 1, static_cast<uint64_t>(dtype));
  for (int64_t d : shape) {
    std::string dim;
    pb_varint(&dim, 1, static_cast<uint64_t>(d));
    pb_bytes(&sh, 2, dim);
  }
  pb_bytes(&e, 2, sh);
  if (shard != 0) pb_varint(&e, 3, static_cast<uint64_t>(shard));
  if (offset != 0) pb_varint(&e, 4, static_cast<uint64_t>(offset));
  pb_varint(&e, 5, static_cast<uint64_t>(size));
  put_varint(&e, (6 << 3) | 5);
  put_fixed32(&e, masked_crc);
  return e;
}

// LevelDB block: prefix-compressed keys, a restart every `restart_interval` entries.
std::string build_block(const std::vector<std::pair<std::string, std::string>>& kv,
                        int restart_interval) {
  std::string b, prev;
  std::vector<uint32_t> restarts;
  for (size_t i = 0; i < kv.size(); ++i) {
    size_t shared = 0;
    if (i % static_cast<size_t>(restart_interval) == 0) {
      restarts.push_back(static_cast<uint32_t>(b.size()));
    } else {
      while (shared < prev.size() && shared < kv[i].first.size() &&
             prev[shared] == kv[i].first[shared]) {
        ++shared;
      }
    }
    put_varint(&b, shared);
    put_varint(&b, kv[i].first.size() - shared);
    put_varint(&b, kv[i].second.size());
    b += kv[i].first.substr(shared);
    b += kv[i].second;
    prev = kv[i].first;
  }
  if (restarts.empty()) restarts.push_back(0);
  for (uint32_t r : restarts) put_fixed32(&b, r);
  put_fixed32(&b, static_cast<uint32_t>(restarts.size()));
  return b;
}

// A whole .index: the entries split into data blocks of `per_block` entries each.
std::vector<uint8_t> build_index(const std::vector<std::pair<std::string, std::string>>& kv,
                                 size_t per_block) {
  std::string file;
  auto add_block = [&](const std::string& contents) {
    const uint64_t off = file.size();
    file += contents;
    file.push_back(0);  // no compression
    std::string crc_in = contents + std::string(1, '\0');
    put_fixed32(&file, crc32c_mask(crc32c(crc_in.data(), crc_in.size())));
    std::string handle;
    put_varint(&handle, off);
    put_varint(&handle, contents.size());
    return handle;
  };
  std::vector<std::pair<std::string, std::string>> index_kv;
  for (size_t i = 0; i < kv.size(); i += per_block) {
    std::vector<std::pair<std::string, std::string>> part(
        kv.begin() + static_cast<std::ptrdiff_t>(i),
        kv.begin() + static_cast<std::ptrdiff_t>(std::min(kv.size(), i + per_block)));
    index_kv.emplace_back(part.back().first, add_block(build_block(part)));
  }
  const std::string meta = add_block(build_block({}));
  const std::string index = add_block(build_block(index_kv, 1));
  std::string footer = meta + index;
  footer.resize(40, '\0');
  put_fixed32(&footer, 0x8b80fb57u);
  put_fixed32(&footer, 0xdb477524u);
  file += footer;
  return std::vector<uint8_t>(file.begin(), file.end());
}

uint32_t mcrc(const std::vector<uint8_t>& b) { return crc32c_mask(crc32c(b.data(), b.size())); }

bool write_float_bundle(
    const std::string& prefix,
    const std::map<std::string, std::pair<std::vector<int64_t>, std::vector<float>>>& vars) {
  constexpr int32_t kTfFloat = 1;
  std::vector<uint8_t> shard;
  std::vector<std::pair<std::string, std::string>> kv = {{"", header_proto(1)}};
  for (const auto& [name, var] : vars) {  // std::map: sorted keys, as the SSTable needs
    const std::vector<uint8_t> bytes = as_bytes(var.second);
    kv.emplace_back(name, entry_proto(kTfFloat, var.first, 0, static_cast<int64_t>(shard.size()),
                                      static_cast<int64_t>(bytes.size()), mcrc(bytes)));
    shard.insert(shard.end(), bytes.begin(), bytes.end());
  }
  const std::vector<uint8_t> index = build_index(kv, 16);
  std::ofstream fi(prefix + ".index", std::ios::binary);
  std::ofstream fd(prefix + ".data-00000-of-00001", std::ios::binary);
  fi.write(reinterpret_cast<const char*>(index.data()), static_cast<std::streamsize>(index.size()));
  fd.write(reinterpret_cast<const char*>(shard.data()), static_cast<std::streamsize>(shard.size()));
  return fi.good() && fd.good();
}

}  // namespace tf_bundle
}  // namespace test
}  // namespace deeptam
