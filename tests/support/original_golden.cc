#include "support/original_golden.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "quant/tf_checkpoint.h"

namespace deeptam {
namespace test {
namespace original_golden {

uint64_t name_key(const std::string& name) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : name) {
    h ^= c;
    h *= 0x100000001B3ull;
  }
  return h;
}

std::vector<float> generate(const std::string& name, size_t count, double scale, double offset) {
  std::vector<float> v(count);
  const uint64_t key = name_key(name);
  const float off = static_cast<float>(offset);
  for (size_t i = 0; i < count; ++i) {
    uint64_t z = key + (static_cast<uint64_t>(i) + 1) * 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    // Exact in double: 24 bits, a power-of-two scale and -1. The product is rounded to float
    // before the offset is added, so no fused multiply-add can change a value.
    const double t = (static_cast<double>(z >> 40) + 0.5) * 0x1p-23 - 1.0;
    const float prod = static_cast<float>(scale * t);
    v[i] = prod + off;
  }
  return v;
}

std::vector<float> Input::values() const {
  size_t n = 1;
  for (int64_t d : dims) n *= static_cast<size_t>(d);
  return generate(name, n, scale, offset);
}

const Input* Spec::input(const std::string& name) const {
  for (const Input& i : inputs) {
    if (i.name == name) return &i;
  }
  return nullptr;
}

namespace {

bool parse_double(const std::string& s, double* out) {
  char* end = nullptr;
  errno = 0;
  *out = std::strtod(s.c_str(), &end);  // hex floats: exact
  return errno == 0 && end != s.c_str() && *end == '\0';
}

bool parse_dims(const std::string& s, std::vector<int64_t>* dims) {
  std::stringstream ss(s);
  std::string part;
  while (std::getline(ss, part, 'x')) {
    char* end = nullptr;
    const long long d = std::strtoll(part.c_str(), &end, 10);
    if (end == part.c_str() || *end != '\0' || d <= 0) return false;
    dims->push_back(d);
  }
  return !dims->empty();
}

bool read_file(const std::string& path, std::vector<uint8_t>* bytes) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  bytes->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}

}  // namespace

bool read_spec(const std::string& dir, Spec* spec, std::string* error) {
  const std::string path = dir + "/generator.txt";
  std::ifstream f(path);
  if (!f) {
    *error = "cannot open " + path;
    return false;
  }
  std::string line;
  int no = 0;
  bool generator_ok = false;
  while (std::getline(f, line)) {
    ++no;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string kind, name, a, b, c, extra;
    ss >> kind >> name;
    const std::string where = path + ":" + std::to_string(no) + ": ";
    if (kind == "generator") {
      if (name != "deeptam-hash-v1") {
        *error = where + "unknown generator '" + name + "'";
        return false;
      }
      generator_ok = true;
    } else if (kind == "checkpoint") {
      spec->checkpoint = name;
    } else if (kind == "fill") {
      Fill fill{name};
      if (!(ss >> a >> b) || (ss >> extra) || !parse_double(a, &fill.scale) ||
          !parse_double(b, &fill.offset)) {
        *error = where + "expected 'fill NAME SCALE OFFSET'";
        return false;
      }
      spec->fills.push_back(fill);
    } else if (kind == "input") {
      Input in{name};
      if (!(ss >> a >> b >> c) || (ss >> extra) || !parse_dims(a, &in.dims) ||
          !parse_double(b, &in.scale) || !parse_double(c, &in.offset)) {
        *error = where + "expected 'input NAME DxDxD SCALE OFFSET'";
        return false;
      }
      spec->inputs.push_back(in);
    } else {
      *error = where + "unknown line kind '" + kind + "'";
      return false;
    }
  }
  if (!generator_ok || spec->checkpoint.empty()) {
    *error = path + ": missing 'generator' or 'checkpoint' line";
    return false;
  }
  return true;
}

bool rebuild_checkpoint(const std::string& fixture_dir, const Spec& spec,
                        const std::string& out_dir, std::string* prefix, std::string* error) {
  const std::string index_path = fixture_dir + "/" + spec.checkpoint + ".index";
  std::vector<uint8_t> index;
  if (!read_file(index_path, &index)) {
    *error = "cannot read " + index_path;
    return false;
  }
  quant::TfBundleHeader header;
  std::vector<quant::TfTensorInfo> tensors;
  if (quant::parse_tf_index(index.data(), index.size(), &header, &tensors, error) != Status::kOk) {
    *error = index_path + ": " + *error;
    return false;
  }
  if (header.num_shards != 1) {
    *error =
        index_path + ": expected one shard, the bundle has " + std::to_string(header.num_shards);
    return false;
  }
  *prefix = out_dir + "/" + spec.checkpoint;
  {
    std::ofstream out(*prefix + ".index", std::ios::binary);
    out.write(reinterpret_cast<const char*>(index.data()),
              static_cast<std::streamsize>(index.size()));
    if (!out) {
      *error = "cannot write " + *prefix + ".index";
      return false;
    }
  }
  std::vector<const Fill*> fill_of(tensors.size(), nullptr);
  for (const Fill& fill : spec.fills) {
    size_t i = 0;
    while (i < tensors.size() && tensors[i].name != fill.name) ++i;
    if (i == tensors.size()) {
      *error = "generator.txt fills '" + fill.name + "', which " + index_path + " does not hold";
      return false;
    }
    if (tensors[i].dtype != quant::kTfFloat) {
      *error = "generator.txt fills '" + fill.name + "', which is not float32";
      return false;
    }
    fill_of[i] = &fill;
  }
  const std::string data_path = *prefix + ".data-00000-of-00001";
  std::ofstream data(data_path, std::ios::binary | std::ios::trunc);
  int64_t end = 0;
  std::vector<uint8_t> zeros;
  for (size_t i = 0; i < tensors.size(); ++i) {
    const quant::TfTensorInfo& t = tensors[i];
    end = std::max(end, t.offset + t.size);
    uint32_t crc = 0;
    if (fill_of[i] != nullptr) {
      const std::vector<float> v = generate(t.name, static_cast<size_t>(t.num_elements()),
                                            fill_of[i]->scale, fill_of[i]->offset);
      data.seekp(t.offset);
      data.write(reinterpret_cast<const char*>(v.data()), t.size);
      crc = quant::crc32c(v.data(), static_cast<size_t>(t.size));
    } else {
      // Left unwritten (a hole of zeros): optimizer slots, global_step.
      zeros.assign(static_cast<size_t>(t.size), 0);
      crc = quant::crc32c(zeros.data(), zeros.size());
    }
    if (t.has_crc32c && quant::crc32c_mask(crc) != t.masked_crc32c) {
      *error = "tensor '" + t.name + "': the regenerated " +
               (fill_of[i] ? std::string("values") : std::string("zeros")) +
               " do not match the CRC32C TensorFlow stored (generator out of step with "
               "train/golden_values.py, or a stale generator.txt)";
      return false;
    }
  }
  data.close();
  if (!data) {
    *error = "cannot write " + data_path;
    return false;
  }
  // The tail of the shard may be zeros that were never written.
  if (::truncate(data_path.c_str(), static_cast<off_t>(end)) != 0) {
    *error = "cannot size " + data_path + " to " + std::to_string(end) + " bytes";
    return false;
  }
  return true;
}

std::vector<float> nhwc_channels(const std::vector<float>& nhwc, int64_t c_total, int64_t b,
                                 int64_t e) {
  std::vector<float> out;
  for (size_t p = 0; p < nhwc.size(); p += static_cast<size_t>(c_total)) {
    out.insert(out.end(), nhwc.begin() + static_cast<int64_t>(p) + b,
               nhwc.begin() + static_cast<int64_t>(p) + e);
  }
  return out;
}

std::vector<float> nhwc_concat(const std::vector<const std::vector<float>*>& parts,
                               const std::vector<std::vector<int64_t>>& dims) {
  const int64_t h = dims[0][2], w = dims[0][3];
  int64_t c_total = 0;
  for (const auto& d : dims) c_total += d[1];
  std::vector<float> out(static_cast<size_t>(h * w * c_total));
  int64_t c0 = 0;
  for (size_t p = 0; p < parts.size(); ++p) {
    const int64_t c = dims[p][1];
    for (int64_t k = 0; k < c; ++k)
      for (int64_t y = 0; y < h; ++y)
        for (int64_t x = 0; x < w; ++x) {
          out[static_cast<size_t>((y * w + x) * c_total + c0 + k)] =
              (*parts[p])[static_cast<size_t>((k * h + y) * w + x)];
        }
    c0 += c;
  }
  return out;
}

}  // namespace original_golden
}  // namespace test
}  // namespace deeptam
