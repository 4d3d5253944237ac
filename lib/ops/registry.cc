// The op table: DEEPTAM_OPS (deeptam/ops.h) turned into OpDef lookups, and the op-level queries
// that read it (names, weights, reference kernels). Adding an op is its op file and its line in
// DEEPTAM_OPS; nothing here changes.
#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "lib/ops/op.h"

namespace deeptam {
namespace internal {

#define DEEPTAM_OP_DECLARE(e, number, name) extern const OpDef e##Op;
DEEPTAM_OPS(DEEPTAM_OP_DECLARE)
#undef DEEPTAM_OP_DECLARE

namespace {

struct OpRow {
  OpType type;
  const char* name;
  const OpDef* def;
};

#define DEEPTAM_OP_ROW(e, number, name) {OpType::e, #name, &e##Op},
constexpr OpRow kOps[] = {DEEPTAM_OPS(DEEPTAM_OP_ROW)};
#undef DEEPTAM_OP_ROW

constexpr int kNumOps = static_cast<int>(sizeof(kOps) / sizeof(kOps[0]));
static_assert(kNumOps + 1 == static_cast<int>(OpType::kCount),
              "DEEPTAM_OPS numbers must be consecutive from 1");

constexpr bool rows_in_order() {
  for (int i = 0; i < kNumOps; ++i) {
    if (static_cast<int>(kOps[i].type) != i + 1) return false;
  }
  return true;
}
static_assert(rows_in_order(), "DEEPTAM_OPS lines must be in number order");

const OpRow* row_of(OpType t) {
  const int i = static_cast<int>(t) - 1;
  return i >= 0 && i < kNumOps ? &kOps[i] : nullptr;
}

}  // namespace

const OpDef* op_def(OpType t) {
  const OpRow* r = row_of(t);
  return r != nullptr ? r->def : nullptr;
}

}  // namespace internal

const char* op_type_name(OpType t) {
  const internal::OpRow* r = internal::row_of(t);
  return r != nullptr ? r->name : "invalid";
}

bool op_has_weights(OpType t) {
  const internal::OpDef* d = internal::op_def(t);
  return d != nullptr && d->weighted;
}

KernelList reference_kernels(OpType op, KernelDomain domain) {
  const internal::OpDef* d = internal::op_def(op);
  const int k = static_cast<int>(domain);
  if (d == nullptr || k < 0 || k >= kNumDomains) return KernelList{};
  return d->reference[k];
}

}  // namespace deeptam
