#include <catch2/catch.hpp>
#include <cmath>

#include "curve.h"

namespace {
double step_spread(const mg::CurveSamples& c, double* mean) {
  double lo = 1e9, hi = 0, sum = 0;
  for (int t = 0; t + 1 < c.num_frames(); ++t) {
    double d = mg::norm(c.position[t + 1] - c.position[t]);
    lo = std::min(lo, d);
    hi = std::max(hi, d);
    sum += d;
  }
  *mean = sum / (c.num_frames() - 1);
  return hi - lo;
}
}  // namespace

TEST_CASE("curve: a straight line is sampled every speed/fps metres", "[curve]") {
  std::vector<double> xz = {0, 0, 3, 0};
  mg::CurveOptions o;
  o.speed = 1.5;
  o.fps = 15;
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), 2, o, &c).ok());
  CHECK(c.length == Approx(3.0).epsilon(1e-6));
  CHECK(c.num_frames() == 31);
  CHECK(c.position[10].x == Approx(1.0));
  CHECK(c.position[10].z == Approx(0.0).margin(1e-12));
  CHECK(c.velocity[3].x == Approx(0.1));
  CHECK(c.velocity.back().x == Approx(0.1));
}

TEST_CASE("curve: the spline passes through the control points of a circle", "[curve]") {
  std::vector<double> xz;
  const int n = 16;
  for (int i = 0; i <= n; ++i) xz.insert(xz.end(), {2 * std::cos(2 * mg::kPi * i / n), 2 * std::sin(2 * mg::kPi * i / n)});
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), xz.size() / 2, mg::CurveOptions(), &c).ok());
  CHECK(c.length == Approx(2 * mg::kPi * 2).epsilon(0.01));
  double worst = 0;
  for (const mg::Vec3& p : c.position) worst = std::max(worst, std::fabs(std::hypot(p.x, p.z) - 2));
  CHECK(worst < 0.01);
  double mean = 0;
  CHECK(step_spread(c, &mean) < 0.005);
  CHECK(mean == Approx(1.3 / 15).epsilon(0.01));
}

TEST_CASE("curve: duplicates merge, degenerate paths are clear errors", "[curve][bad]") {
  mg::CurveSamples c;
  mg::CurveOptions o;
  std::vector<double> dup = {0, 0, 0, 0, 1, 0, 1, 0, 1, 0, 2, 0};
  REQUIRE(mg::curve_resample(dup.data(), 6, o, &c).ok());
  CHECK(c.length == Approx(2.0).epsilon(1e-6));
  std::vector<double> one = {1, 1};
  CHECK_THAT(mg::curve_resample(one.data(), 1, o, &c).message(), Catch::Contains("at least two distinct points"));
  std::vector<double> same = {1, 1, 1, 1, 1, 1};
  CHECK_THAT(mg::curve_resample(same.data(), 3, o, &c).message(), Catch::Contains("at least two distinct points"));
  CHECK_THAT(mg::curve_resample(nullptr, 0, o, &c).message(), Catch::Contains("at least two"));
  std::vector<double> nan = {0, 0, NAN, 1};
  CHECK_THAT(mg::curve_resample(nan.data(), 2, o, &c).message(), Catch::Contains("finite"));
  std::vector<double> far = {0, 0, 1e9, 0};
  CHECK_THAT(mg::curve_resample(far.data(), 2, o, &c).message(), Catch::Contains("from the origin"));
  std::vector<double> longp = {0, 0, 5000, 0};
  CHECK_THAT(mg::curve_resample(longp.data(), 2, o, &c).message(), Catch::Contains("limit"));
  o.speed = 0;
  CHECK_THAT(mg::curve_resample(dup.data(), 6, o, &c).message(), Catch::Contains("speed"));
}

TEST_CASE("curve: a short path still gives start and end", "[curve]") {
  std::vector<double> xz = {0, 0, 0.01, 0};
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), 2, mg::CurveOptions(), &c).ok());
  CHECK(c.num_frames() == 2);
  CHECK(c.position[1].x == Approx(0.01));
}

TEST_CASE("curve: a million points cost time bounded by the path, and more are refused", "[curve]") {
  const size_t n = 1000000;
  std::vector<double> xz(2 * n);
  for (size_t i = 0; i < n; ++i) {  // a dense spiral scribble, 2 mm apart
    double a = i * 0.0005;
    xz[2 * i] = (1 + a * 0.01) * std::cos(a);
    xz[2 * i + 1] = (1 + a * 0.01) * std::sin(a);
  }
  mg::CurveOptions o;
  o.max_frames = 1 << 20;
  mg::CurveSamples c;
  mg::Status st = mg::curve_resample(xz.data(), n, o, &c);
  INFO(st.message());
  REQUIRE(st.ok());
  CHECK(c.num_frames() > 1000);
  std::vector<double> more(2 * (n + 1), 0.0);
  CHECK_THAT(mg::curve_resample(more.data(), n + 1, o, &c).message(), Catch::Contains("at most"));
}

TEST_CASE("curve: smoothing removes the per-step sway; twicing keeps a turn's radius", "[curve]") {
  // A walk round a 3 m circle at 1.3 m/s (15 fps) with the hips swaying 3 cm
  // sideways once per stride (1 Hz).
  const int T = 300;
  const double r = 3, v = 1.3, fps = 15;
  std::vector<mg::Vec3> p(T), clean(T);
  for (int t = 0; t < T; ++t) {
    const double a = v * t / fps / r, sway = 0.03 * std::sin(2 * mg::kPi * t / fps);
    clean[t] = {r * std::sin(a), 0, r - r * std::cos(a)};
    p[t] = {(r + sway) * std::sin(a), 0, r - (r + sway) * std::cos(a)};
  }
  for (bool twice : {false, true}) {
    std::vector<mg::Vec3> s;
    mg::path_smooth(p.data(), T, 9, &s, twice);
    double radius = 0, sway = 0;
    for (int t = 30; t < T - 30; ++t) {
      const double d = std::hypot(s[t].x, s[t].z - r);
      radius += (d - r) / (T - 60);
      sway = std::max(sway, std::fabs(d - std::hypot(s[t + 1].x, s[t + 1].z - r)));
    }
    INFO((twice ? "twicing" : "plain") << ": mean radius error " << radius << " m, frame-to-frame radius change " << sway << " m");
    CHECK(sway < 0.003);  // the sway is gone either way
    if (twice) CHECK(std::fabs(radius) < 0.01);
    else CHECK(radius < -0.05);  // a plain Gaussian moves the turn inwards
  }
  // A straight walk at a steady speed keeps its speed to the last frame.
  std::vector<mg::Vec3> line(60), s;
  for (int t = 0; t < 60; ++t) line[t] = {0, 0, 0.1 * t};
  mg::path_smooth(line.data(), 60, 9, &s);
  CHECK(s[59].z - s[58].z == Approx(0.1).margin(1e-9));
  CHECK(s[0].z == Approx(0).margin(1e-9));
}
