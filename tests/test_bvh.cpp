#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "bvh.h"
#include "number_text.h"
#include "test_util.h"

namespace {
const char* kAll[] = {"bandai_walk_happy.bvh", "bandai_cycle_normal.bvh", "cmu_mb_07_01.bvh", "cmu_3dsmax_131_01.bvh",
                      "cmu142_02.bvh", "xia_angry_01.bvh", "aalto_k_walk_sad.bvh", "style100_neutral_fw.bvh"};

const char* kTiny =
    "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Leg\n  {\n    OFFSET 0 -10 0\n    CHANNELS 3 Xrotation Yrotation Zrotation\n"
    "    End Site\n    {\n      OFFSET 0 -10 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n"
    "1 90 2 0 0 0 0 0 0\n1.5 90 2.5 10 20 30 45 0 0\n";

std::string replace(std::string s, const std::string& a, const std::string& b) {
  size_t p = s.find(a);
  REQUIRE(p != std::string::npos);
  return s.replace(p, a.size(), b);
}
}  // namespace

TEST_CASE("bvh: every skeleton we ship a sample of parses", "[bvh]") {
  for (const char* name : kAll) {
    INFO(name);
    std::string text = read_src(std::string("tests/data/") + name);
    mg::Bvh b;
    mg::Status st = mg::bvh_parse(text, &b);
    REQUIRE(st.ok());
    CHECK(b.num_frames == 24);
    CHECK(b.motion.size() == static_cast<size_t>(b.num_frames) * b.num_channels);
    CHECK(b.joints.size() >= 19);
    CHECK(b.frame_time > 0);
  }
}

TEST_CASE("bvh: parse -> write -> parse is lossless", "[bvh]") {
  for (const char* name : kAll) {
    INFO(name);
    mg::Bvh a, b;
    REQUIRE(mg::bvh_parse(read_src(std::string("tests/data/") + name), &a).ok());
    std::string w = mg::bvh_write(a);
    REQUIRE(mg::bvh_parse(w, &b).ok());
    REQUIRE(a.joints.size() == b.joints.size());
    for (size_t j = 0; j < a.joints.size(); ++j) {
      CHECK(a.joints[j].name == b.joints[j].name);
      CHECK(a.joints[j].parent == b.joints[j].parent);
      CHECK(a.joints[j].channels == b.joints[j].channels);
      CHECK(a.joints[j].offset.x == b.joints[j].offset.x);
      CHECK(a.joints[j].offset.y == b.joints[j].offset.y);
      CHECK(a.joints[j].has_end_site == b.joints[j].has_end_site);
      CHECK(a.joints[j].end_site.z == b.joints[j].end_site.z);
    }
    CHECK(a.frame_time == b.frame_time);
    CHECK(a.motion == b.motion);  // exact doubles
    CHECK(mg::bvh_write(b) == w);
  }
}

TEST_CASE("bvh: CRLF, tabs and glued braces read the same as LF", "[bvh]") {
  mg::Bvh a, b, c;
  REQUIRE(mg::bvh_parse(kTiny, &a).ok());
  std::string crlf;
  for (char ch : std::string(kTiny)) {
    if (ch == '\n') crlf += '\r';
    crlf += ch == ' ' ? '\t' : ch;
  }
  REQUIRE(mg::bvh_parse(crlf, &b).ok());
  CHECK(a.motion == b.motion);
  std::string glued = replace(kTiny, "ROOT Hips\n{", "ROOT Hips{");
  REQUIRE(mg::bvh_parse(glued, &c).ok());
  CHECK(c.joints[0].name == "Hips");
}

TEST_CASE("bvh: rotation order follows the channel order", "[bvh]") {
  mg::Bvh b;
  REQUIRE(mg::bvh_parse(kTiny, &b).ok());
  // Frame 1, Hips: Z 10, X 20, Y 30 in that order: q = Rz * Rx * Ry.
  mg::Quat q = mg::bvh_joint_rotation(b, 1, 0);
  auto deg = [](double d) { return d * mg::kPi / 180; };
  mg::Quat ref = mg::quat_axis_angle({0, 0, 1}, deg(10)) * mg::quat_axis_angle({1, 0, 0}, deg(20)) * mg::quat_axis_angle({0, 1, 0}, deg(30));
  CHECK(q.w == Approx(ref.w));
  CHECK(q.x == Approx(ref.x));
  CHECK(q.y == Approx(ref.y));
  CHECK(q.z == Approx(ref.z));
  // FK: the leg hangs 10 below the hips, rotated by the hips' rotation then its own.
  std::vector<mg::Vec3> p;
  mg::bvh_forward_kinematics(b, &p);
  CHECK(p[0].y == Approx(90));
  CHECK(p[1].y == Approx(80));   // frame 0: no rotation
  mg::Vec3 leg = p[3] - p[2];    // frame 1
  CHECK(mg::norm(leg) == Approx(10));
  mg::Vec3 ex = mg::rotate(ref, {0, -10, 0});
  CHECK(leg.x == Approx(ex.x).margin(1e-9));
  CHECK(leg.z == Approx(ex.z).margin(1e-9));
}

TEST_CASE("bvh: bad input gives a message naming the problem", "[bvh][bad]") {
  mg::Bvh b;
  auto err = [&](const std::string& text) {
    mg::Status st = mg::bvh_parse(text, &b);
    REQUIRE_FALSE(st.ok());
    return st.message();
  };
  CHECK_THAT(err(""), Catch::Contains("expected 'HIERARCHY'"));
  CHECK_THAT(err("\x7f\x45LF garbage \x01\x02"), Catch::Contains("line 1"));
  CHECK_THAT(err(replace(kTiny, "CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation")), Catch::Contains("not a channel name"));
  CHECK_THAT(err(replace(kTiny, "CHANNELS 3", "CHANNELS 7")), Catch::Contains("at most 6"));
  CHECK_THAT(err(replace(kTiny, "Frames: 2", "Frames: 1000000000")), Catch::Contains("1000000000 frames"));
  CHECK_THAT(err(replace(kTiny, "Frames: 2", "Frames: 2000")), Catch::Contains("bytes of data follow"));
  CHECK_THAT(err(replace(kTiny, "Frames: 2", "Frames: 3")), Catch::Contains("declares 3 frames"));
  CHECK_THAT(err(replace(kTiny, "Frames: 2", "Frames: 1")), Catch::Contains("continues after"));
  CHECK_THAT(err(replace(kTiny, "1.5 90 2.5", "1.5 nan 2.5")), Catch::Contains("only finite"));
  CHECK_THAT(err(replace(kTiny, "1.5 90 2.5", "1.5 inf 2.5")), Catch::Contains("only finite"));
  CHECK_THAT(err(replace(kTiny, "45 0 0\n", "45 0\n")), Catch::Contains("frame 2 has 8 values"));
  CHECK_THAT(err(replace(kTiny, "45 0 0\n", "45 0 0 0\n")), Catch::Contains("more than the 9"));
  CHECK_THAT(err(replace(kTiny, "OFFSET 0 -10 0\n    CHANNELS", "OFFSET 0 x 0\n    CHANNELS")), Catch::Contains("line 8"));
  CHECK_THAT(err(replace(kTiny, "Frame Time: 0.0333333", "Frame Time: 0")), Catch::Contains("frame time"));
  CHECK_THAT(err(replace(kTiny, "1 90 2 0", "1 90 2 0q")), Catch::Contains("line 19"));
}

TEST_CASE("bvh: every truncation of a real file fails cleanly or parses", "[bvh][bad]") {
  std::string text = read_src("tests/data/cmu_mb_07_01.bvh");
  int errors = 0;
  for (size_t n = 0; n < text.size(); n += 97) {
    mg::Bvh b;
    mg::Status st = mg::bvh_parse(std::string_view(text).substr(0, n), &b);
    if (!st.ok()) {
      ++errors;
      CHECK_FALSE(st.message().empty());
    }
  }
  CHECK(errors > 0);
}

TEST_CASE("bvh: hostile hierarchy sizes are refused", "[bvh][bad]") {
  std::string deep = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
  for (int i = 0; i < 300; ++i) deep += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 0 0\n";
  mg::Bvh b;
  mg::Status st = mg::bvh_parse(deep, &b);
  REQUIRE_FALSE(st.ok());
  CHECK_THAT(st.message(), Catch::Contains("deeper than"));
}

// Issue 14 (1, 6, 12, 14): a frame count whose product with the channels
// wraps int64, frame times no capture has, coordinates of absurd size, and
// input echoed into messages without bound.
TEST_CASE("bvh: hostile sizes, frame times, coordinates and names give short errors", "[bvh][bad][hostile]") {
  mg::Bvh b;
  auto err = [&](const std::string& text) {
    mg::Status st = mg::bvh_parse(text, &b);
    REQUIRE_FALSE(st.ok());
    CHECK(st.message().size() < 400);
    return st.message();
  };
  // 1e17 frames x 9 channels does not wrap into a small or negative size.
  for (const char* frames : {"100000000000000000", "999999999999999999"})
    CHECK_THAT(err(replace(kTiny, "Frames: 2", std::string("Frames: ") + frames)), Catch::Contains("frames") && Catch::Contains("limit"));
  CHECK_THAT(err(replace(kTiny, "Frames: 2", "Frames: 20496382304121724020")), Catch::Contains("expected the frame count"));
  // A real clip's hierarchy with such a header (what the hostile run used).
  std::string real = read_src("tests/data/cmu_mb_07_01.bvh");
  size_t p = real.find("Frames:");
  REQUIRE(p != std::string::npos);
  size_t e = real.find('\n', p);
  CHECK_THAT(err(real.substr(0, p) + "Frames: 100000000000000000" + real.substr(e)), Catch::Contains("limit"));
  for (const char* ft : {"10", "1.5", "0.00001", "1e-300"})
    CHECK_THAT(err(replace(kTiny, "Frame Time: 0.0333333", std::string("Frame Time: ") + ft)), Catch::Contains("not a capture's frame time"));
  for (const char* v : {"1e300", "1e38", "-2e7"}) {
    CHECK_THAT(err(replace(kTiny, "1.5 90 2.5", std::string("1.5 ") + v + " 2.5")), Catch::Contains("no capture has values"));
    CHECK_THAT(err(replace(kTiny, "OFFSET 0 -10 0\n    CHANNELS", std::string("OFFSET 0 ") + v + " 0\n    CHANNELS")), Catch::Contains("no capture"));
  }
  CHECK(mg::bvh_parse(replace(kTiny, "1.5 90 2.5", "1.5 9999999 2.5"), &b).ok());  // large but possible stays accepted
  // A 5 MB joint name is cut in the message (and refused: no skeleton has one).
  const std::string name(5 << 20, 'n');
  CHECK_THAT(err(replace(kTiny, "JOINT Leg", "JOINT " + name)), Catch::Contains("longer than 256 bytes"));
  CHECK_THAT(err(replace(kTiny, "CHANNELS 3 Xrotation", "CHANNELS 3 " + name)), Catch::Contains("..."));
}

TEST_CASE("bvh: the start check refuses what is plainly not a BVH file", "[bvh][bad][hostile]") {
  CHECK(mg::bvh_check_start(kTiny).ok());
  CHECK(mg::bvh_check_start("\xEF\xBB\xBF  \r\nHIERARCHY\nROOT").ok());
  CHECK(mg::bvh_check_start("  HIER").ok());  // the first bytes of a file cut inside the word
  CHECK(mg::bvh_check_start("").ok());
  CHECK_THAT(mg::bvh_check_start(std::string(65536, '\0')).message(), Catch::Contains("not a BVH file"));
  CHECK_THAT(mg::bvh_check_start("{\"json\": 1}").message(), Catch::Contains("not a BVH file"));
}

// The fast number writer against the definition it replaces: "%.*g" with
// the first of 15, 16, 17 digits that reads back (issue 16, item 2).
TEST_CASE("number text: BVH numbers are written byte for byte as the shortest %g of 15 to 17 digits", "[bvh]") {
  auto reference = [](double v) {
    std::string s;
    mg::number_append_g_printf(s, v);
    return s;
  };
  std::vector<double> vals = {0.0, -0.0, 1, -1, 0.1, 0.2, 0.3, 1.0 / 3, 2.0 / 3, 1e-4, 9.9999e-5, 1e-5, 123456789012345.0, 1e15, 1e16,
                              1e17, 1e21, 1e22, 1e100, 1e-100, 1e300, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
                              0.0333333, 33.3333333333333, 90, -180, 359.999999, 1e7, 123.456, 0.000123456, 4.35e-5};
  uint64_t x = 0x9E3779B97F4A7C15ull;
  for (int i = 0; i < 200000; ++i) {
    x ^= x << 13; x ^= x >> 7; x ^= x << 17;
    double d;
    std::memcpy(&d, &x, 8);
    if (std::isfinite(d)) vals.push_back(d);                             // any bit pattern
    vals.push_back(static_cast<double>(static_cast<int64_t>(x % 2000001) - 1000000) / 10000);  // file-like: 4 decimals
    vals.push_back(std::ldexp(static_cast<double>(x >> 11), -53) * std::pow(10.0, static_cast<int>(x % 40) - 20));
    vals.push_back(static_cast<float>(vals.back()));                  // float-valued doubles (the wasm path)
  }
  size_t bad = 0;
  for (double v : vals) {
    std::string s;
    mg::number_append_g(s, v);
    if (s != reference(v) && ++bad <= 5) FAIL_CHECK(v << ": " << s << " vs " << reference(v));
  }
  CHECK(bad == 0);
}
