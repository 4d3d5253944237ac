// The default kernel table: per (op, domain), the port kernels of every compiled ISA in
// preference order (most specific first), then the reference kernel of lib/kernels.
// Selection among them happens at plan time (lib/core/planner.cc), not here.
#include "deeptam/dispatch.h"
#include "lib/kernels/reference_kernels.h"
#include "ports/cpu/port_kernels.h"

namespace deeptam {
namespace {

constexpr int kOps = static_cast<int>(OpType::kCount);
constexpr int kMaxEntries = 8;

struct TableStorage {
  KernelEntry entries[kOps][kNumDomains][kMaxEntries];
  KernelTable table;
};

void append(TableStorage* s, int op, int d, const KernelList& list) {
  KernelList& dst = s->table.lists[op][d];
  for (int32_t i = 0; i < list.count && dst.count < kMaxEntries; ++i) {
    s->entries[op][d][dst.count++] = list.entries[i];
  }
}

void build(TableStorage* sp) {
  TableStorage& s = *sp;
  for (int op = 0; op < kOps; ++op) {
    for (int d = 0; d < kNumDomains; ++d) {
      s.table.lists[op][d].entries = s.entries[op][d];
      s.table.lists[op][d].count = 0;
      const auto o = static_cast<OpType>(op);
      const auto dom = static_cast<KernelDomain>(d);
      // Port kernels, best ISA first; the planner skips those the CPU lacks.
#if DEEPTAM_HAVE_AVX512VNNI
      append(sp, op, d, ports::avx512vnni_kernels(o, dom));
#endif
#if DEEPTAM_HAVE_AVX2
      append(sp, op, d, ports::avx2_kernels(o, dom));
#endif
#if DEEPTAM_HAVE_SSE41
      append(sp, op, d, ports::sse41_kernels(o, dom));
#endif
#if DEEPTAM_HAVE_NEON_DOT
      append(sp, op, d, ports::neon_dot_kernels(o, dom));
#endif
#if DEEPTAM_HAVE_NEON
      append(sp, op, d, ports::neon_kernels(o, dom));
#endif
      static_cast<void>(o);
      static_cast<void>(dom);
      append(sp, op, d, reference_kernels(static_cast<OpType>(op), static_cast<KernelDomain>(d)));
    }
  }
  s.table.compiled = compiled_isa();
  s.table.runnable = IsaSet(compiled_isa().bits() & host_isa().bits());
}

}  // namespace

IsaSet compiled_isa() {
  IsaSet set = IsaSet::of(Isa::kReference);
#if DEEPTAM_HAVE_SSE41
  set = set.with(Isa::kSse41);
#endif
#if DEEPTAM_HAVE_AVX2
  set = set.with(Isa::kAvx2);
#endif
#if DEEPTAM_HAVE_AVX512VNNI
  set = set.with(Isa::kAvx512Vnni);
#endif
#if DEEPTAM_HAVE_NEON
  set = set.with(Isa::kNeon);
#endif
#if DEEPTAM_HAVE_NEON_DOT
  set = set.with(Isa::kNeonDot);
#endif
  return set;
}

const KernelTable& default_kernels() {
  static TableStorage storage;  // entries point into it: build in place, never copy
  static const bool built = (build(&storage), true);
  static_cast<void>(built);
  return storage.table;
}

}  // namespace deeptam
