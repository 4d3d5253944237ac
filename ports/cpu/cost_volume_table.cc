// The cost-volume sampling-row kernels of this build (lib/kernels/params/cost_volume_row.h), best
// ISA first, for cost_volume_select_kernel (lib/mapping). Like kernel_table.cc, it lists only the
// ISAs compiled in (DEEPTAM_HAVE_<ISA>); the scalar reference in lib/mapping is not listed.
#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace ports {
#if DEEPTAM_HAVE_AVX2
namespace avx2 {
void cost_volume_row_avx2(const CostVolumeRowArgs& args);
}  // namespace avx2
#endif
#if DEEPTAM_HAVE_SSE41
namespace sse41 {
void cost_volume_row_sse41(const CostVolumeRowArgs& args);
}  // namespace sse41
#endif
#if DEEPTAM_HAVE_NEON && defined(__aarch64__)
namespace neon {
void cost_volume_row_neon(const CostVolumeRowArgs& args);
}  // namespace neon
#endif
}  // namespace ports

namespace {

// Never empty (a zero-length array is not C++): the last entry is a null placeholder.
constexpr CostVolumeRowEntry kRows[] = {
#if DEEPTAM_HAVE_AVX2
    {"cost_volume_row_avx2", Isa::kAvx2, ports::avx2::cost_volume_row_avx2},
#endif
#if DEEPTAM_HAVE_SSE41
    {"cost_volume_row_sse41", Isa::kSse41, ports::sse41::cost_volume_row_sse41},
#endif
#if DEEPTAM_HAVE_NEON && defined(__aarch64__)
    // aarch64 only: the row needs vdivq_f32 / FRINTM, which armv7 NEON lacks (an armv7 build
    // runs the scalar reference).
    {"cost_volume_row_neon", Isa::kNeon, ports::neon::cost_volume_row_neon},
#endif
    {nullptr, Isa::kReference, nullptr},
};

}  // namespace

CostVolumeRowKernels cost_volume_row_kernels() {
  CostVolumeRowKernels k;
  k.entries = kRows;
  k.count = static_cast<int32_t>(sizeof(kRows) / sizeof(kRows[0])) - 1;
  return k;
}

}  // namespace deeptam
