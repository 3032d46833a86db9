// libFuzzer target: the weight-file reader (container + contents).
#include <cstdint>
#include <cstdlib>

#include "model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mg::Model m;
  mg::Status st = mg::model_load(data, size, &m);
  if (!st.ok() && st.message().empty()) std::abort();
  return 0;
}
