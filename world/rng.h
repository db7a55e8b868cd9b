// Rng: the random generator every planner, model and simulator is handed explicitly.
//
// xoshiro256++ (Blackman & Vigna 2019) seeded through splitmix64: 4 words of state, a few
// cycles per draw, good enough statistics for Monte Carlo planning, and identical streams on
// every platform (unlike std:: distributions, whose output is implementation-defined). The
// helpers below are therefore part of the reproducibility contract: the same seed gives the
// same draws, and so the same tree and the same action.
//
// Thread-safety: none. Each thread, planner or session owns its own Rng; use Fork() to derive
// independent streams (e.g. one per search thread) from one session seed.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace ferret::world {

class Rng {
 public:
  using result_type = std::uint64_t;

  explicit Rng(std::uint64_t seed = 0) { Seed(seed); }

  void Seed(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& word : s_) word = SplitMix64(x);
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

  // Uniform integer in [0, n). Precondition: n > 0. Lemire's multiply-shift with rejection,
  // so exactly uniform and without a division on the common path.
  std::uint32_t UniformInt(std::uint32_t n) {
    std::uint64_t m = static_cast<std::uint64_t>(Next32()) * n;
    auto low = static_cast<std::uint32_t>(m);
    if (low < n) {
      const std::uint32_t threshold = static_cast<std::uint32_t>(-n) % n;
      while (low < threshold) {
        m = static_cast<std::uint64_t>(Next32()) * n;
        low = static_cast<std::uint32_t>(m);
      }
    }
    return static_cast<std::uint32_t>(m >> 32);
  }

  // Uniform double in [0, 1) with 53 random bits.
  double Uniform01() { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }

  // True with probability p (p <= 0: never, p >= 1: always).
  bool Bernoulli(double p) { return Uniform01() < p; }

  // A standard normal draw (Box-Muller, two uniform draws per call).
  double Normal() {
    const double u1 = std::max(Uniform01(), 0x1.0p-60);
    const double u2 = Uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

  // The generator's whole state, to snapshot and restore it exactly.
  using StateWords = std::array<std::uint64_t, 4>;
  StateWords state() const { return {s_[0], s_[1], s_[2], s_[3]}; }
  void set_state(const StateWords& w) {
    for (std::size_t i = 0; i < 4; ++i) s_[i] = w[i];
  }

  // A generator whose stream is independent of this one's; advances this one by one draw.
  Rng Fork() { return Rng((*this)() ^ 0x9E3779B97F4A7C15ULL); }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t SplitMix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::uint32_t Next32() { return static_cast<std::uint32_t>((*this)() >> 32); }

  std::uint64_t s_[4];
};

}  // namespace ferret::world
