// A portable random source for the noise model: mt19937_64 with its own uniform and normal draws.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "pipeline/core/rotation.h"

namespace ego4o::imu {

// splitmix64 of (seed, stream): independent seeds for the sub-streams of one clip, so turning one
// noise source off does not change the others' realisations.
constexpr uint64_t mix_seed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// std::mt19937_64 is fully specified by the standard, but std::uniform_real_distribution and
// std::normal_distribution are not; drawing from the raw 64-bit words keeps a seed's noise the same
// on every standard library (bit for bit, up to libm's log/cos/sqrt).
class Rng {
 public:
  explicit Rng(uint64_t seed) : gen_(seed) {}

  double uniform() { return static_cast<double>(gen_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

  double normal() {  // Box-Muller, standard normal
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * M_PI * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  core::Vec3 normal3() {
    const double x = normal(), y = normal(), z = normal();
    return core::Vec3(x, y, z);
  }
  core::Vec3 unit_vector() {
    for (;;) {
      const core::Vec3 v = normal3();
      const double n = v.norm();
      if (n > 1e-9) return v / n;
    }
  }

 private:
  std::mt19937_64 gen_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace ego4o::imu
