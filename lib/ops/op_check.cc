// The vocabulary of the op files' checks (lib/ops/op.h): error messages, and the dtype, rank,
// shape, quantization and table checks several ops share. Semantics: each op file; tables:
// docs/model-format.md.
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "lib/kernels/requant.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {

constexpr Status kCorrupt = Status::kModelCorrupt;

Status fail(const OpCheck& c, const char* fmt, ...) {
  char msg[ErrorInfo::kMaxMessage];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(msg, sizeof msg, fmt, args);
  va_end(args);
  return c.err->set(kCorrupt, "op %d '%.48s' (%s): %s", c.index, c.op.name, op_type_name(c.op.type),
                    msg);
}

bool same_dims(const TensorInfo& a, const TensorInfo& b) {
  if (a.rank != b.rank) return false;
  for (int i = 0; i < a.rank; ++i) {
    if (a.dims[i] != b.dims[i]) return false;
  }
  return true;
}

float q_scale(const QuantParams& q, int64_t i) { return q.scale[q.count == 1 ? 0 : i]; }
int32_t q_zp(const QuantParams& q, int64_t i) { return q.zero_point[q.count == 1 ? 0 : i]; }

namespace {

bool same_quant(const QuantParams& a, const QuantParams& b) {
  if (a.count != b.count) return false;
  if (a.count > 1 && a.axis != b.axis) return false;
  for (int32_t i = 0; i < a.count; ++i) {
    if (std::memcmp(&a.scale[i], &b.scale[i], sizeof(float)) != 0) return false;
    if (a.zero_point[i] != b.zero_point[i]) return false;
  }
  return true;
}

}  // namespace

Status check_io_counts(const OpCheck& c, int32_t min_in, int32_t max_in, int32_t outs) {
  if (c.op.num_inputs < min_in || c.op.num_inputs > max_in) {
    if (min_in == max_in) return fail(c, "%d inputs (expected %d)", c.op.num_inputs, min_in);
    return fail(c, "%d inputs (expected %d..%d)", c.op.num_inputs, min_in, max_in);
  }
  if (c.op.num_outputs != outs) return fail(c, "%d outputs (expected %d)", c.op.num_outputs, outs);
  return Status::kOk;
}

Status attrs_zero_from(const OpCheck& c, int first) {
  for (int i = first; i < kMaxOpAttrs; ++i) {
    if (c.op.attrs[i] != 0) return fail(c, "attrs[%d] = %d (unused, must be 0)", i, c.op.attrs[i]);
  }
  return Status::kOk;
}

Status need_rank(const OpCheck& c, const TensorInfo& t, const char* what, int32_t rank) {
  if (t.rank != rank) {
    return fail(c, "%s '%.48s' has rank %d (expected %d)", what, t.name, t.rank, rank);
  }
  return Status::kOk;
}

Status need_dtype(const OpCheck& c, const TensorInfo& t, const char* what, DType d) {
  if (t.dtype != d) {
    return fail(c, "%s '%.48s' is %s (expected %s)", what, t.name, dtype_name(t.dtype),
                dtype_name(d));
  }
  return Status::kOk;
}

Status need_constant(const OpCheck& c, const TensorInfo& t, const char* what) {
  if (!t.is_constant) return fail(c, "%s '%.48s' must be a constant", what, t.name);
  return Status::kOk;
}

Status need_same_dims(const OpCheck& c, const TensorInfo& t, const TensorInfo& ref,
                      const char* what) {
  if (!same_dims(t, ref)) {
    return fail(c, "%s dims %s do not match input dims %s", what, DimsStr(t).s, DimsStr(ref).s);
  }
  return Status::kOk;
}

Status need_per_tensor_s8_out(const OpCheck& c, const TensorInfo& y) {
  if (y.dtype == DType::kS8 && y.quant.count != 1) {
    return fail(c, "s8 output '%.48s' needs per-tensor quantization (count %d)", y.name,
                y.quant.count);
  }
  return Status::kOk;
}

Status need_same_quant(const OpCheck& c, const TensorInfo& x, const TensorInfo& y) {
  if (x.dtype != y.dtype) {
    return fail(c, "output is %s but input is %s", dtype_name(y.dtype), dtype_name(x.dtype));
  }
  if (!same_quant(x.quant, y.quant)) {
    return fail(c, "output '%.48s' quantization differs from input '%.48s'", y.name, x.name);
  }
  return Status::kOk;
}

Status check_activation(const OpCheck& c, int act_word, int alpha_word) {
  const int32_t act = c.op.attrs[act_word];
  const int32_t alpha_bits = c.op.attrs[alpha_word];
  if (act < 0 || act > static_cast<int32_t>(Activation::kRelu)) {
    return fail(c, "activation %d invalid", act);
  }
  if (act == static_cast<int32_t>(Activation::kLeakyRelu)) {
    float alpha;
    std::memcpy(&alpha, &alpha_bits, sizeof alpha);
    if (!std::isfinite(alpha))
      return fail(c, "leaky relu alpha (bits 0x%08x) not finite",
                  static_cast<uint32_t>(alpha_bits));
  } else if (alpha_bits != 0) {
    return fail(c, "alpha bits 0x%08x set without leaky relu", static_cast<uint32_t>(alpha_bits));
  }
  return Status::kOk;
}

Status check_requant_table(const OpCheck& c, int32_t slot, int64_t rows, int32_t cols,
                           const char* what) {
  const TensorInfo& t = c.in[slot];
  const uint32_t id = static_cast<uint32_t>(c.op.inputs[slot]);
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, t, what));
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, t, what, DType::kS32));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, t, what, 2));
  if (t.dims[0] != rows || t.dims[1] != cols) {
    return fail(c, "%s '%.48s' dims %s (expected [%lld,%d])", what, t.name, DimsStr(t).s,
                static_cast<long long>(rows), cols);
  }
  if (c.table_memo != nullptr && ((c.table_memo[id >> 6] >> (id & 63u)) & 1u)) return Status::kOk;
  const uint8_t* p = static_cast<const uint8_t*>(t.data);
  for (int64_t r = 0; r < rows; ++r) {
    for (int32_t k = 0; k < cols; k += 2) {
      int32_t pair[2];
      std::memcpy(pair, p + (r * cols + k) * 4, sizeof pair);
      if (!requant_valid(pair[0], pair[1])) {
        return fail(c, "%s '%.48s' row %lld: (mult %d, shift %d) invalid", what, t.name,
                    static_cast<long long>(r), pair[0], pair[1]);
      }
    }
  }
  if (c.table_memo != nullptr) c.table_memo[id >> 6] |= uint64_t{1} << (id & 63u);
  return Status::kOk;
}

Status check_weighted_dtypes(const OpCheck& c, bool allow_u8_input, int64_t cout) {
  const TensorInfo& x = c.in[0];
  const TensorInfo& w = c.in[1];
  const TensorInfo& b = c.in[2];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, w, "weights"));
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, b, "bias"));
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 3, 3, 1));
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, w, "weights", DType::kF32));
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, b, "bias", DType::kF32));
    return need_dtype(c, y, "output", DType::kF32);
  }
  if (!(x.dtype == DType::kS8 || (allow_u8_input && x.dtype == DType::kU8))) {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, w, "weights", DType::kS8));
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, b, "bias", DType::kS32));
  if (y.dtype == DType::kF32) return check_io_counts(c, 3, 3, 1);
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", DType::kS8));
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 4, 4, 1));
  DEEPTAM_RETURN_IF_ERROR(need_per_tensor_s8_out(c, y));
  return check_requant_table(c, 3, cout, 4, "requant");
}

Status check_exp_table(const OpCheck& c, const TensorInfo& t) {
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, t, "exp table"));
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, t, "exp table", DType::kS32));
  if (t.rank != 1 || t.dims[0] != 256) {
    return fail(c, "exp table dims %s (expected [256])", DimsStr(t).s);
  }
  return Status::kOk;
}

Status check_conv_common(const OpCheck& c, bool transposed, ConvGeometry* g) {
  if (c.op.num_inputs < 3) return fail(c, "%d inputs (expected 3 or 4)", c.op.num_inputs);
  const TensorInfo& x = c.in[0];
  const TensorInfo& w = c.in[1];
  const TensorInfo& b = c.in[2];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, w, "weights", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, b, "bias", 1));
  if (c.op.num_outputs != 1) return fail(c, "%d outputs (expected 1)", c.op.num_outputs);
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, y, "output", 4));
  const int64_t cout = w.dims[0], kh = w.dims[1], kw = w.dims[2], cin = w.dims[3];
  DEEPTAM_RETURN_IF_ERROR(check_weighted_dtypes(c, !transposed, cout));
  if (cin != x.dims[3]) {
    return fail(c, "weights %s (OHWI) Cin %lld does not match input channels %d", DimsStr(w).s,
                static_cast<long long>(cin), x.dims[3]);
  }
  if (b.dims[0] != cout) {
    return fail(c, "bias dims %s (expected [%lld])", DimsStr(b).s, static_cast<long long>(cout));
  }
  const int32_t* a = c.op.attrs;
  const int64_t sh = a[attr::kStrideH], sw = a[attr::kStrideW];
  const int64_t pt = a[attr::kPadTop], pb = a[attr::kPadBottom];
  const int64_t pl = a[attr::kPadLeft], pr = a[attr::kPadRight];
  if (sh < 1 || sw < 1)
    return fail(c, "strides %lldx%lld (must be >= 1)", static_cast<long long>(sh),
                static_cast<long long>(sw));
  struct PadCheck {
    const char* name;
    int64_t v, k;
  };
  const PadCheck pads[] = {
      {"pad_top", pt, kh}, {"pad_bottom", pb, kh}, {"pad_left", pl, kw}, {"pad_right", pr, kw}};
  for (const PadCheck& p : pads) {
    if (p.v < 0 || p.v >= p.k) {
      return fail(c, "%s %lld outside [0, %lld) (kernel %lldx%lld)", p.name,
                  static_cast<long long>(p.v), static_cast<long long>(p.k),
                  static_cast<long long>(kh), static_cast<long long>(kw));
    }
  }
  DEEPTAM_RETURN_IF_ERROR(check_activation(c, attr::kActivation, attr::kAlphaBits));
  DEEPTAM_RETURN_IF_ERROR(attrs_zero_from(c, attr::kAlphaBits + 1));
  *g = ConvGeometry{x.dims[0], x.dims[1], x.dims[2], cout, kh, kw, sh, sw, pt, pb, pl, pr};
  return Status::kOk;
}

}  // namespace internal
}  // namespace deeptam
