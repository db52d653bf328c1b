#pragma once
/// Deterministic random numbers for the twin: SplitMix64 (seeding, per-item streams) and
/// xoshiro256** (generation), Gaussian by Box-Muller, and a cheap approximate Gaussian for image
/// noise. Same seed, same numbers, on every platform (no std:: distributions, whose output is
/// implementation-defined).

#include <cmath>
#include <cstdint>

namespace lscan::sim {

/// SplitMix64 step: a good 64-bit mix of `x`.
inline std::uint64_t splitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// The seed of item `index` of stream `stream` under a master seed: independent streams per image.
inline std::uint64_t deriveSeed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  return splitMix64(splitMix64(splitMix64(seed) ^ stream) ^ index);
}

/// xoshiro256** (Blackman & Vigna 2018).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& s : s_) {
      seed = splitMix64(seed);
      s = seed;
    }
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Standard normal (Box-Muller).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  /// Approximately standard normal, cheap: the sum of four 16-bit uniforms (Irwin-Hall, exact
  /// mean 0 and variance 1, tails cut at +-3.46 sigma). For per-pixel image noise.
  float fastNormal() {
    const std::uint64_t r = next();
    const std::uint32_t sum = static_cast<std::uint32_t>(r & 0xFFFF) + ((r >> 16) & 0xFFFF) +
                              ((r >> 32) & 0xFFFF) + (r >> 48);
    // Each term uniform on {0..65535}: mean 32767.5, variance (65536^2 - 1) / 12.
    constexpr float kMean = 4.0f * 32767.5f;
    constexpr float kInvSigma = 1.0f / 37837.23f;  // sqrt(4 * (65536^2 - 1) / 12)
    return (static_cast<float>(sum) - kMean) * kInvSigma;
  }
  /// Two approximately standard normals from one draw, for per-pixel image noise: each the sum of
  /// four 8-bit uniforms (Irwin-Hall as fastNormal: exact mean 0 and variance 1, tails cut at
  /// +-3.46 sigma, in steps of 0.0068 sigma).
  void fastNormalPair(float& a, float& b) {
    const std::uint64_t r = next();
    // Four 16-bit lanes, each the sum of two bytes; then two lanes per normal.
    const std::uint64_t lanes = (r & 0x00FF00FF00FF00FFull) + ((r >> 8) & 0x00FF00FF00FF00FFull);
    const auto lane = [lanes](int k) {
      return static_cast<std::uint32_t>((lanes >> (16 * k)) & 0xFFFF);
    };
    // Each byte uniform on {0..255}: mean 127.5, variance (256^2 - 1) / 12.
    constexpr float kMean = 4.0f * 127.5f;
    constexpr float kInvSigma = 1.0f / 147.80054f;  // sqrt(4 * (256^2 - 1) / 12)
    a = (static_cast<float>(lane(0) + lane(1)) - kMean) * kInvSigma;
    b = (static_cast<float>(lane(2) + lane(3)) - kMean) * kInvSigma;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace lscan::sim
