// libFuzzer target: the safetensors container parser and tensor conversion.
#include <cstdint>
#include <cstdlib>

#include "safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mg::StFile f;
  mg::Status st = mg::safetensors_parse(data, size, &f);
  uint64_t total = 0;
  mg::Status span = mg::safetensors_span(data, size, &total);
  if (!st.ok()) {
    if (st.message().empty() || st.message().size() > mg::Status::kMaxMessage + 3) std::abort();
    return 0;
  }
  // What parses, a streaming reader reads whole: its span fits the bytes.
  if (!span.ok() || total > size) std::abort();
  for (const mg::StTensor& t : f.tensors) {
    if (t.end > f.data_size || t.numel() > (1 << 20)) continue;
    std::vector<float> v;
    mg::safetensors_to_f32(f, t, &v);
  }
  return 0;
}
