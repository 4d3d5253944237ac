// Offline computation of requantization multipliers (lib/kernels/requant.h format).
#ifndef DEEPTAM_QUANT_MULTIPLIER_H_
#define DEEPTAM_QUANT_MULTIPLIER_H_

#include <cstdint>

#include "deeptam/status.h"
#include "lib/kernels/requant.h"

namespace deeptam {
namespace quant {

/// Encodes real >= 0 as mult * 2^(shift - 31), mult in [2^30, 2^31), shift in [-31, 30], with
/// mult rounded to nearest in double precision. real == 0, or a real so small that every int32
/// accumulator rounds to 0, gives mult = 0 (dead channel). kInvalidArgument for negative, NaN,
/// or real >= 2^30 (not representable).
Status quantize_multiplier(double real, int32_t* mult, int32_t* shift);

/// The RequantChannel for output scale factor m = s_in * s_w / s_out with a fused activation:
/// alpha = 1 (none), alpha = leak (leaky ReLU, applied when acc < 0), alpha = 0 (ReLU).
Status requant_channel(double m, double alpha, RequantChannel* out);

}  // namespace quant
}  // namespace deeptam

#endif  // DEEPTAM_QUANT_MULTIPLIER_H_
