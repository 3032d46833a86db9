// Tests of the shipped default model (models/default.safetensors, F16).
#include <catch2/catch.hpp>
#include <cmath>

#include "curve.h"
#include "generator.h"
#include "safetensors.h"
#include "style.h"
#include "test_util.h"
#include "walk.h"

namespace {
struct Shipped {
  std::string bytes;
  mg::Model model;
};
const Shipped& shipped() {
  static Shipped s;
  if (s.bytes.empty()) {
    s.bytes = read_src("models/default.safetensors");
    mg::Status st = mg::model_load(reinterpret_cast<const uint8_t*>(s.bytes.data()), s.bytes.size(), &s.model);
    INFO(st.message());
    REQUIRE(st.ok());
  }
  return s;
}
}  // namespace

TEST_CASE("shipped model: metadata says what it is and its licence", "[shipped]") {
  const mg::Model& m = shipped().model;
  CHECK(m.config.name == "default");
  CHECK(m.styles.size() == 16);
  CHECK(m.f16);
  CHECK(m.license.find("CC BY-NC 4.0") != std::string::npos);
  CHECK(shipped().bytes.size() <= 2u * 1024 * 1024);
}

// F16 weights against the trainer's F32 outputs: the documented tolerance is
// 1e-2 of the output range (F16 keeps 11 significant bits).
TEST_CASE("shipped model: both backends match the golden vectors within the F16 tolerance", "[shipped][golden]") {
  const mg::Model& m = shipped().model;
  std::string gb = read_src("models/default.golden.safetensors");
  mg::StFile g;
  REQUIRE(mg::safetensors_parse(reinterpret_cast<const uint8_t*>(gb.data()), gb.size(), &g).ok());
  auto get = [&](const std::string& n) {
    std::vector<float> v;
    REQUIRE(g.find(n));
    REQUIRE(mg::safetensors_to_f32(g, *g.find(n), &v).ok());
    return v;
  };
  for (mg::Backend b : {mg::Backend::Portable, mg::Backend::Xnnpack}) {
    if (!mg::backend_available(b)) continue;
    mg::Generator gen;
    REQUIRE(gen.init(m, 256, b).ok());
    for (const char* c : {"case0", "case1"}) {
      std::vector<float> f = get(std::string(c) + ".features"), w = get(std::string(c) + ".w"), ref = get(std::string(c) + ".output");
      REQUIRE(gen.forward(f.data(), static_cast<int>(f.size() / 3), w.data()).ok());
      double scale = 0, worst = 0;
      for (float r : ref) scale = std::max(scale, static_cast<double>(std::fabs(r)));
      for (size_t i = 0; i < ref.size(); ++i) worst = std::max(worst, std::fabs(gen.output()[i] - ref[i]) / scale);
      INFO(mg::backend_name(b) << " " << c << " max error / range " << worst);
      CHECK(worst <= 1e-2);
    }
  }
}

TEST_CASE("shipped model: a walk along a circle follows the circle", "[shipped]") {
  const mg::Model& m = shipped().model;
  mg::Walker walker;
  REQUIRE(walker.init(m).ok());
  const double r = 3.0;
  std::vector<double> xz;
  for (int i = 0; i <= 24; ++i) xz.insert(xz.end(), {r * std::sin(2 * mg::kPi * i / 24), r - r * std::cos(2 * mg::kPi * i / 24)});
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), xz.size() / 2, mg::CurveOptions(), &c).ok());
  for (const char* style : {"normal", "old", "happy", "proud"}) {
    std::vector<float> mix, w(m.config.style_dim);
    REQUIRE(mg::style_parse(m, style, &mix).ok());
    mg::style_w(walker.generator(), m, mix, 1, 1.0f, w.data());
    mg::Walk walk;
    REQUIRE(walker.generate(c, w.data(), mg::WalkOptions(), &walk).ok());
    double sum = 0;
    for (int f = 0; f < walk.frames; ++f) sum += std::fabs(std::hypot(walk.at(f, 0).x, walk.at(f, 0).z - r) - r);
    const double mean = sum / walk.frames;
    INFO(style << ": mean distance of the root to the circle " << mean << " m");
    CHECK(mean <= 0.05);
    double lo = 1e9, hi = -1e9;
    for (int f = 0; f < walk.frames; ++f) {
      lo = std::min(lo, walk.at(f, m.skeleton.find("Head")).y);
      hi = std::max(hi, walk.at(f, m.skeleton.find("Head")).y);
    }
    CHECK(lo > 1.0);  // upright all the way: no collapse, no explosion
    CHECK(hi < 2.0);
  }
}
