// Op-specific validation (lib/ops/<op>.cc, through lib/core/op_validate.cc) and graph order checks
// of ModelView::parse: valid single-op graphs of every op type are accepted, and each broken rule
// is named.
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "deeptam/model.h"
#include "quant/dtq_writer.h"
#include "tests/support/model_fixtures.h"

namespace deeptam {
namespace {

using quant::DtqWriter;
using quant::QuantSpec;

struct Result {
  Status status;
  std::string message;
};

Result build(const std::function<void(DtqWriter&)>& f) {
  DtqWriter w;
  f(w);
  std::vector<uint8_t> bytes;
  std::string error;
  if (w.serialize(&bytes, &error) != Status::kOk) return {Status::kInvalidArgument, error};
  test::AlignedBlob blob;
  ModelView m;
  ErrorInfo err;
  const Status s = test::parse_bytes(bytes, &blob, &m, &err);
  return {s, err.message()};
}

#define EXPECT_VALID(r) EXPECT_EQ((r).status, Status::kOk) << (r).message
#define EXPECT_INVALID(r, text)                                        \
  do {                                                                 \
    const Result r_ = (r);                                             \
    EXPECT_EQ(r_.status, Status::kModelCorrupt) << r_.message;         \
    EXPECT_NE(r_.message.find(text), std::string::npos) << r_.message; \
  } while (0)

QuantSpec qs(float s = 0.05f, int32_t zp = 0) { return QuantSpec::per_tensor(s, zp); }

int32_t f32_bits(float f) {
  int32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

struct ConvSpec {
  std::vector<int32_t> in = {1, 8, 8, 3};
  std::vector<int32_t> w = {4, 3, 3, 3};
  std::vector<int32_t> out = {1, 8, 8, 4};
  std::vector<int32_t> attrs = {1, 1, 1, 1, 1, 1, 0, 0};
  OpType type = OpType::kConv2d;
  int32_t bias = -1;  // bias length; -1: w[0]
  int32_t requant_mult = 1 << 30;
  bool s8 = true;
  DType in_dtype = DType::kS8;
};

std::function<void(DtqWriter&)> conv(const ConvSpec& c) {
  return [c](DtqWriter& w) {
    const int64_t wn = int64_t{c.w[0]} * c.w[1] * c.w[2] * c.w[3];
    const int32_t cout = c.w[0];
    const int32_t nb = c.bias < 0 ? cout : c.bias;
    int32_t x, k, b, y;
    std::vector<int32_t> in;
    if (c.s8) {
      x = w.add_activation("x", c.in_dtype, c.in, qs(0.02f, c.in_dtype == DType::kU8 ? 128 : 0));
      k = w.add_constant_s8("w", c.w, std::vector<int8_t>(static_cast<size_t>(wn), 1));
      b = w.add_constant_s32("b", {nb}, std::vector<int32_t>(static_cast<size_t>(nb), 0));
      std::vector<int32_t> rq;
      for (int32_t o = 0; o < cout; ++o) rq.insert(rq.end(), {c.requant_mult, -5, 1 << 30, -5});
      const int32_t r = w.add_constant_s32("rq", {cout, 4}, rq);
      y = w.add_activation("y", DType::kS8, c.out, qs());
      in = {x, k, b, r};
    } else {
      x = w.add_activation("x", DType::kF32, c.in);
      k = w.add_constant_f32("w", c.w, std::vector<float>(static_cast<size_t>(wn), 0.5f));
      b = w.add_constant_f32("b", {nb}, std::vector<float>(static_cast<size_t>(nb), 0.0f));
      y = w.add_activation("y", DType::kF32, c.out);
      in = {x, k, b};
    }
    w.add_op(c.type, "conv", in, {y}, c.attrs);
    w.set_inputs({x});
    w.set_outputs({y});
  };
}

TEST(ModelOps, FixturesAreValid) {
  for (const auto& bytes : {test::make_tiny_conv_model_s8(), test::make_tiny_conv_model_f32(),
                            test::make_minimal_model()}) {
    ASSERT_FALSE(bytes.empty());
    test::AlignedBlob blob;
    ModelView m;
    ErrorInfo err;
    EXPECT_EQ(test::parse_bytes(bytes, &blob, &m, &err), Status::kOk) << err.message();
  }
}

TEST(ModelOps, Conv2d) {
  EXPECT_VALID(build(conv({})));
  ConvSpec f;
  f.s8 = false;
  EXPECT_VALID(build(conv(f)));
  ConvSpec u8;
  u8.in_dtype = DType::kU8;
  EXPECT_VALID(build(conv(u8)));
  ConvSpec c;
  c.out = {1, 8, 8, 5};
  c.w = {5, 3, 3, 3};
  c.out = {1, 8, 8, 4};
  EXPECT_INVALID(build(conv(c)),
                 "op 0 'conv' (conv2d): output dims [1,8,8,4] do not match computed [1,8,8,5]");
  c = {};
  c.attrs = {2, 2, 0, 1, 0, 1, 0, 0};  // TF SAME, stride 2: 8 -> 4
  c.out = {1, 4, 4, 4};
  EXPECT_VALID(build(conv(c)));
  c.out = {1, 5, 4, 4};
  EXPECT_INVALID(build(conv(c)), "do not match computed [1,4,4,4]");
  c = {};
  c.attrs[0] = 0;
  EXPECT_INVALID(build(conv(c)), "strides 0x1 (must be >= 1)");
  c = {};
  c.attrs[2] = 3;
  EXPECT_INVALID(build(conv(c)), "pad_top 3 outside [0, 3)");
  c = {};
  c.attrs[5] = -1;
  EXPECT_INVALID(build(conv(c)), "pad_right -1 outside");
  c = {};
  c.w = {4, 3, 3, 2};
  EXPECT_INVALID(build(conv(c)), "weights [4,3,3,2] (OHWI) Cin 2 does not match input channels 3");
  c = {};
  c.bias = 3;
  EXPECT_INVALID(build(conv(c)), "bias dims [3] (expected [4])");
  c = {};
  c.requant_mult = 5;
  EXPECT_INVALID(build(conv(c)), "requant 'rq' row 0: (mult 5, shift -5) invalid");
  c = {};
  c.attrs[6] = 7;
  EXPECT_INVALID(build(conv(c)), "activation 7 invalid");
  c = {};
  c.attrs[7] = 5;
  EXPECT_INVALID(build(conv(c)), "alpha bits 0x00000005 set without leaky relu");
  c = {};
  c.attrs[6] = 1;
  c.attrs[7] = f32_bits(0.1f);
  EXPECT_VALID(build(conv(c)));
  c.attrs[7] = 0x7F800000;  // inf
  EXPECT_INVALID(build(conv(c)), "not finite");
  c = {};
  c.in = {1, 2, 2, 3};
  c.attrs = {1, 1, 0, 0, 0, 0, 0, 0};
  c.out = {1, 1, 1, 4};
  EXPECT_INVALID(build(conv(c)), "kernel 3x3 larger than the padded input 2x2");
  c = {};
  c.attrs.push_back(9);
  EXPECT_INVALID(build(conv(c)), "attrs[8] = 9 (unused, must be 0)");
  // Separable DeepTAM shapes: 3x1 stride 2x1, pads (0,1,0,0) on 80x60.
  c = {};
  c.in = {1, 60, 80, 32};
  c.w = {48, 3, 1, 32};
  c.attrs = {2, 1, 0, 1, 0, 0, 0, 0};
  c.out = {1, 30, 80, 48};
  EXPECT_VALID(build(conv(c)));
}

TEST(ModelOps, TConv2d) {
  ConvSpec c;
  c.type = OpType::kTConv2d;
  c.in = {1, 4, 4, 8};
  c.w = {4, 4, 4, 8};
  c.out = {1, 8, 8, 4};
  c.attrs = {2, 2, 1, 0, 1, 0, 0, 0};
  EXPECT_VALID(build(conv(c)));
  ConvSpec too_big = c;
  too_big.out = {1, 10, 8, 4};
  EXPECT_INVALID(build(conv(too_big)), "(need N=1, H<=9, W<=9, C=4)");
  ConvSpec pb = c;
  pb.attrs[3] = 1;
  EXPECT_INVALID(build(conv(pb)), "pad_bottom 1 / pad_right 0 must be 0");
  ConvSpec u8 = c;
  u8.in_dtype = DType::kU8;
  EXPECT_INVALID(build(conv(u8)), "input 'x' dtype u8 not supported");
}

std::function<void(DtqWriter&)> fc(std::vector<int32_t> in, int32_t nin, std::vector<int32_t> out,
                                   int32_t order = 1) {
  return [=](DtqWriter& w) {
    const int32_t x = w.add_activation("x", DType::kF32, in);
    const int32_t k = w.add_constant_f32("w", {10, 1, 1, nin},
                                         std::vector<float>(static_cast<size_t>(10 * nin), 1.0f));
    const int32_t b = w.add_constant_f32("b", {10}, std::vector<float>(10, 0.0f));
    const int32_t y = w.add_activation("y", DType::kF32, out);
    w.add_op(OpType::kFullyConnected, "fc", {x, k, b}, {y}, {order});
    w.set_inputs({x});
    w.set_outputs({y});
  };
}

TEST(ModelOps, FullyConnected) {
  EXPECT_VALID(build(fc({1, 4, 4, 8}, 128, {1, 1, 1, 10})));
  EXPECT_VALID(build(fc({1, 128}, 128, {1, 10})));
  EXPECT_INVALID(build(fc({1, 4, 4, 8}, 127, {1, 1, 1, 10})),
                 "weights Nin 127 does not equal the flattened input size 128");
  EXPECT_INVALID(build(fc({1, 4, 4, 8}, 128, {1, 1, 1, 9})), "(expected [1,1,1,10])");
  EXPECT_INVALID(build(fc({1, 4, 4, 8}, 128, {1, 1, 1, 10}, 2)), "flatten order 2 invalid");
}

TEST(ModelOps, AddAndConcat) {
  const auto add = [](std::vector<int32_t> b_dims, bool s8, int32_t mult) {
    return [=](DtqWriter& w) {
      const DType dt = s8 ? DType::kS8 : DType::kF32;
      const QuantSpec q = s8 ? qs() : QuantSpec{};
      const int32_t a = w.add_activation("a", dt, {1, 4, 4, 2}, q);
      const int32_t b = w.add_activation("b", dt, b_dims, q);
      const int32_t y = w.add_activation("y", dt, {1, 4, 4, 2}, q);
      std::vector<int32_t> in = {a, b};
      if (s8) in.push_back(w.add_constant_s32("t", {3, 2}, {mult, 0, 1 << 30, 0, 1 << 30, 0}));
      w.add_op(OpType::kAdd, "add", in, {y});
      w.set_inputs({a, b});
      w.set_outputs({y});
    };
  };
  EXPECT_VALID(build(add({1, 4, 4, 2}, true, 1 << 30)));
  EXPECT_VALID(build(add({1, 4, 4, 2}, false, 0)));
  EXPECT_INVALID(build(add({1, 4, 2, 4}, true, 1 << 30)),
                 "input 1 dims [1,4,2,4] do not match input 0 dims [1,4,4,2]");
  EXPECT_INVALID(build(add({1, 4, 4, 2}, true, -1)), "rescale table 't' row 0: (mult -1, shift 0)");

  const auto concat = [](int32_t c_out, float s_b, int32_t axis) {
    return [=](DtqWriter& w) {
      const int32_t a = w.add_activation("a", DType::kS8, {1, 4, 4, 2}, qs());
      const int32_t b = w.add_activation("b", DType::kS8, {1, 4, 4, 3}, qs(s_b));
      const int32_t y = w.add_activation("y", DType::kS8, {1, 4, 4, c_out}, qs());
      w.add_op(OpType::kConcat, "cat", {a, b}, {y}, {axis});
      w.set_inputs({a, b});
      w.set_outputs({y});
    };
  };
  EXPECT_VALID(build(concat(5, 0.05f, 3)));
  EXPECT_INVALID(build(concat(6, 0.05f, 3)), "output channels 6 != sum of input channels 5");
  EXPECT_INVALID(build(concat(5, 0.06f, 3)), "input 1 'b' quantization differs from the output's");
  EXPECT_INVALID(build(concat(5, 0.05f, 1)), "axis 1 (channel concat: expected 3)");
  // Per-channel output: each input matches its slice.
  EXPECT_VALID(build([](DtqWriter& w) {
    const int32_t a = w.add_activation("a", DType::kS8, {1, 2, 2, 1}, qs(0.1f, 1));
    const int32_t b =
        w.add_activation("b", DType::kS8, {1, 2, 2, 2}, QuantSpec{{0.2f, 0.3f}, {2, 3}, 3});
    const int32_t y = w.add_activation("y", DType::kS8, {1, 2, 2, 3},
                                       QuantSpec{{0.1f, 0.2f, 0.3f}, {1, 2, 3}, 3});
    w.add_op(OpType::kConcat, "cat", {a, b}, {y}, {3});
    w.set_inputs({a, b});
    w.set_outputs({y});
  }));
}

// One-input, one-output op on f32 or s8 tensors.
std::function<void(DtqWriter&)> unary(OpType t, DType in_dt, std::vector<int32_t> in, DType out_dt,
                                      std::vector<int32_t> out, std::vector<int32_t> attrs = {},
                                      QuantSpec out_q = qs()) {
  return [=](DtqWriter& w) {
    const QuantSpec none;
    const int32_t x = w.add_activation("x", in_dt, in, in_dt == DType::kF32 ? none : qs());
    const int32_t y = w.add_activation("y", out_dt, out, out_dt == DType::kF32 ? none : out_q);
    w.add_op(t, "op", {x}, {y}, attrs);
    w.set_inputs({x});
    w.set_outputs({y});
  };
}

TEST(ModelOps, ViewsAndResampling) {
  const DType s8 = DType::kS8, f32 = DType::kF32;
  EXPECT_VALID(build(unary(OpType::kCrop, s8, {1, 9, 9, 4}, s8, {1, 8, 8, 4})));
  EXPECT_INVALID(build(unary(OpType::kCrop, s8, {1, 8, 8, 4}, s8, {1, 9, 8, 4})),
                 "output dims [1,9,8,4] at offset (0, 0) do not fit in input dims [1,8,8,4]");
  EXPECT_INVALID(build(unary(OpType::kCrop, s8, {1, 9, 9, 4}, s8, {1, 8, 8, 4}, {}, qs(0.5f))),
                 "quantization differs");
  EXPECT_INVALID(build(unary(OpType::kCrop, s8, {1, 9, 9, 4}, s8, {1, 8, 8, 4}, {1, 2})),
                 "do not fit");
  EXPECT_VALID(build(unary(OpType::kResizeNearest, s8, {1, 8, 6, 4}, s8, {1, 4, 3, 4}, {2, 2})));
  EXPECT_VALID(build(unary(OpType::kResizeNearest, f32, {1, 15, 6, 4}, f32, {1, 8, 3, 4}, {2, 2})));
  EXPECT_INVALID(build(unary(OpType::kResizeNearest, s8, {1, 8, 6, 4}, s8, {1, 3, 3, 4}, {2, 2})),
                 "inconsistent with input dims [1,8,6,4] and factors 2x2");
  EXPECT_INVALID(build(unary(OpType::kResizeNearest, s8, {1, 8, 6, 4}, s8, {1, 8, 6, 4}, {0, 1})),
                 "factors 0x1 (must be >= 1)");
  EXPECT_VALID(build(unary(OpType::kReshape, s8, {1, 64, 1, 24}, s8, {1, 1536})));
  EXPECT_INVALID(build(unary(OpType::kReshape, s8, {1, 64, 1, 24}, s8, {1, 1535})),
                 "output dims [1,1535] hold 1535 elements, input dims [1,64,1,24] hold 1536");
  EXPECT_INVALID(build(unary(OpType::kReshape, f32, {4}, f32, {2, 2}, {1})),
                 "attrs[0] = 1 (unused, must be 0)");
  EXPECT_VALID(build(unary(OpType::kQuantize, f32, {1, 4, 4, 3}, s8, {1, 4, 4, 3})));
  EXPECT_VALID(build(unary(OpType::kQuantize, DType::kU8, {1, 4, 4, 3}, s8, {1, 4, 4, 3})));
  EXPECT_INVALID(build(unary(OpType::kQuantize, f32, {1, 4, 4, 3}, f32, {1, 4, 4, 3})),
                 "output 'y' is f32 (expected s8)");
  EXPECT_VALID(build(unary(OpType::kDequantize, s8, {1, 4, 4, 3}, f32, {1, 4, 4, 3})));
  EXPECT_INVALID(build(unary(OpType::kDequantize, f32, {1, 4, 4, 3}, f32, {1, 4, 4, 3})),
                 "input 'x' dtype f32 not supported");
  EXPECT_INVALID(build(unary(OpType::kDequantize, s8, {1, 4, 4, 3}, f32, {1, 4, 4, 2})),
                 "output dims [1,4,4,2] do not match input dims [1,4,4,3]");
}

TEST(ModelOps, ActivationsAndHeads) {
  const DType s8 = DType::kS8, f32 = DType::kF32;
  EXPECT_VALID(build(unary(OpType::kAbsTanh, f32, {1, 4, 4, 1}, f32, {1, 4, 4, 1})));
  const auto abs_tanh_s8 = [](int32_t table) {
    return [=](DtqWriter& w) {
      const int32_t x = w.add_activation("x", DType::kS8, {1, 4, 4, 1}, qs());
      const int32_t t =
          w.add_constant_s8("lut", {table}, std::vector<int8_t>(static_cast<size_t>(table), 0));
      const int32_t y = w.add_activation("y", DType::kS8, {1, 4, 4, 1}, qs());
      w.add_op(OpType::kAbsTanh, "tanh", {x, t}, {y});
      w.set_inputs({x});
      w.set_outputs({y});
    };
  };
  EXPECT_VALID(build(abs_tanh_s8(256)));
  EXPECT_INVALID(build(abs_tanh_s8(255)), "lookup table 'lut' dims [255] (expected [256])");

  EXPECT_VALID(build(unary(OpType::kSoftmax, f32, {1, 4, 4, 32}, f32, {1, 4, 4, 32}, {3})));
  // The s8 softmax takes its exp table as a second input: an s32 constant [256].
  const auto softmax_s8 = [&](int32_t table_len, QuantSpec out_q) {
    return [=](DtqWriter& w) {
      const int32_t x = w.add_activation("x", s8, {1, 4, 4, 32}, qs());
      const int32_t y = w.add_activation("y", s8, {1, 4, 4, 32}, out_q);
      const int32_t t = w.add_constant_s32("exp", {table_len},
                                           std::vector<int32_t>(static_cast<size_t>(table_len), 1));
      w.add_op(OpType::kSoftmax, "op", {x, t}, {y}, {3});
      w.set_inputs({x});
      w.set_outputs({y});
    };
  };
  EXPECT_VALID(build(softmax_s8(256, qs(1.0f / 256.0f, -128))));
  EXPECT_INVALID(build(softmax_s8(256, qs())), "must have scale 1/256 and zero point -128");
  EXPECT_INVALID(build(softmax_s8(255, qs(1.0f / 256.0f, -128))),
                 "exp table dims [255] (expected [256])");
  EXPECT_INVALID(build(unary(OpType::kSoftmax, s8, {1, 4, 4, 32}, s8, {1, 4, 4, 32}, {3},
                             qs(1.0f / 256.0f, -128))),
                 "1 inputs (expected 2)");
  EXPECT_INVALID(build(unary(OpType::kSoftmax, f32, {1, 4, 4, 32}, f32, {1, 4, 4, 32}, {0})),
                 "axis 0 (softmax over the channel axis: expected 3)");

  const auto soft_argmin = [](int32_t labels, bool with_m, std::vector<int32_t> out) {
    return [=](DtqWriter& w) {
      const int32_t l = w.add_activation("cost", DType::kF32, {1, 4, 4, 32});
      const int32_t lab = w.add_constant_f32("labels", {labels},
                                             std::vector<float>(static_cast<size_t>(labels), 0.5f));
      std::vector<int32_t> in = {l, lab};
      std::vector<int32_t> gin = {l};
      if (with_m) {
        in.push_back(w.add_activation("m", DType::kF32, {1, 4, 4, 1}));
        gin.push_back(in.back());
      }
      const int32_t y = w.add_activation("depth", DType::kF32, out);
      w.add_op(OpType::kSoftArgmin, "argmin", in, {y});
      w.set_inputs(gin);
      w.set_outputs({y});
    };
  };
  EXPECT_VALID(build(soft_argmin(32, false, {1, 4, 4, 1})));
  EXPECT_VALID(build(soft_argmin(32, true, {1, 4, 4, 1})));
  EXPECT_INVALID(build(soft_argmin(31, false, {1, 4, 4, 1})), "labels dims [31] (expected [32])");
  EXPECT_INVALID(build(soft_argmin(32, false, {1, 4, 4, 2})),
                 "output dims [1,4,4,2] (expected [1,4,4,1])");
}

TEST(ModelOps, GraphOrder) {
  // Input consumed before it is produced.
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kF32, {4});
                   const int32_t a = w.add_activation("a", DType::kF32, {4});
                   const int32_t b = w.add_activation("b", DType::kF32, {4});
                   w.add_op(OpType::kReshape, "second", {a}, {b});
                   w.add_op(OpType::kReshape, "first", {x}, {a});
                   w.set_inputs({x});
                   w.set_outputs({b});
                 }),
                 "op 0 'second' (reshape): input 0 'a' is not a constant, a graph input or the "
                 "output of an earlier op");
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kF32, {4});
                   const int32_t a = w.add_activation("a", DType::kF32, {4});
                   w.add_op(OpType::kReshape, "r0", {x}, {a});
                   w.add_op(OpType::kReshape, "r1", {x}, {a});
                   w.set_inputs({x});
                   w.set_outputs({a});
                 }),
                 "op 1 'r1' (reshape): output 0 'a' already produced earlier");
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kF32, {4});
                   const int32_t a = w.add_activation("a", DType::kF32, {4});
                   w.add_op(OpType::kReshape, "r0", {a}, {x});
                   w.set_inputs({x});
                   w.set_outputs({a});
                 }),
                 "is not a constant");
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kF32, {4});
                   const int32_t y = w.add_activation("y", DType::kF32, {4});
                   const int32_t z = w.add_activation("z", DType::kF32, {4});
                   w.add_op(OpType::kReshape, "r0", {y}, {x});
                   w.set_inputs({x, y});
                   w.set_outputs({z});
                 }),
                 "op 0 'r0' (reshape): output 0 writes graph input 'x'");
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kF32, {4});
                   const int32_t c = w.add_constant_f32("c", {4}, {1, 2, 3, 4});
                   const int32_t z = w.add_activation("z", DType::kF32, {4});
                   w.add_op(OpType::kReshape, "r0", {x}, {c});
                   w.set_inputs({x});
                   w.set_outputs({z});
                 }),
                 "output 0 writes constant 'c'");
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kF32, {4});
                   const int32_t a = w.add_activation("a", DType::kF32, {4});
                   const int32_t b = w.add_activation("b", DType::kF32, {4});
                   w.add_op(OpType::kReshape, "r0", {x}, {a});
                   w.set_inputs({x});
                   w.set_outputs({a, b});
                 }),
                 "IO: output 1 'b' is never produced");
  EXPECT_INVALID(build([](DtqWriter& w) {
                   const int32_t x = w.add_activation("x", DType::kS8, {4});
                   const int32_t a = w.add_activation("a", DType::kS8, {4}, qs());
                   w.add_op(OpType::kReshape, "r0", {x}, {a});
                   w.set_inputs({x});
                   w.set_outputs({a});
                 }),
                 "tensor 'x': s8 activation without quantization parameters");
}

}  // namespace
}  // namespace deeptam
