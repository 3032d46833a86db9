// checked.h: overflow-safe size arithmetic for every parser of the core.
//
//   int64_t n;
//   if (!mg::checked_mul(frames, channels, &n) || n > limit) return errorf(...);
//
// Sizes read from files (frame counts, tensor shapes, offsets) are multiplied
// and added only through these, so a hostile header cannot wrap a product
// into a small or negative number that passes a later size check.
#pragma once

#include <cstdint>

namespace mg {

// a * b into *out; false (and *out unspecified) when it overflows T.
template <class T>
bool checked_mul(T a, T b, T* out) {
  return !__builtin_mul_overflow(a, b, out);
}

// a + b into *out; false when it overflows T.
template <class T>
bool checked_add(T a, T b, T* out) {
  return !__builtin_add_overflow(a, b, out);
}

// The product of n factors; false on overflow or a negative factor.
template <class T>
bool checked_product(const T* f, size_t n, T* out) {
  T p = 1;
  for (size_t i = 0; i < n; ++i)
    if (f[i] < 0 || !checked_mul(p, f[i], &p)) return false;
  *out = p;
  return true;
}

}  // namespace mg
