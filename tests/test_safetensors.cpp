#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "safetensors.h"

namespace {
std::string sample() {
  mg::StWriter w;
  float a[6] = {1, 2, 3, 4, 5, 6};
  float b[3] = {0.5f, -1.25f, 65504.f};
  int64_t c[2] = {7, -9};
  w.add_f32("a", {2, 3}, a);
  w.add_f16("b", {3}, b);
  w.add_i64("c", {2}, c);
  w.metadata["format"] = "test";
  return w.serialize();
}
const uint8_t* u8(const std::string& s) { return reinterpret_cast<const uint8_t*>(s.data()); }
}  // namespace

TEST_CASE("safetensors: write and read back", "[safetensors]") {
  std::string s = sample();
  mg::StFile f;
  REQUIRE(mg::safetensors_parse(u8(s), s.size(), &f).ok());
  CHECK(f.metadata.at("format") == "test");
  REQUIRE(f.find("a"));
  std::vector<float> v;
  REQUIRE(mg::safetensors_to_f32(f, *f.find("a"), &v).ok());
  CHECK(v == std::vector<float>{1, 2, 3, 4, 5, 6});
  REQUIRE(mg::safetensors_to_f32(f, *f.find("b"), &v).ok());
  CHECK(v == std::vector<float>{0.5f, -1.25f, 65504.f});
  std::vector<int64_t> i;
  REQUIRE(mg::safetensors_to_i64(f, *f.find("c"), &i).ok());
  CHECK(i == std::vector<int64_t>{7, -9});
}

TEST_CASE("safetensors: f16 conversion rounds to nearest even", "[safetensors]") {
  for (float x : {0.f, -0.f, 1.f, 0.1f, 3.14159f, 65504.f, 6.1e-5f, 5.96e-8f, -2.5e-6f}) {
    float y = mg::f16_to_f32(mg::f32_to_f16(x));
    CHECK(std::fabs(y - x) <= std::fabs(x) * 0.0005f + 6e-8f);
  }
  CHECK(std::isinf(mg::f16_to_f32(mg::f32_to_f16(1e6f))));
  for (uint32_t h = 0; h < 0x7c00; ++h) CHECK(mg::f32_to_f16(mg::f16_to_f32(static_cast<uint16_t>(h))) == h);
}

TEST_CASE("safetensors: every truncation and many byte flips fail cleanly", "[safetensors][bad]") {
  std::string s = sample();
  for (size_t n = 0; n < s.size(); ++n) {
    mg::StFile f;
    mg::Status st = mg::safetensors_parse(u8(s), n, &f);
    CHECK_FALSE(st.ok());
    CHECK_FALSE(st.message().empty());
  }
  for (size_t i = 0; i < s.size(); ++i) {
    for (uint8_t flip : {0x01, 0x80, 0xff}) {
      std::string t = s;
      t[i] = static_cast<char>(t[i] ^ flip);
      mg::StFile f;
      mg::Status st = mg::safetensors_parse(u8(t), t.size(), &f);
      if (st.ok()) {  // a flip inside tensor data or a harmless header byte: every tensor must still be in bounds
        for (const mg::StTensor& x : f.tensors) CHECK(x.end <= f.data_size);
      }
    }
  }
}

TEST_CASE("safetensors: hostile headers", "[safetensors][bad]") {
  auto parse = [](const std::string& header, size_t data = 0) {
    std::string s(8, '\0');
    uint64_t n = header.size();
    std::memcpy(&s[0], &n, 8);
    s += header;
    s += std::string(data, '\0');
    mg::StFile f;
    return mg::safetensors_parse(u8(s), s.size(), &f).message();
  };
  CHECK_THAT(parse("{]"), Catch::Contains("not valid JSON"));
  CHECK_THAT(parse("[]"), Catch::Contains("not a JSON object"));
  CHECK_THAT(parse(R"({"a":{"dtype":"F64","shape":[1],"data_offsets":[0,8]}})", 8), Catch::Contains("not supported"));
  CHECK_THAT(parse(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", 4), Catch::Contains("do not hold"));
  CHECK_THAT(parse(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", 2), Catch::Contains("outside"));
  CHECK_THAT(parse(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 4), Catch::Contains("non-negative"));
  CHECK_THAT(parse(R"({"a":{"dtype":"F32","shape":[1099511627776,1099511627776],"data_offsets":[0,4]}})", 4), Catch::Contains("absurdly"));
  CHECK_THAT(parse(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"b":{"dtype":"F32","shape":[1],"data_offsets":[2,6]}})", 8),
             Catch::Contains("overlap"));
  CHECK_THAT(parse(R"({"__metadata__":{"x":1}})"), Catch::Contains("not a string"));
  std::string huge(8, '\xff');
  mg::StFile f;
  CHECK_THAT(mg::safetensors_parse(u8(huge), huge.size(), &f).message(), Catch::Contains("larger than the limit"));
}
