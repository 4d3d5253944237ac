// Op-specific checks of ModelView::parse (semantics: deeptam/ops.h; tables: docs/model-format.md).
// Everything here reads tensor metadata through ModelView::tensor(), whose records are already
// validated, so shapes are bounded (elements <= 2^31) and all arithmetic below fits in int64.
#include "lib/core/op_validate.h"

#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "lib/kernels/requant.h"

namespace deeptam {
namespace internal {
namespace {

constexpr Status kCorrupt = Status::kModelCorrupt;

struct Ctx {
  const ModelView& m;
  int32_t index;
  const OpInfo& op;
  ErrorInfo* err;
  TensorInfo in[kMaxOpInputs];
  TensorInfo out[kMaxOpOutputs];
  uint64_t* table_memo;
};

Status fail(const Ctx& c, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
Status fail(const Ctx& c, const char* fmt, ...) {
  char msg[ErrorInfo::kMaxMessage];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(msg, sizeof msg, fmt, args);
  va_end(args);
  return c.err->set(kCorrupt, "op %d '%.48s' (%s): %s", c.index, c.op.name,
                    op_type_name(c.op.type), msg);
}

// "[1,60,80,32]"
struct DimsStr {
  char s[128];  // 4 x 20 digits + separators always fit
  DimsStr(const int64_t* d, int rank) {
    size_t p = 0;
    s[p++] = '[';
    for (int i = 0; i < rank && i < kMaxRank; ++i) {
      const int n = std::snprintf(s + p, sizeof s - p, i ? ",%lld" : "%lld",
                                  static_cast<long long>(d[i]));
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

bool same_dims(const TensorInfo& a, const TensorInfo& b) {
  if (a.rank != b.rank) return false;
  for (int i = 0; i < a.rank; ++i) {
    if (a.dims[i] != b.dims[i]) return false;
  }
  return true;
}

// Quantization entry of index `i` along the quant axis (per-tensor params repeat).
float q_scale(const QuantParams& q, int64_t i) { return q.scale[q.count == 1 ? 0 : i]; }
int32_t q_zp(const QuantParams& q, int64_t i) { return q.zero_point[q.count == 1 ? 0 : i]; }

bool same_quant(const QuantParams& a, const QuantParams& b) {
  if (a.count != b.count) return false;
  if (a.count > 1 && a.axis != b.axis) return false;
  for (int32_t i = 0; i < a.count; ++i) {
    if (std::memcmp(&a.scale[i], &b.scale[i], sizeof(float)) != 0) return false;
    if (a.zero_point[i] != b.zero_point[i]) return false;
  }
  return true;
}

Status check_io_counts(const Ctx& c, int32_t min_in, int32_t max_in, int32_t outs) {
  if (c.op.num_inputs < min_in || c.op.num_inputs > max_in) {
    if (min_in == max_in) return fail(c, "%d inputs (expected %d)", c.op.num_inputs, min_in);
    return fail(c, "%d inputs (expected %d..%d)", c.op.num_inputs, min_in, max_in);
  }
  if (c.op.num_outputs != outs) return fail(c, "%d outputs (expected %d)", c.op.num_outputs, outs);
  return Status::kOk;
}

Status attrs_zero_from(const Ctx& c, int first) {
  for (int i = first; i < kMaxOpAttrs; ++i) {
    if (c.op.attrs[i] != 0) return fail(c, "attrs[%d] = %d (unused, must be 0)", i, c.op.attrs[i]);
  }
  return Status::kOk;
}

Status need_rank(const Ctx& c, const TensorInfo& t, const char* what, int32_t rank) {
  if (t.rank != rank) {
    return fail(c, "%s '%.48s' has rank %d (expected %d)", what, t.name, t.rank, rank);
  }
  return Status::kOk;
}

Status need_dtype(const Ctx& c, const TensorInfo& t, const char* what, DType d) {
  if (t.dtype != d) {
    return fail(c, "%s '%.48s' is %s (expected %s)", what, t.name, dtype_name(t.dtype),
                dtype_name(d));
  }
  return Status::kOk;
}

Status need_constant(const Ctx& c, const TensorInfo& t, const char* what) {
  if (!t.is_constant) return fail(c, "%s '%.48s' must be a constant", what, t.name);
  return Status::kOk;
}

Status need_same_dims(const Ctx& c, const TensorInfo& t, const TensorInfo& ref, const char* what) {
  if (!same_dims(t, ref)) {
    return fail(c, "%s dims %s do not match input dims %s", what, DimsStr(t).s, DimsStr(ref).s);
  }
  return Status::kOk;
}

Status need_per_tensor_s8_out(const Ctx& c, const TensorInfo& y) {
  if (y.dtype == DType::kS8 && y.quant.count != 1) {
    return fail(c, "s8 output '%.48s' needs per-tensor quantization (count %d)", y.name,
                y.quant.count);
  }
  return Status::kOk;
}

// View ops (crop, resize, reshape) move bytes: the output must carry the input's params.
Status need_same_quant(const Ctx& c, const TensorInfo& x, const TensorInfo& y) {
  if (x.dtype != y.dtype) {
    return fail(c, "output is %s but input is %s", dtype_name(y.dtype), dtype_name(x.dtype));
  }
  if (!same_quant(x.quant, y.quant)) {
    return fail(c, "output '%.48s' quantization differs from input '%.48s'", y.name, x.name);
  }
  return Status::kOk;
}

Status check_activation(const Ctx& c, int act_word, int alpha_word) {
  const int32_t act = c.op.attrs[act_word];
  const int32_t alpha_bits = c.op.attrs[alpha_word];
  if (act < 0 || act > static_cast<int32_t>(Activation::kRelu)) {
    return fail(c, "activation %d invalid", act);
  }
  if (act == static_cast<int32_t>(Activation::kLeakyRelu)) {
    float alpha;
    std::memcpy(&alpha, &alpha_bits, sizeof alpha);
    if (!std::isfinite(alpha)) return fail(c, "leaky relu alpha (bits 0x%08x) not finite",
                                           static_cast<uint32_t>(alpha_bits));
  } else if (alpha_bits != 0) {
    return fail(c, "alpha bits 0x%08x set without leaky relu", static_cast<uint32_t>(alpha_bits));
  }
  return Status::kOk;
}

// s32 constant [rows, pairs*2] of (mult, shift) pairs, each passing requant_valid().
Status check_requant_table(const Ctx& c, int32_t slot, int64_t rows, int32_t cols,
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

// Shared by conv2d, tconv2d and fc: dtypes of x, weights, bias, optional requant table, y.
// Domains: f32 (all f32, 3 inputs); s8 -> s8 (s8/u8 x, s8 weights, s32 bias, requant [Cout,4]);
// s8 -> f32 head (3 inputs, the accumulator is dequantized with the params of x and weights).
Status check_weighted_dtypes(const Ctx& c, bool allow_u8_input, int64_t cout) {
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

Status check_conv(const Ctx& c, bool transposed) {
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
  if (sh < 1 || sw < 1) return fail(c, "strides %lldx%lld (must be >= 1)",
                                    static_cast<long long>(sh), static_cast<long long>(sw));
  struct PadCheck {
    const char* name;
    int64_t v, k;
  };
  const PadCheck pads[] = {{"pad_top", pt, kh}, {"pad_bottom", pb, kh}, {"pad_left", pl, kw},
                           {"pad_right", pr, kw}};
  for (const PadCheck& p : pads) {
    if (p.v < 0 || p.v >= p.k) {
      return fail(c, "%s %lld outside [0, %lld) (kernel %lldx%lld)", p.name,
                  static_cast<long long>(p.v), static_cast<long long>(p.k),
                  static_cast<long long>(kh), static_cast<long long>(kw));
    }
  }
  DEEPTAM_RETURN_IF_ERROR(check_activation(c, attr::kActivation, attr::kAlphaBits));
  DEEPTAM_RETURN_IF_ERROR(attrs_zero_from(c, attr::kAlphaBits + 1));
  const int64_t n = x.dims[0], h = x.dims[1], wd = x.dims[2];
  if (!transposed) {
    if (h + pt + pb < kh || wd + pl + pr < kw) {
      return fail(c, "kernel %lldx%lld larger than the padded input %lldx%lld",
                  static_cast<long long>(kh), static_cast<long long>(kw),
                  static_cast<long long>(h + pt + pb), static_cast<long long>(wd + pl + pr));
    }
    const int64_t want[4] = {n, (h + pt + pb - kh) / sh + 1, (wd + pl + pr - kw) / sw + 1, cout};
    const int64_t have[4] = {y.dims[0], y.dims[1], y.dims[2], y.dims[3]};
    if (std::memcmp(want, have, sizeof want) != 0) {
      return fail(c, "output dims %s do not match computed %s", DimsStr(y).s,
                  DimsStr(want, 4).s);
    }
    return Status::kOk;
  }
  if (pb != 0 || pr != 0) {
    return fail(c, "pad_bottom %lld / pad_right %lld must be 0 (implied by the output size)",
                static_cast<long long>(pb), static_cast<long long>(pr));
  }
  // Scatter form: the full output extent is (in-1)*s + k; the crop starts at pad_top/pad_left.
  const int64_t max_h = (h - 1) * sh + kh - pt, max_w = (wd - 1) * sw + kw - pl;
  if (y.dims[0] != n || y.dims[3] != cout || y.dims[1] > max_h || y.dims[2] > max_w) {
    return fail(c, "output dims %s inconsistent with input %s, weights %s, strides %lldx%lld "
                "(need N=%lld, H<=%lld, W<=%lld, C=%lld)",
                DimsStr(y).s, DimsStr(x).s, DimsStr(w).s, static_cast<long long>(sh),
                static_cast<long long>(sw), static_cast<long long>(n),
                static_cast<long long>(max_h), static_cast<long long>(max_w),
                static_cast<long long>(cout));
  }
  return Status::kOk;
}

Status check_fc(const Ctx& c) {
  if (c.op.num_inputs < 3) return fail(c, "%d inputs (expected 3 or 4)", c.op.num_inputs);
  if (c.op.num_outputs != 1) return fail(c, "%d outputs (expected 1)", c.op.num_outputs);
  const TensorInfo& x = c.in[0];
  const TensorInfo& w = c.in[1];
  const TensorInfo& b = c.in[2];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, w, "weights", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, b, "bias", 1));
  const int64_t nout = w.dims[0], nin = w.dims[3];
  DEEPTAM_RETURN_IF_ERROR(check_weighted_dtypes(c, false, nout));
  if (w.dims[1] != 1 || w.dims[2] != 1) {
    return fail(c, "weights dims %s (expected [Nout,1,1,Nin])", DimsStr(w).s);
  }
  if (b.dims[0] != nout) {
    return fail(c, "bias dims %s (expected [%lld])", DimsStr(b).s, static_cast<long long>(nout));
  }
  const TensorView xv = x.view();
  const int64_t flat = int64_t{xv.h} * xv.w * xv.c;
  if (flat != nin) {
    return fail(c, "weights Nin %lld does not equal the flattened input size %lld (input %s)",
                static_cast<long long>(nin), static_cast<long long>(flat), DimsStr(x).s);
  }
  const TensorView yv = y.view();
  if (yv.n != xv.n || yv.h != 1 || yv.w != 1 || yv.c != nout) {
    return fail(c, "output dims %s (expected [%d,1,1,%lld])", DimsStr(y).s, xv.n,
                static_cast<long long>(nout));
  }
  const int32_t order = c.op.attrs[attr::kFlattenOrder];
  if (order != static_cast<int32_t>(FlattenOrder::kNhwc) &&
      order != static_cast<int32_t>(FlattenOrder::kChannelMajor)) {
    return fail(c, "flatten order %d invalid", order);
  }
  DEEPTAM_RETURN_IF_ERROR(check_activation(c, attr::kFcActivation, attr::kFcAlphaBits));
  return attrs_zero_from(c, attr::kFcAlphaBits + 1);
}

Status check_add(const Ctx& c) {
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  int32_t summands = c.op.num_inputs;
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 2, 4, 1));
  } else if (x.dtype == DType::kS8) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 3, 5, 1));
    summands -= 1;
    DEEPTAM_RETURN_IF_ERROR(need_per_tensor_s8_out(c, y));
    DEEPTAM_RETURN_IF_ERROR(
        check_requant_table(c, summands, summands + 1, 2, "rescale table"));
  } else {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  for (int32_t i = 0; i < summands; ++i) {
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, c.in[i], "summand", x.dtype));
    if (!same_dims(c.in[i], x)) {
      return fail(c, "input %d dims %s do not match input 0 dims %s", i, DimsStr(c.in[i]).s,
                  DimsStr(x).s);
    }
  }
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", x.dtype));
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  return attrs_zero_from(c, 0);
}

Status check_concat(const Ctx& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 2, kMaxOpInputs, 1));
  const TensorInfo& y = c.out[0];
  if (y.rank < 1) return fail(c, "output '%.48s' has rank 0", y.name);
  const int32_t axis = y.rank - 1;
  if (c.op.attrs[attr::kAxis] != axis) {
    return fail(c, "axis %d (channel concat: expected %d)", c.op.attrs[attr::kAxis], axis);
  }
  if (y.dtype != DType::kS8 && y.dtype != DType::kF32) {
    return fail(c, "output dtype %s not supported", dtype_name(y.dtype));
  }
  int64_t sum = 0;
  for (int32_t i = 0; i < c.op.num_inputs; ++i) {
    const TensorInfo& x = c.in[i];
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, x, "input", y.dtype));
    DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", y.rank));
    for (int d = 0; d < axis; ++d) {
      if (x.dims[d] != y.dims[d]) {
        return fail(c, "input %d dims %s do not match output dims %s outside the channel axis", i,
                    DimsStr(x).s, DimsStr(y).s);
      }
    }
    if (y.dtype == DType::kS8) {
      if (x.quant.count == 0) return fail(c, "input %d '%.48s' has no quantization", i, x.name);
      // Zero-copy: each input is a channel slice of the output and shares its params.
      if (y.quant.count > 1 && y.quant.axis != axis) {
        return fail(c, "output per-channel quantization must be on the channel axis");
      }
      if (x.quant.count > 1 && x.quant.axis != axis) {
        return fail(c, "input %d per-channel quantization must be on the channel axis", i);
      }
      // Both per tensor: one comparison (a hostile channel count must not cost a loop).
      const int64_t n = x.quant.count == 1 && y.quant.count == 1 ? 1 : x.dims[axis];
      for (int64_t k = 0; k < n; ++k) {
        const int64_t j = sum + k < y.dims[axis] ? sum + k : 0;
        const float sx = q_scale(x.quant, k), sy = q_scale(y.quant, y.quant.count == 1 ? 0 : j);
        if (std::memcmp(&sx, &sy, sizeof sx) != 0 ||
            q_zp(x.quant, k) != q_zp(y.quant, y.quant.count == 1 ? 0 : j)) {
          return fail(c, "input %d '%.48s' quantization differs from the output's (channel %lld)", i,
                      x.name, static_cast<long long>(k));
        }
      }
    }
    sum += x.dims[axis];
  }
  if (sum != y.dims[axis]) {
    return fail(c, "output channels %d != sum of input channels %lld", y.dims[axis],
                static_cast<long long>(sum));
  }
  return attrs_zero_from(c, 1);
}

Status check_crop(const Ctx& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, y, "output", 4));
  DEEPTAM_RETURN_IF_ERROR(need_same_quant(c, x, y));
  const int64_t oy = c.op.attrs[attr::kOffsetY], ox = c.op.attrs[attr::kOffsetX];
  if (oy < 0 || ox < 0) return fail(c, "offsets (%lld, %lld) negative", static_cast<long long>(oy),
                                    static_cast<long long>(ox));
  if (y.dims[0] != x.dims[0] || y.dims[3] != x.dims[3] || oy + y.dims[1] > x.dims[1] ||
      ox + y.dims[2] > x.dims[2]) {
    return fail(c, "output dims %s at offset (%lld, %lld) do not fit in input dims %s",
                DimsStr(y).s, static_cast<long long>(oy), static_cast<long long>(ox),
                DimsStr(x).s);
  }
  return attrs_zero_from(c, 2);
}

Status check_resize_nearest(const Ctx& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, x, "input", 4));
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, y, "output", 4));
  DEEPTAM_RETURN_IF_ERROR(need_same_quant(c, x, y));
  const int64_t fy = c.op.attrs[attr::kFactorY], fx = c.op.attrs[attr::kFactorX];
  if (fy < 1 || fx < 1) {
    return fail(c, "factors %lldx%lld (must be >= 1)", static_cast<long long>(fy),
                static_cast<long long>(fx));
  }
  // out = floor(in / f) or ceil(in / f); either way every sample f*(out-1) lies inside.
  const auto ok = [](int64_t in, int64_t out, int64_t f) {
    return out == in / f || out == (in + f - 1) / f;
  };
  if (y.dims[0] != x.dims[0] || y.dims[3] != x.dims[3] || !ok(x.dims[1], y.dims[1], fy) ||
      !ok(x.dims[2], y.dims[2], fx)) {
    return fail(c, "output dims %s inconsistent with input dims %s and factors %lldx%lld",
                DimsStr(y).s, DimsStr(x).s, static_cast<long long>(fy),
                static_cast<long long>(fx));
  }
  return attrs_zero_from(c, 2);
}

Status check_abs_tanh(const Ctx& c) {
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  } else if (x.dtype == DType::kS8) {
    DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 2, 2, 1));
    const TensorInfo& t = c.in[1];
    DEEPTAM_RETURN_IF_ERROR(need_constant(c, t, "lookup table"));
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, t, "lookup table", DType::kS8));
    if (t.rank != 1 || t.dims[0] != 256) {
      return fail(c, "lookup table '%.48s' dims %s (expected [256])", t.name, DimsStr(t).s);
    }
  } else {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", x.dtype));
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  return attrs_zero_from(c, 0);
}

// The s8 softmax / soft-argmin exp table: an s32 constant [256] (docs/quantization.md).
Status check_exp_table(const Ctx& c, const TensorInfo& t) {
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, t, "exp table"));
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, t, "exp table", DType::kS32));
  if (t.rank != 1 || t.dims[0] != 256) return fail(c, "exp table dims %s (expected [256])", DimsStr(t).s);
  return Status::kOk;
}

Status check_softmax(const Ctx& c) {
  const bool s8 = c.in[0].dtype == DType::kS8;
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, s8 ? 2 : 1, s8 ? 2 : 1, 1));
  if (s8) DEEPTAM_RETURN_IF_ERROR(check_exp_table(c, c.in[1]));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.rank < 1) return fail(c, "input '%.48s' has rank 0", x.name);
  if (c.op.attrs[attr::kAxis] != x.rank - 1) {
    return fail(c, "axis %d (softmax over the channel axis: expected %d)", c.op.attrs[attr::kAxis],
                x.rank - 1);
  }
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  if (x.dtype == DType::kF32) {
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", DType::kF32));
  } else if (x.dtype == DType::kS8) {
    if (y.dtype == DType::kS8) {
      if (y.quant.count != 1 || y.quant.scale[0] != 1.0f / 256.0f || y.quant.zero_point[0] != -128) {
        return fail(c, "s8 output '%.48s' must have scale 1/256 and zero point -128", y.name);
      }
    } else if (y.dtype != DType::kF32) {
      return fail(c, "output dtype %s not supported", dtype_name(y.dtype));
    }
  } else {
    return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
  }
  return attrs_zero_from(c, 1);
}

Status check_soft_argmin(const Ctx& c) {
  // f32: L, labels[, m]; s8: L, labels[, m], exp table.
  const bool s8 = c.in[0].dtype == DType::kS8;
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, s8 ? 3 : 2, s8 ? 4 : 3, 1));
  if (s8) DEEPTAM_RETURN_IF_ERROR(check_exp_table(c, c.in[c.op.num_inputs - 1]));
  const bool has_m = c.op.num_inputs == (s8 ? 4 : 3);
  const TensorInfo& l = c.in[0];
  const TensorInfo& labels = c.in[1];
  const TensorInfo& y = c.out[0];
  DEEPTAM_RETURN_IF_ERROR(need_rank(c, l, "input", 4));
  if (l.dtype != DType::kF32 && l.dtype != DType::kS8) {
    return fail(c, "input '%.48s' dtype %s not supported", l.name, dtype_name(l.dtype));
  }
  DEEPTAM_RETURN_IF_ERROR(need_constant(c, labels, "labels"));
  DEEPTAM_RETURN_IF_ERROR(need_dtype(c, labels, "labels", DType::kF32));
  if (labels.rank != 1 || labels.dims[0] != l.dims[3]) {
    return fail(c, "labels dims %s (expected [%d])", DimsStr(labels).s, l.dims[3]);
  }
  const int64_t want[4] = {l.dims[0], l.dims[1], l.dims[2], 1};
  const DType want_dt[2] = {DType::kF32, l.dtype};
  const TensorInfo* checks[2] = {&y, has_m ? &c.in[2] : nullptr};
  const char* what[2] = {"output", "multiplier"};
  for (int i = 0; i < 2; ++i) {
    if (checks[i] == nullptr) continue;
    const TensorInfo& t = *checks[i];
    if (t.dtype != want_dt[0] && t.dtype != want_dt[1]) {
      return fail(c, "%s '%.48s' dtype %s not supported", what[i], t.name, dtype_name(t.dtype));
    }
    const int64_t have[4] = {t.dims[0], t.dims[1], t.dims[2], t.dims[3]};
    if (t.rank != 4 || std::memcmp(want, have, sizeof want) != 0) {
      return fail(c, "%s dims %s (expected %s)", what[i], DimsStr(t).s, DimsStr(want, 4).s);
    }
  }
  return attrs_zero_from(c, 0);
}

Status check_convert(const Ctx& c, bool quantize) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (quantize) {
    if (x.dtype != DType::kF32 && x.dtype != DType::kU8 && x.dtype != DType::kS8) {
      return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
    }
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", DType::kS8));
  } else {
    if (x.dtype != DType::kS8 && x.dtype != DType::kU8) {
      return fail(c, "input '%.48s' dtype %s not supported", x.name, dtype_name(x.dtype));
    }
    DEEPTAM_RETURN_IF_ERROR(need_dtype(c, y, "output", DType::kF32));
  }
  if ((x.dtype == DType::kS8 || x.dtype == DType::kU8) && x.quant.count == 0) {
    return fail(c, "input '%.48s' has no quantization parameters", x.name);
  }
  DEEPTAM_RETURN_IF_ERROR(need_same_dims(c, y, x, "output"));
  return attrs_zero_from(c, 0);
}

Status check_reshape(const Ctx& c) {
  DEEPTAM_RETURN_IF_ERROR(check_io_counts(c, 1, 1, 1));
  const TensorInfo& x = c.in[0];
  const TensorInfo& y = c.out[0];
  if (x.elements() != y.elements()) {
    return fail(c, "output dims %s hold %lld elements, input dims %s hold %lld", DimsStr(y).s,
                static_cast<long long>(y.elements()), DimsStr(x).s,
                static_cast<long long>(x.elements()));
  }
  if (x.quant.count > 1 || y.quant.count > 1) {
    return fail(c, "per-channel quantized tensors cannot be reshaped");
  }
  DEEPTAM_RETURN_IF_ERROR(need_same_quant(c, x, y));
  return attrs_zero_from(c, 0);
}

}  // namespace

Status validate_op(const ModelView& model, int32_t index, const OpInfo& op, ErrorInfo* err,
                   uint64_t* table_memo) {
  Ctx c{model, index, op, err, {}, {}, table_memo};
  for (int32_t i = 0; i < op.num_inputs; ++i) c.in[i] = model.tensor(op.inputs[i]);
  for (int32_t i = 0; i < op.num_outputs; ++i) c.out[i] = model.tensor(op.outputs[i]);
  if (op.num_inputs < 1) return fail(c, "no inputs");
  switch (op.type) {
    case OpType::kConv2d: return check_conv(c, false);
    case OpType::kTConv2d: return check_conv(c, true);
    case OpType::kFullyConnected: return check_fc(c);
    case OpType::kAdd: return check_add(c);
    case OpType::kConcat: return check_concat(c);
    case OpType::kCrop: return check_crop(c);
    case OpType::kResizeNearest: return check_resize_nearest(c);
    case OpType::kAbsTanh: return check_abs_tanh(c);
    case OpType::kSoftmax: return check_softmax(c);
    case OpType::kSoftArgmin: return check_soft_argmin(c);
    case OpType::kQuantize: return check_convert(c, true);
    case OpType::kDequantize: return check_convert(c, false);
    case OpType::kReshape: return check_reshape(c);
    case OpType::kInvalid:
    case OpType::kCount: break;
  }
  return fail(c, "invalid op type");
}

}  // namespace internal
}  // namespace deeptam
