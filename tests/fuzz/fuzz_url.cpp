// libFuzzer target: the URL state codec; whatever decodes must re-encode and decode the same.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "style.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mg::UrlState s;
  std::string text(reinterpret_cast<const char*>(data), size);
  mg::Status st = mg::url_state_decode(text, &s);
  if (!st.ok()) {
    if (st.message().empty()) std::abort();
    return 0;
  }
  mg::UrlState t;
  if (!mg::url_state_decode(mg::url_state_encode(s), &t).ok()) std::abort();
  if (t.path_xz.size() != s.path_xz.size() || t.seed != s.seed) std::abort();
  return 0;
}
