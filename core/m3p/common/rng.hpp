#pragma once
// Deterministic random streams.
//
// Every random draw in m3p comes from an explicit Rng whose seed is derived from the run seed and a
// tuple of integers naming the draw's place (purpose, step, candidate, mode, ...). Streams never
// depend on thread scheduling or construction order, so a run is a function of its seed whatever
// the thread count. The generator is xoshiro256++ seeded through SplitMix64; the normal variate is
// the Marsaglia polar method implemented here (not std::normal_distribution, whose algorithm is
// implementation-defined) so that results are identical across standard libraries.

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>

namespace m3p {

/// Names of the independent purposes a stream can serve; part of the stream key.
enum class StreamPurpose : std::uint64_t {
  kLattice = 1,         ///< offset of the Algorithm 1 sample lattice
  kRoadmapNodes = 2,    ///< roadmap / uniqueness-graph node sampling
  kInitialSensing = 3,  ///< sensor noise while the robot stands still in Algorithm 1
  kExecution = 4,       ///< motion and sensor noise of the true robot, per step
  kCandidate = 5,       ///< RRT* of one candidate policy (replan, mode)
  kKidnap = 6,          ///< tests and simulated kidnappings
  kMonteCarlo = 7,      ///< Monte Carlo simulations (FIRM edges, studies)
  kBaseline = 8,        ///< baselines (random policy)
  kParticleFilter = 9,  ///< the particle filter: initial, motion, resampling and injected draws
};

/// SplitMix64 finaliser: a bijective 64-bit mixer.
inline constexpr std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Derives a stream key from a seed, a purpose and indices; order matters.
inline std::uint64_t StreamKey(std::uint64_t seed, StreamPurpose purpose,
                               std::initializer_list<std::uint64_t> indices = {}) {
  std::uint64_t h = Mix64(seed ^ 0x6D3370u);
  h = Mix64(h ^ static_cast<std::uint64_t>(purpose));
  for (std::uint64_t i : indices) h = Mix64(h ^ Mix64(i + 0x1234567ull));
  return h;
}

/// xoshiro256++ with helpers for the distributions m3p needs. Cheap to copy; not thread safe
/// (each task owns its own).
class Rng {
 public:
  using result_type = std::uint64_t;

  explicit Rng(std::uint64_t key = 0) { Reseed(key); }
  Rng(std::uint64_t seed, StreamPurpose purpose, std::initializer_list<std::uint64_t> indices = {})
      : Rng(StreamKey(seed, purpose, indices)) {}

  void Reseed(std::uint64_t key) {
    std::uint64_t x = key;
    for (auto& s : s_) {
      x += 0x9E3779B97F4A7C15ull;
      std::uint64_t z = x;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      s = z ^ (z >> 31);
    }
  }

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }

  result_type operator()() {
    const std::uint64_t result = Rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform01() { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  /// Uniform integer in [0, n); n > 0. Lemire's multiply-shift (bias < 2^-64 * n, negligible).
  std::uint64_t UniformInt(std::uint64_t n) {
    __extension__ using U128 = unsigned __int128;
    return static_cast<std::uint64_t>((static_cast<U128>((*this)()) * n) >> 64);
  }
  /// Standard normal variate (Marsaglia polar method; the second variate is discarded so that a
  /// draw never depends on the parity of earlier draws).
  double Normal() {
    for (;;) {
      const double u = 2.0 * Uniform01() - 1.0;
      const double v = 2.0 * Uniform01() - 1.0;
      const double s = u * u + v * v;
      if (s > 0.0 && s < 1.0) return u * std::sqrt(-2.0 * std::log(s) / s);
    }
  }
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }
  /// Two independent standard normal variates from one polar-method draw (both of its variates):
  /// half the logarithms of two Normal() calls, for callers that always need a pair.
  void NormalPair(double* a, double* b) {
    for (;;) {
      const double u = 2.0 * Uniform01() - 1.0;
      const double v = 2.0 * Uniform01() - 1.0;
      const double s = u * u + v * v;
      if (s > 0.0 && s < 1.0) {
        const double f = std::sqrt(-2.0 * std::log(s) / s);
        *a = u * f;
        *b = v * f;
        return;
      }
    }
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace m3p
