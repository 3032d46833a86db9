// libFuzzer target: the BVH parser, then write -> parse of whatever parsed.
#include <cstdint>
#include <algorithm>
#include <cstdlib>
#include <string_view>

#include "bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mg::Bvh b;
  mg::BvhLimits lim;
  lim.max_values = 1 << 22;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  mg::Status st = mg::bvh_parse(text, &b, lim);
  if (st.message().size() > mg::Status::kMaxMessage + 3) std::abort();
  // Readers refuse files by their first bytes: never one the parser accepts.
  if (st.ok() && !mg::bvh_check_start(text.substr(0, std::min<size_t>(size, 65536))).ok()) std::abort();
  if (st.ok()) {
    std::vector<mg::Vec3> p;
    mg::bvh_forward_kinematics(b, &p);
    mg::Bvh c;
    if (!mg::bvh_parse(mg::bvh_write(b), &c, lim).ok() || c.motion != b.motion) std::abort();
  } else if (st.message().empty()) {
    std::abort();
  }
  return 0;
}
