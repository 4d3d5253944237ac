// Measured int8 peak of one core: independent vpdpbusd zmm chains (64 MACs each), no memory.
#include <chrono>
#include <cstdint>

namespace deeptam {
namespace bench {

double vnni_peak_gmacs() {
  // 20 independent accumulators (zmm0-19) of one vpdpbusd each per iteration: enough chains to
  // cover latency x throughput on every current core; inline asm so no spill can creep in.
  constexpr int64_t kIters = 4000000;
  constexpr int kChains = 20;
  double best = 0.0;
  for (int rep = 0; rep < 7; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    int64_t n = kIters;
    __asm__ volatile(
        "vpxord %%zmm20, %%zmm20, %%zmm20\n\t"
        "vpternlogd $0xff, %%zmm21, %%zmm21, %%zmm21\n\t"
        "1:\n\t"
#define DP(i) "vpdpbusd %%zmm21, %%zmm20, %%zmm" #i "\n\t"
        DP(0) DP(1) DP(2) DP(3) DP(4) DP(5) DP(6) DP(7) DP(8) DP(9) DP(10) DP(11) DP(12) DP(13)
            DP(14) DP(15) DP(16) DP(17) DP(18) DP(19)
#undef DP
                "dec %0\n\t"
                "jnz 1b\n\t"
        : "+r"(n)
        :
        : "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10",
          "xmm11", "xmm12", "xmm13", "xmm14", "xmm15", "xmm16", "xmm17", "xmm18", "xmm19", "xmm20",
          "xmm21", "cc");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double g = static_cast<double>(kIters) * kChains * 64.0 / s * 1e-9;
    if (g > best) best = g;
  }
  return best;
}

}  // namespace bench
}  // namespace deeptam
