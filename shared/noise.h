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

}  // namespace mg
