// number_text.h: numbers as text, fast, byte for byte as printf writes them.
//
//   std::string s;
//   mg::number_append_g(s, 0.1);          // "0.1": the fewest of 15-17 digits that read back
//   mg::number_append_fixed(s, 1.23456, 4); // "1.2346", as "%.4f"
//
// Both go through std::to_chars where the standard library has it for
// floating point (libstdc++ 11 on); elsewhere (Emscripten 3.1's libc++)
// through snprintf, with the same output.
#pragma once

#include <string>

namespace mg {

// "%.*g" with the first of 15, 16, 17 digits that strtod reads back as v.
void number_append_g(std::string& s, double v);
// The same by its definition (snprintf at 15, 16, 17 digits and strtod back):
// the reference of the tests and of `mg bench`, 8 to 12 times slower.
void number_append_g_printf(std::string& s, double v);
// "%.*f" with digits decimals (0 to 17).
void number_append_fixed(std::string& s, double v, int digits);

}  // namespace mg
