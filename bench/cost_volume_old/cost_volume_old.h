// The pre-#25 fixed-point cost volume (single thread, AVX2 row), compiled into
// deeptam_mapping_bench only, so that old and new are timed in one run.
#ifndef DEEPTAM_BENCH_COST_VOLUME_OLD_COST_VOLUME_OLD_H_
#define DEEPTAM_BENCH_COST_VOLUME_OLD_COST_VOLUME_OLD_H_

#include <cstddef>
#include <cstdint>

#include "deeptam/mapping/cost_volume.h"
#include "deeptam/status.h"

namespace deeptam {
namespace bench_old {

/// The row arguments as they were (lib/kernels/params/cost_volume_row.h before #25).
struct OldRowArgs {
  float fx = 0, fy = 0, cx = 0, cy = 0, inv_fx = 0, inv_fy = 0;
  float r[9] = {};
  float t[3] = {};
  int32_t width = 0, height = 0, labels = 0;
  int32_t y = 0;
  const float* lambda = nullptr;
  const float* depth = nullptr;
  const uint8_t* depth_ok = nullptr;
  const float* base_row = nullptr;
  const uint8_t* key_row = nullptr;
  const uint8_t* frame = nullptr;
  uint32_t* a = nullptr;
  uint8_t* mask = nullptr;
};

Status old_row_avx2(const OldRowArgs& g);

size_t old_cost_volume_scratch_bytes(const mapping::CostVolumeConfig& config);

/// Fixed band only, one thread; scratch 64-byte aligned, old_cost_volume_scratch_bytes long.
Status old_cost_volume_s8(const mapping::CostVolumeConfig& config,
                          const mapping::CostVolumeQuant& q,
                          const geometry::NormalizedIntrinsics& k, const uint8_t* key_rgb,
                          const mapping::CostVolumeFrame* frames, int32_t n, const TensorView& out,
                          void* scratch);

}  // namespace bench_old
}  // namespace deeptam

#endif  // DEEPTAM_BENCH_COST_VOLUME_OLD_COST_VOLUME_OLD_H_
