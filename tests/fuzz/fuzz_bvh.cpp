// libFuzzer target: the BVH parser, then write -> parse of whatever parsed.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mg::Bvh b;
  mg::BvhLimits lim;
  lim.max_values = 1 << 22;
  mg::Status st = mg::bvh_parse(std::string_view(reinterpret_cast<const char*>(data), size), &b, lim);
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
