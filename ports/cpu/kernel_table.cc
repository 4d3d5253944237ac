// The default kernel table: per (op, domain) and per stage kernel, the port kernels of every
// compiled ISA in preference order (most specific first), then the reference kernel of
// lib/kernels.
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
  KernelEntry stage_entries[kNumStageKernels][kMaxEntries];
  KernelTable table;
};

void append_to(KernelList* dst, KernelEntry* storage, const KernelList& list) {
  for (int32_t i = 0; i < list.count && dst->count < kMaxEntries; ++i) {
    storage[dst->count++] = list.entries[i];
  }
}

void append(TableStorage* s, int op, int d, const KernelList& list) {
  append_to(&s->table.lists[op][d], s->entries[op][d], list);
}

void build_stage(TableStorage* s, int k) {
  KernelList* dst = &s->table.stages[k];
  dst->entries = s->stage_entries[k];
  dst->count = 0;
  const auto stage = static_cast<StageKernel>(k);
#if DEEPTAM_HAVE_AVX512VNNI
  append_to(dst, s->stage_entries[k], ports::avx512vnni_stage_kernels(stage));
#endif
#if DEEPTAM_HAVE_AVX2
  append_to(dst, s->stage_entries[k], ports::avx2_stage_kernels(stage));
#endif
#if DEEPTAM_HAVE_SSE41
  append_to(dst, s->stage_entries[k], ports::sse41_stage_kernels(stage));
#endif
#if DEEPTAM_HAVE_NEON
  append_to(dst, s->stage_entries[k], ports::neon_stage_kernels(stage));
#endif
  append_to(dst, s->stage_entries[k], reference_stage_kernels(stage));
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
  for (int k = 0; k < kNumStageKernels; ++k) build_stage(sp, k);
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
