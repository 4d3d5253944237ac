// What the library knows of one op, as its op file (lib/ops/<name>.cc) declares it: the model
// reader's check, the static figures and the reference kernels. The op files are listed once,
// by DEEPTAM_OPS (deeptam/ops.h); lib/ops/registry.cc turns that list into the table below.
// The checks' shared vocabulary (need_rank, need_dtype, ...) is lib/ops/op_check.cc.
#ifndef DEEPTAM_LIB_OPS_OP_H_
#define DEEPTAM_LIB_OPS_OP_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "deeptam/error.h"
#include "deeptam/kernel_abi.h"
#include "deeptam/model.h"
#include "deeptam/ops.h"
#include "deeptam/status.h"

namespace deeptam {
namespace internal {

/// One op under validation: its record, its tensors (records already validated, so shapes are
/// bounded: elements <= 2^31, and int64 arithmetic on dims cannot overflow) and the error sink.
struct OpCheck {
  const ModelView& m;
  int32_t index;
  const OpInfo& op;
  ErrorInfo* err;
  TensorInfo in[kMaxOpInputs];
  TensorInfo out[kMaxOpOutputs];
  /// Constant tables already scanned (kMaxTensors bits, may be null; lib/core/op_validate.h).
  uint64_t* table_memo;
};

/// One op. Every field but `validate` may be null / empty.
struct OpDef {
  /// The op's checks of ModelView::parse: kOk, or kModelCorrupt through fail().
  Status (*validate)(const OpCheck& c);
  /// Multiply-accumulates of one run (batch as in the model); null: 0.
  int64_t (*macs)(const ModelView& model, const OpInfo& op);
  /// True when inputs 1 and 2 are constant weights and bias (model_stats counts them).
  bool weighted;
  /// The reference kernel of each KernelDomain (index kS8, kF32); empty where it has none.
  KernelList reference[kNumDomains];
};

/// The op of type t; null for kInvalid, kCount and unknown values.
const OpDef* op_def(OpType t);

// ---- the checks' vocabulary (lib/ops/op_check.cc) ----------------------------------------

/// Records "op 3 'conv1y' (conv2d): <message>" in c.err and returns kModelCorrupt.
Status fail(const OpCheck& c, const char* fmt, ...) __attribute__((format(printf, 2, 3)));

/// "[1,60,80,32]" for error messages.
struct DimsStr {
  char s[128];  // 4 x 20 digits + separators always fit
  DimsStr(const int64_t* d, int rank) {
    size_t p = 0;
    s[p++] = '[';
    for (int i = 0; i < rank && i < kMaxRank; ++i) {
      const int n =
          std::snprintf(s + p, sizeof s - p, i ? ",%lld" : "%lld", static_cast<long long>(d[i]));
      if (n > 0) p += static_cast<size_t>(n);
      if (p >= sizeof s - 2) p = sizeof s - 2;
    }
    s[p++] = ']';
    s[p] = '\0';
  }
  explicit DimsStr(const TensorInfo& t) : DimsStr(widen(t).d, t.rank) {}

 private:
  struct Wide {
    int64_t d[kMaxRank];
  };
  static Wide widen(const TensorInfo& t) {
    Wide w{};
    for (int i = 0; i < kMaxRank; ++i) w.d[i] = t.dims[i];
    return w;
  }
};

bool same_dims(const TensorInfo& a, const TensorInfo& b);
/// Quantization entry `i` along the quant axis (per-tensor params repeat).
float q_scale(const QuantParams& q, int64_t i);
int32_t q_zp(const QuantParams& q, int64_t i);

Status check_io_counts(const OpCheck& c, int32_t min_in, int32_t max_in, int32_t outs);
/// Attribute words from `first` on are unused and must be 0.
Status attrs_zero_from(const OpCheck& c, int first);
Status need_rank(const OpCheck& c, const TensorInfo& t, const char* what, int32_t rank);
Status need_dtype(const OpCheck& c, const TensorInfo& t, const char* what, DType d);
Status need_constant(const OpCheck& c, const TensorInfo& t, const char* what);
Status need_same_dims(const OpCheck& c, const TensorInfo& t, const TensorInfo& ref,
                      const char* what);
Status need_per_tensor_s8_out(const OpCheck& c, const TensorInfo& y);
/// View ops (crop, resize, reshape) move bytes: the output must carry the input's params.
Status need_same_quant(const OpCheck& c, const TensorInfo& x, const TensorInfo& y);
/// attrs[act_word] an Activation; attrs[alpha_word] finite float bits with leaky ReLU, else 0.
Status check_activation(const OpCheck& c, int act_word, int alpha_word);
/// Input `slot`: s32 constant [rows, cols] of (mult, shift) pairs, each passing requant_valid().
Status check_requant_table(const OpCheck& c, int32_t slot, int64_t rows, int32_t cols,
                           const char* what);
/// conv2d, tconv2d and fc: dtypes of x, weights, bias, optional requant table, y. Domains: f32
/// (all f32, 3 inputs); s8 -> s8 (s8/u8 x, s8 weights, s32 bias, requant [Cout,4]); s8 -> f32
/// head (3 inputs, the accumulator is dequantized with the params of x and weights).
Status check_weighted_dtypes(const OpCheck& c, bool allow_u8_input, int64_t cout);
/// The s8 softmax / soft-argmin exp table: an s32 constant [256] (docs/quantization.md).
Status check_exp_table(const OpCheck& c, const TensorInfo& t);

/// Geometry of conv2d / tconv2d, read and range-checked by check_conv_common.
struct ConvGeometry {
  int64_t n, h, w, cout, kh, kw, sh, sw, pt, pb, pl, pr;
};
/// The checks conv2d and tconv2d share: ranks, dtypes, weight/bias dims, strides, pads inside
/// the kernel, activation, unused attributes. The output size is each op's own.
Status check_conv_common(const OpCheck& c, bool transposed, ConvGeometry* g);

/// A constant KernelList over a constexpr array of entries (the op files' reference lists).
template <size_t N>
constexpr KernelList ref_list(const KernelEntry (&entries)[N]) {
  return KernelList{entries, static_cast<int32_t>(N)};
}

}  // namespace internal
}  // namespace deeptam

#endif  // DEEPTAM_LIB_OPS_OP_H_
