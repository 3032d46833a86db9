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
#include <string_view>

namespace mg {

class Status {
 public:
  Status() = default;  // ok
  // Messages are kept to kMaxMessage bytes (cut at a character boundary),
  // a last guard against echoing megabytes of input.
  static constexpr size_t kMaxMessage = 2000;
  static Status error(std::string message);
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

// A piece of untrusted input for a message: in single quotes, at most
// max_bytes of it, cut at a UTF-8 character boundary with "..." when longer;
// control characters and invalid UTF-8 bytes become '?'.
std::string quote(std::string_view input, size_t max_bytes = 60);

}  // namespace mg

#define MG_TRY(expr)                  \
  do {                                \
    ::mg::Status mg_try_st_ = (expr); \
    if (!mg_try_st_) return mg_try_st_; \
  } while (0)
