// Measured int8 MAC peak of one core for the AVX2 and SSE4.1 paths: independent
// (v)pmaddwd + (v)paddd pairs, no memory, inline asm (no spills). pmaddwd on int16 is how those
// paths multiply int8 without saturating int16 sums (docs/style.md 2.5): 16 MACs per ymm, 8 per
// xmm. Only called when the host has the path (the assembler accepts the mnemonics regardless of
// compiler flags).
#include <chrono>
#include <cstdint>

namespace deeptam {
namespace bench {

namespace {

template <class Body>
double best_gmacs(Body body, int64_t iters, double macs_per_iter) {
  double best = 0.0;
  for (int rep = 0; rep < 7; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    body(iters);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double g = static_cast<double>(iters) * macs_per_iter / s * 1e-9;
    if (g > best) best = g;
  }
  return best;
}

}  // namespace

double clock_ghz() {
  // 16 dependent integer adds per iteration (1 cycle latency each on every x86 core since
  // P6): iterations * 16 / seconds is the core clock while this runs; the loop counter is a
  // separate chain. Lets the bench check the VNNI peak against vpdpbusd per cycle.
  double best = 0.0;
  constexpr int64_t kIters = 10000000;
  for (int rep = 0; rep < 7; ++rep) {
    int64_t n = kIters, acc = 0;
    const auto t0 = std::chrono::steady_clock::now();
    __asm__ volatile("1:\n\t"
#define A "add %2, %1\n\t"
                     A A A A A A A A A A A A A A A A
#undef A
                     "dec %0\n\t"
                     "jnz 1b\n\t"
                     : "+r"(n), "+r"(acc)
                     : "r"(int64_t{1})
                     : "cc");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double g = static_cast<double>(kIters) * 16.0 / s * 1e-9;
    if (g > best) best = g;
  }
  return best;
}

double avx2_peak_gmacs() {
  // 12 vpmaddwd per iteration into 6 temporaries, each added into one of 6 accumulators.
  return best_gmacs(
      [](int64_t n) {
        __asm__ volatile(
            "vpxor %%ymm14, %%ymm14, %%ymm14\n\t"
            "vpcmpeqd %%ymm15, %%ymm15, %%ymm15\n\t"
            "1:\n\t"
#define MA(t, a) \
  "vpmaddwd %%ymm15, %%ymm14, %%ymm" #t "\n\tvpaddd %%ymm" #t ", %%ymm" #a ", %%ymm" #a "\n\t"
            MA(6, 0) MA(7, 1) MA(8, 2) MA(9, 3) MA(10, 4) MA(11, 5) MA(6, 0) MA(7, 1) MA(8, 2)
                MA(9, 3) MA(10, 4) MA(11, 5)
#undef MA
                    "dec %0\n\t"
                    "jnz 1b\n\t"
                    "vzeroupper\n\t"
            : "+r"(n)
            :
            : "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9",
              "xmm10", "xmm11", "xmm14", "xmm15", "cc");
      },
      4000000, 12 * 16.0);
}

double sse41_peak_gmacs() {
  return best_gmacs(
      [](int64_t n) {
        __asm__ volatile(
            "pxor %%xmm14, %%xmm14\n\t"
            "pcmpeqd %%xmm15, %%xmm15\n\t"
            "1:\n\t"
#define MA(t, a)                                                                               \
  "movdqa %%xmm15, %%xmm" #t "\n\tpmaddwd %%xmm14, %%xmm" #t "\n\tpaddd %%xmm" #t ", %%xmm" #a \
  "\n\t"
            MA(6, 0) MA(7, 1) MA(8, 2) MA(9, 3) MA(10, 4) MA(11, 5) MA(6, 0) MA(7, 1) MA(8, 2)
                MA(9, 3) MA(10, 4) MA(11, 5)
#undef MA
                    "dec %0\n\t"
                    "jnz 1b\n\t"
            : "+r"(n)
            :
            : "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9",
              "xmm10", "xmm11", "xmm14", "xmm15", "cc");
      },
      4000000, 12 * 8.0);
}

}  // namespace bench
}  // namespace deeptam
