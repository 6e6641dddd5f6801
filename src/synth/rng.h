#pragma once
// A seeded random source whose sequence is fixed by this file alone (std:: distributions differ
// between standard libraries), so the same seed gives byte-identical corpora everywhere.

#include <cmath>
#include <cstdint>

namespace decouple::synth {

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast, good enough for procedural motion.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}

  std::uint64_t next_u64() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n); n > 0.
  int index(int n) { return static_cast<int>(uniform() * n); }
  /// +1 or -1 with equal odds.
  double sign() { return uniform() < 0.5 ? -1.0 : 1.0; }

 private:
  std::uint64_t state_;
};

}  // namespace decouple::synth
