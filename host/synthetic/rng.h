// Fixed, portable pseudo-random numbers for the synthetic renderer: splitmix64 for seeding and
// per-pixel hashing, pcg32 for sequential draws. Never std:: distributions: their output differs
// between standard libraries, and every rendered byte must be reproducible from the seed.
#ifndef DEEPTAM_HOST_SYNTHETIC_RNG_H_
#define DEEPTAM_HOST_SYNTHETIC_RNG_H_

#include <cstdint>

namespace deeptam {
namespace synthetic {

/// splitmix64 finaliser: a bijective 64-bit mix. Stateless, so usable as a counter-based hash.
static inline uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Hash of a key path (seed, a, b): used to derive independent streams per scene, frame, pixel.
static inline uint64_t hash3(uint64_t seed, uint64_t a, uint64_t b) {
  return mix64(mix64(mix64(seed) ^ a) ^ (b * 0xD6E8FEB86659FD93ull));
}

/// Uniform float in [0, 1) from the top 24 bits.
static inline float u01_from_bits(uint64_t bits) {
  return static_cast<float>(bits >> 40) * (1.0f / 16777216.0f);
}

/// Approximately standard normal from 64 random bits: sum of four 16-bit uniforms (Irwin-Hall),
/// scaled to unit variance. Pure integer/float arithmetic, so identical on every platform.
static inline float gauss_from_bits(uint64_t bits) {
  const uint32_t a = static_cast<uint32_t>(bits & 0xFFFF);
  const uint32_t b = static_cast<uint32_t>((bits >> 16) & 0xFFFF);
  const uint32_t c = static_cast<uint32_t>((bits >> 32) & 0xFFFF);
  const uint32_t d = static_cast<uint32_t>(bits >> 48);
  const float s = static_cast<float>(a + b + c + d) * (1.0f / 65536.0f) - 2.0f;  // var 1/3
  return s * 1.7320508f;
}

/// PCG32 (XSH-RR), seeded through splitmix64. Deterministic sequential draws.
class Pcg32 {
 public:
  explicit Pcg32(uint64_t seed, uint64_t stream = 0) {
    inc_ = (mix64(stream) << 1u) | 1u;
    state_ = 0;
    next_u32();
    state_ += mix64(seed);
    next_u32();
  }
  uint32_t next_u32() {
    const uint64_t old = state_;
    state_ = old * 6364136223846793005ull + inc_;
    const uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }
  uint64_t next_u64() { return (uint64_t{next_u32()} << 32) | next_u32(); }
  /// Uniform double in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
  /// Uniform double in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n); n > 0. Lemire-free modulo: the bias (n / 2^32) is irrelevant here.
  int below(int n) { return static_cast<int>(next_u32() % static_cast<uint32_t>(n)); }
  /// Uniform integer in [lo, hi] inclusive.
  int range(int lo, int hi) { return lo + below(hi - lo + 1); }
  /// Approximately standard normal (see gauss_from_bits).
  double gauss() { return static_cast<double>(gauss_from_bits(next_u64())); }
  bool chance(double p) { return uniform() < p; }

 private:
  uint64_t state_;
  uint64_t inc_;
};

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_RNG_H_
