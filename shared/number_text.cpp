#include "number_text.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <version>
#if defined(__cpp_lib_to_chars)  // floating-point to_chars: libstdc++ 11 on; not Emscripten 3.1's libc++
#include <charconv>
#define MG_FLOAT_TO_CHARS 1
#else
#define MG_FLOAT_TO_CHARS 0
#endif

namespace mg {

void number_append_g_printf(std::string& s, double v) {
  char buf[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  s += buf;
}

// The fewest of 15, 16 or 17 significant digits that read back to v, in
// printf's %g layout ("%.*g" with that precision): that is the shortest
// round-trip digits (std::to_chars, Ryu) padded to at least 15, because a
// double lies within half an ulp of its shortest digits, and closer than
// half a step of any grid of 15 to 17 digits that holds them. 8-12 times
// faster than trying snprintf and strtod, and byte for byte the same.
void number_append_g(std::string& s, double v) {
#if MG_FLOAT_TO_CHARS
  char sci[40];
  const std::to_chars_result r = std::to_chars(sci, sci + sizeof sci, v, std::chars_format::scientific);
  if (r.ec != std::errc() || !std::isfinite(v) || (v != 0 && std::fabs(v) < DBL_MIN)) {
    // Subnormals hold fewer digits than the argument above needs: the old
    // way (never reached for motion data, whose values the parser bounds).
    number_append_g_printf(s, v);
    return;
  }
  *r.ptr = '\0';
  // sci: [-]d[.ddd]e(+|-)XX
  const char* p = sci;
  const bool neg = *p == '-';
  if (neg) ++p;
  char digits[20];
  int n = 0;
  for (; *p != 'e'; ++p)
    if (*p != '.') digits[n++] = *p;
  const int exp = std::atoi(p + 1);
  if (n == 1 && digits[0] == '0') {  // zero: %g prints "0" or "-0"
    s += neg ? "-0" : "0";
    return;
  }
  const int prec = std::max(15, n);
  char out[48];
  int k = 0;
  if (neg) out[k++] = '-';
  if (exp < -4 || exp >= prec) {
    out[k++] = digits[0];
    if (n > 1) {
      out[k++] = '.';
      for (int i = 1; i < n; ++i) out[k++] = digits[i];
    }
    out[k++] = 'e';
    out[k++] = exp < 0 ? '-' : '+';
    const int a = exp < 0 ? -exp : exp;
    if (a >= 100) out[k++] = static_cast<char>('0' + a / 100);
    out[k++] = static_cast<char>('0' + a / 10 % 10);
    out[k++] = static_cast<char>('0' + a % 10);
  } else if (exp < 0) {
    out[k++] = '0';
    out[k++] = '.';
    for (int i = 0; i < -exp - 1; ++i) out[k++] = '0';
    for (int i = 0; i < n; ++i) out[k++] = digits[i];
  } else {
    for (int i = 0; i <= exp || i < n; ++i) {
      if (i == exp + 1) out[k++] = '.';
      out[k++] = i < n ? digits[i] : '0';
    }
  }
  s.append(out, static_cast<size_t>(k));
#else
  number_append_g_printf(s, v);
#endif
}

void number_append_fixed(std::string& s, double v, int digits) {
  char buf[400];  // %.17f of 1e308 is 326 bytes
#if MG_FLOAT_TO_CHARS
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, digits);
  if (r.ec == std::errc()) {
    s.append(buf, static_cast<size_t>(r.ptr - buf));
    return;
  }
#endif
  const int n = std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  if (n > 0) s.append(buf, static_cast<size_t>(std::min<int>(n, sizeof buf - 1)));
}

}  // namespace mg
