// Writes the fuzz seed corpus (small valid models from tests/support/model_fixtures) into a
// directory: `dtq_fuzz_seeds [DIR]`, default tests/fuzz/corpus/dtq_reader_fuzz in the source tree.
#include <cstdio>
#include <string>
#include <vector>

#include "tests/support/model_fixtures.h"

namespace {

bool write(const std::string& path, const std::vector<uint8_t>& bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = !bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  return std::fclose(f) == 0 && ok;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir =
      argc > 1 ? argv[1] : std::string(DEEPTAM_SOURCE_DIR) + "/tests/fuzz/corpus/dtq_reader_fuzz";
  const struct {
    const char* name;
    std::vector<uint8_t> bytes;
  } seeds[] = {
      {"minimal.dtq", deeptam::test::make_minimal_model()},
      {"tiny_conv_s8.dtq", deeptam::test::make_tiny_conv_model_s8()},
      {"tiny_conv_f32.dtq", deeptam::test::make_tiny_conv_model_f32()},
  };
  for (const auto& s : seeds) {
    const std::string path = dir + "/" + s.name;
    if (!write(path, s.bytes)) {
      std::fprintf(stderr, "dtq_fuzz_seeds: cannot write %s\n", path.c_str());
      return 1;
    }
    std::printf("%s (%zu bytes)\n", path.c_str(), s.bytes.size());
  }
  return 0;
}
