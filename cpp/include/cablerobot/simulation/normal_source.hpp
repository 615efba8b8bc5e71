// Standard normal numbers of a run's measurement noise (the rigid simulator's and the elastic
// plant's), reproducible from a seed on every standard library.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace cablerobot {

// Standard normal numbers from the run's own std::mt19937_64 (whose output the standard
// fixes), by Box-Muller on 53-bit uniforms: std::normal_distribution's algorithm differs
// between standard libraries, so this keeps a seed's noise the same everywhere.
class NormalSource {
 public:
  explicit NormalSource(std::uint64_t seed) : engine_(seed) {}
  double next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    constexpr double kTwoPi = 6.283185307179586;
    const double u1 = uniform(), u2 = uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = radius * std::sin(kTwoPi * u2);
    has_spare_ = true;
    return radius * std::cos(kTwoPi * u2);
  }

 private:
  // In (0, 1): (k + 1/2) 2^-53 for the top 53 bits k.
  double uniform() { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace cablerobot
