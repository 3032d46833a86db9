// status.h: the one error type of the core.
//
//   mg::Status st = mg::bvh_parse(bytes, &bvh);
//   if (!st) std::fprintf(stderr, "%s\n", st.message().c_str());
//
// Every fallible function in the core returns a Status and writes its result
// through an out-parameter. No exceptions leave the core (the wasm build runs
// with exceptions disabled), and the message is a sentence a user can act on.
#pragma once

#include <cstdarg>
#include <string>

namespace mg {

class Status {
 public:
  Status() = default;  // ok
  static Status error(std::string message) {
    Status s;
    s.failed_ = true;
    s.message_ = std::move(message);
    return s;
  }
  bool ok() const { return !failed_; }
  explicit operator bool() const { return !failed_; }
  const std::string& message() const { return message_; }

 private:
  bool failed_ = false;
  std::string message_;
};

// printf-style error constructor: mg::errorf("line %d: expected '{'", line).
Status errorf(const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;

}  // namespace mg

#define MG_TRY(expr)                  \
  do {                                \
    ::mg::Status mg_try_st_ = (expr); \
    if (!mg_try_st_) return mg_try_st_; \
  } while (0)
