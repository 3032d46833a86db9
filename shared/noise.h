// noise.h: deterministic standard-normal noise from a seed, identical
// natively and in wasm (splitmix64 and Box-Muller in doubles; no library
// distribution, whose output differs between standard libraries). The first
// n values of a seed are the same whatever n is asked for.
#pragma once

#include <cmath>
#include <cstdint>

#include "math3.h"

namespace mg {

inline void normal_noise(uint32_t seed, int n, float* z) {
  uint64_t x = 0x9E3779B97F4A7C15ull * (seed + 1);
  auto next = [&]() {  // splitmix64
    uint64_t r = (x += 0x9E3779B97F4A7C15ull);
    r = (r ^ (r >> 30)) * 0xBF58476D1CE4E5B9ull;
    r = (r ^ (r >> 27)) * 0x94D049BB133111EBull;
    return r ^ (r >> 31);
  };
  for (int i = 0; i < n; i += 2) {
    double u1 = ((next() >> 11) + 1.0) / 9007199254740993.0, u2 = (next() >> 11) / 9007199254740992.0;
    double r = std::sqrt(-2 * std::log(u1));
    z[i] = static_cast<float>(r * std::cos(2 * kPi * u2));
    if (i + 1 < n) z[i + 1] = static_cast<float>(r * std::sin(2 * kPi * u2));
  }
}

// The standard normal quantile of u in (0, 1) (bisection on erfc: to 1e-12).
inline double normal_quantile(double u) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 70; ++i) {
    const double mid = (lo + hi) / 2;
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < u ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

// Two standard normals for a seed that consecutive seeds spread evenly:
// the seed's point of the R2 sequence (Roberts 2018, "The unreasonable
// effectiveness of quasirandom sequences": frac(0.5 + seed alpha_k),
// alpha = 1 / rho, 1 / rho^2 for the plastic number rho) through the normal
// quantile. Any run of n seeds covers the distribution's quantiles about
// as evenly as n stratified draws.
inline void even_noise(uint32_t seed, double out[2]) {
  const double a[2] = {0.7548776662466927, 0.5698402909980532};
  for (int k = 0; k < 2; ++k) {
    const double x = 0.5 + seed * a[k];
    out[k] = normal_quantile(x - std::floor(x));
  }
}

}  // namespace mg
