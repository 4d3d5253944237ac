// The golden fixtures of the original DeepTAM TensorFlow graphs (tests/golden/original, written by
// train/make_original_golden.py; docs/golden-original.md): the deterministic value generator
// (the C++ twin of train/golden_values.py), the generator.txt reader, and the rebuild of a
// checkpoint's .data shard from the stored .index.
#ifndef DEEPTAM_TESTS_SUPPORT_ORIGINAL_GOLDEN_H_
#define DEEPTAM_TESTS_SUPPORT_ORIGINAL_GOLDEN_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace deeptam {
namespace test {
namespace original_golden {

/// FNV-1a 64 of the name's bytes (the generator's per-name key).
uint64_t name_key(const std::string& name);

/// value[i] = float(float(scale * t_i) + float(offset)), t_i uniform in (-1, 1) from a SplitMix64
/// finalizer of name_key(name) + (i + 1) * 0x9E3779B97F4A7C15 (docs/golden-original.md).
std::vector<float> generate(const std::string& name, size_t count, double scale, double offset);

struct Fill {
  std::string name;
  double scale = 0, offset = 0;
};
struct Input {
  std::string name;
  std::vector<int64_t> dims;  ///< NCHW, as the original graph has it
  double scale = 0, offset = 0;
  std::vector<float> values() const;
};

/// generator.txt of one fixture folder.
struct Spec {
  std::string checkpoint;  ///< prefix name, e.g. "snapshot-300000"
  std::vector<Fill> fills;
  std::vector<Input> inputs;
  const Input* input(const std::string& name) const;
};

/// Reads `<dir>/generator.txt`. False with *error naming the file and line.
bool read_spec(const std::string& dir, Spec* spec, std::string* error);

/// Copies `<fixture_dir>/<checkpoint>.index` to `<out_dir>/<checkpoint>.index` and writes the
/// single shard `<out_dir>/<checkpoint>.data-00000-of-00001`: the generated values of every fill
/// tensor at its offset, zeros elsewhere. Every tensor's data CRC32C is checked against the index
/// TensorFlow wrote, so a generator that drifts from golden_values.py fails here, naming the
/// tensor. *prefix = the checkpoint path to give `deeptam convert`.
bool rebuild_checkpoint(const std::string& fixture_dir, const Spec& spec,
                        const std::string& out_dir, std::string* prefix, std::string* error);

/// Channels [b, e) of an NHWC buffer with c_total channels per pixel.
std::vector<float> nhwc_channels(const std::vector<float>& nhwc, int64_t c_total, int64_t b,
                                 int64_t e);

/// NCHW [1,C,H,W] arrays -> one NHWC buffer with their channels concatenated in order.
std::vector<float> nhwc_concat(const std::vector<const std::vector<float>*>& parts,
                               const std::vector<std::vector<int64_t>>& dims);

}  // namespace original_golden
}  // namespace test
}  // namespace deeptam

#endif  // DEEPTAM_TESTS_SUPPORT_ORIGINAL_GOLDEN_H_
