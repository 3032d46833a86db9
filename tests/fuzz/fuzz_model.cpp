// libFuzzer target: the weight-file reader (container + contents).
#include <cstdint>
#include <cstdlib>

#include "model_file.h"
#include "safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mg::Model m;
  mg::Status st = mg::model_load(data, size, &m);
  if (!st.ok() && (st.message().empty() || st.message().size() > mg::Status::kMaxMessage + 3)) std::abort();
  // A stream reader's view of the same bytes agrees with the parser: a file it
  // loads spans no more than its header says.
  uint64_t total = 0;
  if (st.ok() && (!mg::safetensors_span(data, size, &total).ok() || total > size)) std::abort();
  return 0;
}
