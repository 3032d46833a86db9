#include "status.h"

#include <cstdio>
#include <vector>

namespace mg {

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
