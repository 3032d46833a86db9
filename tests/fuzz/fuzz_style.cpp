// libFuzzer target: the style text (mixes, arithmetic, layer mixes) against
// the tiny model; whatever parses must format to text that parses the same.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "style.h"

namespace {
const mg::Model& tiny() {
  static std::string bytes;
  static mg::Model m;
  static bool loaded = [] {
    std::ifstream f(MG_SOURCE_DIR "/models/tiny.safetensors", std::ios::binary);
    std::ostringstream o;
    o << f.rdbuf();
    bytes = o.str();
    return mg::model_load(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &m).ok();
  }();
  if (!loaded) std::abort();
  return m;
}
bool near(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::fabs(a[i] - b[i]) > 1e-3f * std::max(1.f, std::fabs(a[i]))) return false;
  return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const mg::Model& m = tiny();
  mg::StyleSpec s;
  mg::Status st = mg::style_spec_parse(m, std::string(reinterpret_cast<const char*>(data), size), &s);
  if (!st.ok()) {
    if (st.message().empty()) std::abort();
    return 0;
  }
  mg::StyleSpec t;
  if (!mg::style_spec_parse(m, mg::style_spec_format(m, s), &t).ok()) std::abort();
  if (t.layered() != s.layered() || t.split != s.split || !near(t.coarse, s.coarse) || !near(t.fine, s.fine)) std::abort();
  return 0;
}
