#include "status.h"

#include <cstdio>
#include <vector>

namespace mg {
namespace {

// Length of the valid UTF-8 sequence starting at s[i] (1 to 4), or 0 when the
// bytes there are not one (a lone lead or continuation byte, overlong, past U+10FFFF).
size_t utf8_length(std::string_view s, size_t i) {
  const unsigned char c = static_cast<unsigned char>(s[i]);
  if (c < 0x80) return 1;
  size_t n = c >= 0xF0 && c <= 0xF4 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 && c < 0xE0 ? 2 : 0;
  if (n == 0 || (n == 3 && c >= 0xF0) || i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k)
    if ((static_cast<unsigned char>(s[i + k]) & 0xC0) != 0x80) return 0;
  const unsigned char c1 = static_cast<unsigned char>(s[i + 1]);
  if ((c == 0xE0 && c1 < 0xA0) || (c == 0xED && c1 >= 0xA0) || (c == 0xF0 && c1 < 0x90) || (c == 0xF4 && c1 >= 0x90)) return 0;
  return n;
}

}  // namespace

Status Status::error(std::string message) {
  if (message.size() > kMaxMessage) {
    size_t cut = kMaxMessage;
    while (cut > 0 && (static_cast<unsigned char>(message[cut]) & 0xC0) == 0x80) --cut;
    message.resize(cut);
    message += "...";
  }
  Status s;
  s.failed_ = true;
  s.message_ = std::move(message);
  return s;
}

std::string quote(std::string_view in, size_t max_bytes) {
  std::string s = "'";
  size_t i = 0;
  while (i < in.size()) {
    size_t n = utf8_length(in, i);
    if (s.size() - 1 + (n ? n : 1) > max_bytes) break;
    const unsigned char c = static_cast<unsigned char>(in[i]);
    if (n == 0 || c < 32 || c == 127) s += '?';
    else s.append(in.data() + i, n);
    i += n ? n : 1;
  }
  if (i < in.size()) s += "...";
  return s + "'";
}

Status errorf(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  va_list ap2;
  va_copy(ap2, ap);
  int n = std::vsnprintf(nullptr, 0, fmt, ap);
  va_end(ap);
  std::string msg;
  if (n > 0) {
    std::vector<char> buf(static_cast<size_t>(n) + 1);
    std::vsnprintf(buf.data(), buf.size(), fmt, ap2);
    msg.assign(buf.data(), static_cast<size_t>(n));
  }
  va_end(ap2);
  return Status::error(std::move(msg));
}

}  // namespace mg
