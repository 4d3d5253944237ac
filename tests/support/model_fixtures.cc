#include "tests/support/model_fixtures.h"

#include <cstring>
#include <string>

#include "lib/core/dtq_format.h"

namespace deeptam {
namespace test {
namespace {

using quant::DtqWriter;
using quant::QuantSpec;

// Deterministic pseudo-random numbers (fixtures must serialize to the same bytes everywhere).
class Lcg {
 public:
  explicit Lcg(uint32_t seed) : s_(seed) {}
  uint32_t next() {
    s_ = s_ * 1664525u + 1013904223u;
    return s_ >> 8;
  }
  int8_t s8() { return static_cast<int8_t>(static_cast<int32_t>(next() % 255u) - 127); }
  float f32() { return static_cast<float>(static_cast<int32_t>(next() % 2001u) - 1000) / 4000.0f; }

 private:
  uint32_t s_;
};

int32_t float_bits(float f) {
  int32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

int64_t product(const std::vector<int32_t>& dims) {
  int64_t p = 1;
  for (int32_t d : dims) p *= d;
  return p;
}

struct Layer {
  bool s8;
  Lcg* rng;
  DtqWriter* w;

  // Weights, bias and (s8) requant table of a conv/fc with `cout` output channels.
  std::vector<int32_t> params(const std::string& name, std::vector<int32_t> wdims, int32_t cout) {
    const int64_t n = product(wdims);
    std::vector<int32_t> ids;
    if (s8) {
      std::vector<int8_t> wv(static_cast<size_t>(n));
      for (auto& v : wv) v = rng->s8();
      QuantSpec wq;
      for (int32_t o = 0; o < cout; ++o) {
        wq.scale.push_back(0.001f * static_cast<float>(o + 1));
        wq.zero_point.push_back(0);
      }
      ids.push_back(w->add_constant_s8(name + "/kernel", wdims, wv, wq));
      std::vector<int32_t> bv(static_cast<size_t>(cout));
      for (auto& v : bv) v = static_cast<int32_t>(rng->next() % 2001u) - 1000;
      ids.push_back(w->add_constant_s32(name + "/bias", {cout}, bv));
      std::vector<int32_t> rq;
      for (int32_t o = 0; o < cout; ++o) {
        const int32_t mult = (1 << 30) + static_cast<int32_t>(rng->next() % (1u << 30));
        rq.insert(rq.end(), {mult, -8 - (o % 3), (1 << 30) + 12345 * o, -11});
      }
      ids.push_back(w->add_constant_s32(name + "/requant", {cout, 4}, rq));
    } else {
      std::vector<float> wv(static_cast<size_t>(n));
      for (auto& v : wv) v = rng->f32();
      ids.push_back(w->add_constant_f32(name + "/kernel", wdims, wv));
      std::vector<float> bv(static_cast<size_t>(cout));
      for (auto& v : bv) v = rng->f32();
      ids.push_back(w->add_constant_f32(name + "/bias", {cout}, bv));
    }
    return ids;
  }

  int32_t act(const std::string& name, std::vector<int32_t> dims, float scale, int32_t zp) {
    return s8 ? w->add_activation(name, DType::kS8, std::move(dims),
                                  QuantSpec::per_tensor(scale, zp))
              : w->add_activation(name, DType::kF32, std::move(dims));
  }
};

DtqWriter make_tiny(bool s8) {
  DtqWriter w;
  Lcg rng(s8 ? 0x5EED5u : 0xF32F32u);
  Layer L{s8, &rng, &w};
  const int32_t lrelu = static_cast<int32_t>(Activation::kLeakyRelu);
  const int32_t relu = static_cast<int32_t>(Activation::kRelu);
  const int32_t alpha = float_bits(0.1f);

  const int32_t x = L.act("x", {1, 8, 8, 3}, 0.02f, -5);
  const std::vector<int32_t> p0 = L.params("conv0y", {4, 3, 3, 3}, 4);
  const int32_t y0 = L.act("conv0y", {1, 8, 8, 4}, 0.05f, 3);
  std::vector<int32_t> in = {x};
  in.insert(in.end(), p0.begin(), p0.end());
  w.add_op(OpType::kConv2d, "conv0y", in, {y0}, {1, 1, 1, 1, 1, 1, lrelu, alpha});

  const std::vector<int32_t> p1 = L.params("conv1y", {8, 3, 3, 4}, 8);
  const int32_t y1 = L.act("conv1y", {1, 4, 4, 8}, 0.07f, -128);
  in = {y0};
  in.insert(in.end(), p1.begin(), p1.end());
  w.add_op(OpType::kConv2d, "conv1y", in, {y1}, {2, 2, 0, 1, 0, 1, relu, 0});

  const std::vector<int32_t> p2 = L.params("upconv2", {4, 4, 4, 8}, 4);
  const int32_t y2 = L.act("upconv2", {1, 8, 8, 4}, 0.05f, 3);
  in = {y1};
  in.insert(in.end(), p2.begin(), p2.end());
  w.add_op(OpType::kTConv2d, "upconv2", in, {y2}, {2, 2, 1, 0, 1, 0, 0, 0});

  const int32_t y3 = L.act("add3", {1, 8, 8, 4}, 0.05f, 3);
  in = {y0, y2};
  if (s8) {
    in.push_back(
        w.add_constant_s32("add3/rescale", {3, 2}, {1 << 30, -1, 1 << 30, -1, (1 << 30) + 7, 0}));
  }
  w.add_op(OpType::kAdd, "add3", in, {y3});

  const int32_t y4 = L.act("concat4", {1, 8, 8, 8}, 0.05f, 3);
  w.add_op(OpType::kConcat, "concat4", {y3, y0}, {y4}, {3});

  const std::vector<int32_t> p5 = L.params("fc5", {10, 1, 1, 512}, 10);
  const int32_t out = L.act("fc5", {1, 1, 1, 10}, 0.1f, 0);
  in = {y4};
  in.insert(in.end(), p5.begin(), p5.end());
  w.add_op(OpType::kFullyConnected, "fc5", in, {out},
           {static_cast<int32_t>(FlattenOrder::kChannelMajor), 0, 0});

  w.set_inputs({x});
  w.set_outputs({out});
  w.set_meta("role", "test.tiny_conv");
  w.set_meta("resolution", "8x8");
  w.set_meta("precision", s8 ? "s8" : "f32");
  return w;
}

std::vector<uint8_t> serialize_or_empty(const DtqWriter& w) {
  std::vector<uint8_t> bytes;
  if (w.serialize(&bytes) != Status::kOk) bytes.clear();
  return bytes;
}

}  // namespace

DtqWriter make_tiny_conv_writer_s8() { return make_tiny(true); }
DtqWriter make_tiny_conv_writer_f32() { return make_tiny(false); }
std::vector<uint8_t> make_tiny_conv_model_s8() { return serialize_or_empty(make_tiny(true)); }
std::vector<uint8_t> make_tiny_conv_model_f32() { return serialize_or_empty(make_tiny(false)); }

std::vector<uint8_t> make_minimal_model() {
  DtqWriter w;
  const int32_t x = w.add_activation("x", DType::kF32, {1, 2, 2, 1});
  const int32_t y = w.add_activation("y", DType::kF32, {1, 4});
  w.add_op(OpType::kReshape, "flat", {x}, {y});
  w.set_inputs({x});
  w.set_outputs({y});
  return serialize_or_empty(w);
}

void AlignedBlob::assign(const void* p, size_t n) {
  storage_.assign(n + 64, 0);
  const uintptr_t base = reinterpret_cast<uintptr_t>(storage_.data());
  pad_ = static_cast<size_t>((64 - base % 64) % 64);
  size_ = n;
  if (n > 0) std::memcpy(storage_.data() + pad_, p, n);
}

Status parse_bytes(const std::vector<uint8_t>& bytes, AlignedBlob* storage, ModelView* out,
                   ErrorInfo* err) {
  storage->assign(bytes.data(), bytes.size());
  return ModelView::parse(storage->data(), storage->size(), out, err);
}

DtqWriter writer_from_model(const ModelView& m) {
  DtqWriter w;
  for (int32_t i = 0; i < m.num_tensors(); ++i) {
    const TensorInfo t = m.tensor(i);
    std::vector<int32_t> dims(t.dims, t.dims + t.rank);
    QuantSpec q;
    q.axis = t.quant.axis;
    for (int32_t k = 0; k < t.quant.count; ++k) {
      q.scale.push_back(t.quant.scale[k]);
      q.zero_point.push_back(t.quant.zero_point[k]);
    }
    if (t.is_constant) {
      const uint8_t* d = static_cast<const uint8_t*>(t.data);
      w.add_constant(t.name, t.dtype, dims, std::vector<uint8_t>(d, d + t.data_bytes), q,
                     t.packing);
    } else {
      w.add_activation(t.name, t.dtype, dims, q);
    }
  }
  for (int32_t i = 0; i < m.num_ops(); ++i) {
    const OpInfo o = m.op(i);
    int last = kMaxOpAttrs;
    while (last > 0 && o.attrs[last - 1] == 0) --last;
    w.add_op(o.type, o.name, std::vector<int32_t>(o.inputs, o.inputs + o.num_inputs),
             std::vector<int32_t>(o.outputs, o.outputs + o.num_outputs),
             std::vector<int32_t>(o.attrs, o.attrs + last));
  }
  std::vector<int32_t> ins, outs;
  for (int32_t i = 0; i < m.num_inputs(); ++i) ins.push_back(m.input(i));
  for (int32_t i = 0; i < m.num_outputs(); ++i) outs.push_back(m.output(i));
  w.set_inputs(ins);
  w.set_outputs(outs);
  for (int32_t i = 0; i < m.num_meta(); ++i) {
    const char* k = nullptr;
    const char* v = nullptr;
    m.meta_at(i, &k, &v);
    w.set_meta(k, v);
  }
  return w;
}

void fix_crcs(std::vector<uint8_t>* blob) {
  std::vector<uint8_t>& b = *blob;
  if (b.size() < sizeof(dtq::FileHeader)) return;
  dtq::FileHeader h;
  std::memcpy(&h, b.data(), sizeof h);
  const uint64_t count = h.section_count;
  if (count <= dtq::kMaxSections && sizeof h + count * sizeof(dtq::SectionEntry) <= b.size()) {
    for (uint64_t i = 0; i < count; ++i) {
      dtq::SectionEntry s;
      uint8_t* at = b.data() + sizeof h + i * sizeof s;
      std::memcpy(&s, at, sizeof s);
      if (s.offset <= b.size() && s.bytes <= b.size() - s.offset) {
        s.crc32 = dtq::crc32(b.data() + s.offset, static_cast<size_t>(s.bytes));
        std::memcpy(at, &s, sizeof s);
      }
    }
    h.section_table_crc32 =
        dtq::crc32(b.data() + sizeof h, static_cast<size_t>(count * sizeof(dtq::SectionEntry)));
  }
  std::memcpy(b.data(), &h, sizeof h);
  h.header_crc32 = dtq::crc32(b.data(), 36);
  std::memcpy(b.data(), &h, sizeof h);
}

uint64_t section_offset(const std::vector<uint8_t>& b, uint32_t kind) {
  if (b.size() < sizeof(dtq::FileHeader)) return 0;
  dtq::FileHeader h;
  std::memcpy(&h, b.data(), sizeof h);
  for (uint64_t i = 0; i < h.section_count && i < dtq::kMaxSections; ++i) {
    if (sizeof h + (i + 1) * sizeof(dtq::SectionEntry) > b.size()) break;
    dtq::SectionEntry s;
    std::memcpy(&s, b.data() + sizeof h + i * sizeof s, sizeof s);
    if (s.kind == kind) return s.offset;
  }
  return 0;
}

}  // namespace test
}  // namespace deeptam
