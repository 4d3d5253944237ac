// Internal: the scalar reference of the cost-volume sampling row (lib/mapping/cost_volume.cc),
// exposed for the port-kernel tests (tests/kernels/cost_volume_row_test.cc).
#ifndef DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_
#define DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_

#include "lib/kernels/params/cost_volume_row.h"

namespace deeptam {
namespace mapping {

/// The normative row of lib/kernels/params/cost_volume_row.h (scalar C++, the oracle).
void cost_volume_row_reference(const CostVolumeRowArgs& args);

}  // namespace mapping
}  // namespace deeptam

#endif  // DEEPTAM_LIB_MAPPING_COST_VOLUME_ROW_H_
