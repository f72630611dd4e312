// A seeded generator whose output is the same on every platform and standard library (std::uniform_*_distribution
// is implementation-defined, so it is not used where results must be reproducible byte for byte).
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>

namespace hdmnet {

/// SplitMix64's finaliser: a fast, well-mixed hash of 64 bits, for deriving independent seeds from a master seed.
inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// The starting value of our content seeds. FNV-1a's offset basis is 14695981039346656037; this one lost its last
/// digit when it was first written, and is kept so that every seed, hence every published RANSAC and robust-mode
/// result, stays as it was. Any start mixes as well.
inline constexpr uint64_t kFnv1aOffset = 1469598103934665603ull;

/// FNV-1a over `n` bytes, continuing from `h`: seeds derived from content (a pair's samplings that do not depend on
/// which pairs came before it).
inline uint64_t fnv1a(const void* data, std::size_t n, uint64_t h = kFnv1aOffset) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  uint64_t next_u64() { return engine_(); }
  /// Uniform integer in [0, n), n > 0 (Lemire's multiply-and-reject; unbiased).
  uint64_t uniform_index(uint64_t n) {
    while (true) {
      const unsigned __int128 m = static_cast<unsigned __int128>(engine_()) * n;
      const uint64_t low = static_cast<uint64_t>(m);
      if (low >= n || low >= (-n) % n) return static_cast<uint64_t>(m >> 64);
    }
  }
  /// Uniform double in [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  /// Standard normal (Box-Muller on uniform01, so reproducible everywhere).
  double normal();

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace hdmnet
