// Tests of the gait measures (shared/gait.h), the phase that drives a model,
// the smooth export at other rates and the cleanup's locks.
#include <catch2/catch.hpp>
#include <cmath>

#include "bvh.h"
#include "gait.h"
#include "style.h"
#include "test_util.h"
#include "walk.h"

namespace {

mg::Skeleton canonical() {
  mg::Skeleton s;
  REQUIRE(mg::skeleton_parse(read_src("data/skeletons/canonical.tsv"), &s).ok());
  for (int j = 1; j < s.size(); ++j) s.bone_length[j] = 0.2;
  return s;
}

// A stick walker on a straight line along +Z at `speed`, `period` frames per
// cycle: each toe stands for half a cycle, then swings two steps ahead
// (smoothstep forward, lifted 10 cm); `slide` (m/s) drags a standing toe.
std::vector<mg::Vec3> stick_walk(const mg::Skeleton& s, int frames, double fps, double speed, double period, double slide) {
  const int J = s.size();
  std::vector<mg::Vec3> p(static_cast<size_t>(frames) * J);
  const double step = speed * period / fps / 2;
  for (int f = 0; f < frames; ++f) {
    const double root = speed * f / fps;
    for (int j = 0; j < J; ++j) p[static_cast<size_t>(f) * J + j] = {0, 1.0, root};
    for (int side = 0; side < 2; ++side) {
      const std::string n = side ? "Right" : "Left";
      const double ph = f / period + 0.5 * side, u = ph - std::floor(ph), k = std::floor(ph);
      const double plant = 2 * step * k - side * step;  // left at 0, 2, 4 .. steps, right at -1, 1, 3 ..
      double toe_z = plant + slide * std::min(u, 0.5) * period / fps, toe_y = 0.01;
      if (u >= 0.5) {
        const double v = (u - 0.5) * 2, sm = v * v * (3 - 2 * v);
        toe_z = toe_z + (plant + 2 * step - toe_z) * sm;
        toe_y += 0.1 * std::sin(mg::kPi * v);
      }
      const double x = side ? -0.1 : 0.1;
      p[static_cast<size_t>(f) * J + s.find(n + "UpLeg")] = {x, 0.9, root};
      p[static_cast<size_t>(f) * J + s.find(n + "Leg")] = {x, 0.5, (root + toe_z) / 2 + 0.05};
      p[static_cast<size_t>(f) * J + s.find(n + "Foot")] = {x, toe_y + 0.08, toe_z - 0.12};
      p[static_cast<size_t>(f) * J + s.find(n + "Toe")] = {x, toe_y, toe_z};
    }
  }
  return p;
}

// The stick walker as a generated 15 fps walk.
mg::Walk stick_walk_15(const mg::Skeleton& s, int frames, double period, double slide) {
  mg::Walk w;
  w.fps = 15;
  w.frames = frames;
  w.joints = s.size();
  w.positions = stick_walk(s, frames, w.fps, 1.2, period, slide);
  return w;
}

}  // namespace

TEST_CASE("gait: phase from the feet counts steps and cadence", "[gait]") {
  std::vector<double> lead(120), phase;
  for (int t = 0; t < 120; ++t) lead[t] = 0.25 * std::sin(2 * mg::kPi * t / 16.0);
  std::vector<int> ev;
  const int steps = mg::gait_phase(lead.data(), 120, 0.05, &phase, &ev);
  CHECK(steps == 15);  // two extremes per 16 frames
  REQUIRE(ev.size() >= 2);
  CHECK(ev[1] - ev[0] == 8);
  CHECK(phase[ev[1]] - phase[ev[0]] == Approx(0.5));
  for (int t = 1; t < 120; ++t) CHECK(phase[t] > phase[t - 1]);  // extrapolated at the ends too
  // No gait: the fallback rate.
  std::vector<double> flat(50, 0.0);
  CHECK(mg::gait_phase(flat.data(), 50, 0.05, &phase) == 0);
  CHECK(phase[49] == Approx(49 * 0.05));
}

TEST_CASE("gait: the planned phase follows the cadence model", "[gait]") {
  mg::GaitStyle g{1.0, 2.0, 0.05};
  CHECK(mg::gait_cadence(g, 0.5, 1.0) == Approx(2.0));
  CHECK(mg::gait_cadence(g, 0.5, 4.0) == Approx(4.0));
  std::vector<double> speed(151, 1.0), phase;
  mg::gait_plan_phase(g, 0.5, speed.data(), 151, 15, 0.25, &phase);
  CHECK(phase[0] == 0.25);
  CHECK(phase[150] - phase[0] == Approx(10.0));  // 2 steps/s for 10 s = 20 steps = 10 cycles
  std::vector<float> f(151 * mg::kPhaseFeatures);
  mg::gait_phase_features(phase.data(), 151, f.data());
  CHECK(f[0] == Approx(1.0f));  // sin(2 pi 0.25)
  CHECK(f[2] == Approx(10.0f / 15));
}

TEST_CASE("gait: a plan's cadence is raised where the step would be longer than its bound", "[gait]") {
  mg::GaitPlan p;
  p.gait = mg::GaitStyle{0.6, 1.2, 0.05};  // 0.5 m steps at 0.6 m/s
  p.exponent = 0.5;
  CHECK(mg::gait_plan_cadence(p, 1.8) == Approx(mg::gait_cadence(p.gait, 0.5, 1.8)));  // unbounded: 2.08 steps/s, 0.87 m
  p.max_step = 0.75;
  CHECK(mg::gait_plan_cadence(p, 0.6) == Approx(1.2));  // shorter steps keep the style's cadence
  CHECK(mg::gait_plan_cadence(p, 1.8) == Approx(1.8 / 0.75));
  std::vector<double> speed(151, 1.8), phase;
  p.phase0 = 0.1;
  mg::gait_plan_phase(p, speed.data(), 151, 15, &phase);
  CHECK(phase[0] == 0.1);
  CHECK(phase[150] - phase[0] == Approx(10 * 1.8 / 0.75 / 2));  // 10 s at 2.4 steps/s
}

TEST_CASE("gait: knees bend further only past the fastest the network saw the style walk", "[gait]") {
  mg::GaitStyle g{0.6, 1.2, 0.05};
  CHECK(mg::gait_knee_gain(g, 1.8) == 1);  // nothing known: the network's own knees
  g.speed_top = 0.9;
  g.knee_exponent = 0.3;
  CHECK(mg::gait_knee_gain(g, 0.6) == 1);
  CHECK(mg::gait_knee_gain(g, 0.9) == 1);
  CHECK(mg::gait_knee_gain(g, 1.8) == Approx(std::pow(2.0, 0.3)));
  CHECK(mg::gait_knee_gain(g, 5) == mg::kMaxKneeGain);  // (5 / 0.9)^0.3 = 1.67, bounded
  CHECK(mg::gait_knee_gain(g, 1e300) == mg::kMaxKneeGain);
  CHECK(mg::gait_knee_gain(g, NAN) == 1);
  g.knee_exponent = 0;
  CHECK(mg::gait_knee_gain(g, 1.8) == 1);
}

TEST_CASE("gait: steps vary in duration from step to step, by the seed", "[gait]") {
  mg::GaitStyle g{1.0, 2.0, 0.05};
  const int T = 15 * 120;  // 2 min: 240 steps
  std::vector<double> speed(T, 1.0), plain, a, b, c;
  mg::gait_plan_phase(g, 0.5, speed.data(), T, 15, 0, &plain);
  mg::gait_plan_phase(g, 0.5, speed.data(), T, 15, 0, &a, 0.03, 7);
  mg::gait_plan_phase(g, 0.5, speed.data(), T, 15, 0, &b, 0.03, 7);
  mg::gait_plan_phase(g, 0.5, speed.data(), T, 15, 0, &c, 0.03, 8);
  CHECK(a == b);
  CHECK(a != c);
  // Step durations: frames between half-cycle crossings, to a fraction of a frame.
  auto durations = [](const std::vector<double>& ph) {
    std::vector<double> t, d;
    for (size_t i = 1; i < ph.size(); ++i)
      for (double k = std::ceil(ph[i - 1] * 2); k <= ph[i] * 2 && k > ph[i - 1] * 2; k += 1) t.push_back(i - 1 + (k / 2 - ph[i - 1]) / (ph[i] - ph[i - 1]));
    for (size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
    return d;
  };
  auto cv = [](const std::vector<double>& d) {
    double m = 0, v = 0;
    for (double x : d) m += x;
    m /= d.size();
    for (double x : d) v += (x - m) * (x - m);
    return std::sqrt(v / (d.size() - 1)) / m;
  };
  const std::vector<double> dp = durations(plain), da = durations(a);
  REQUIRE(dp.size() > 200);
  REQUIRE(da.size() > 200);
  INFO("step time CV: plain " << cv(dp) << ", varied " << cv(da));
  CHECK(cv(dp) < 1e-6);
  CHECK(cv(da) > 0.01);
  CHECK(cv(da) < 0.05);
  CHECK(a.back() / plain.back() == Approx(1.0).epsilon(0.02));  // the mean cadence is kept
}

TEST_CASE("gait: measures see sliding, spikes and loops", "[gait]") {
  mg::Skeleton s = canonical();
  const double fps = 30;
  const int T = 240;
  std::vector<mg::Vec3> planted = stick_walk(s, T, fps, 1.2, 32, 0), sliding = stick_walk(s, T, fps, 1.2, 32, 0.6);
  mg::GaitMeasures a = mg::gait_measure(s, planted.data(), T, fps, 16), b = mg::gait_measure(s, sliding.data(), T, fps, 16);
  INFO("planted: cadence " << a.cadence << " contact " << a.contact_speed << " still " << a.toe_still << "; sliding: contact " << b.contact_speed);
  CHECK(a.cadence == Approx(2 * fps / 32).epsilon(0.05));
  CHECK(a.speed == Approx(1.2).epsilon(0.01));
  CHECK(a.contact_speed < 1.0);
  CHECK(b.contact_speed > 50);  // no speed gate: the sliding toe counts
  CHECK(a.toe_still > 0.4);
  CHECK(b.toe_still < 0.05);
  // A swing that drags its toe along the floor scuffs; one 10 cm up does not.
  std::vector<mg::Vec3> dragging = planted;
  for (int f = 0; f < T; ++f)
    for (const char* toe : {"LeftToe", "RightToe"}) dragging[static_cast<size_t>(f) * s.size() + s.find(toe)].y = 0.001;
  const mg::GaitMeasures dr = mg::gait_measure(s, dragging.data(), T, fps, 16);
  INFO("toe scuff: planted " << a.scuff << " %, dragging " << dr.scuff << " %");
  CHECK(a.scuff == 0);
  CHECK(dr.scuff == Approx(100));
  // A foot held up in place hovers; one planted on the floor does not.
  std::vector<mg::Vec3> raised = planted;
  for (int f = 0; f < T; ++f)
    for (const char* toe : {"LeftToe", "RightToe"}) {
      mg::Vec3& p = raised[static_cast<size_t>(f) * s.size() + s.find(toe)];
      if (p.y < 0.015) p.y += 0.03;  // the stance toe (at 1 cm) to 4 cm
    }
  const mg::GaitMeasures up = mg::gait_measure(s, raised.data(), T, fps, 16);
  INFO("toe hover: planted " << a.hover << " %, raised " << up.hover << " %");
  CHECK(a.hover < 1);
  CHECK(up.hover > 100 * a.toe_still - 10);
  // Feet held 4 cm up have none on the floor but where a toe is between
  // 1.5 and 3 cm up (float, the lower toe's median height, sees it only
  // past half the frames); both toes raised 5 cm every tenth frame, 10 %.
  INFO("flight: planted " << a.flight << " %, raised " << up.flight << " %");
  CHECK(a.flight == 0);
  CHECK(up.flight > 80);
  std::vector<mg::Vec3> hops = planted;
  for (int f = 0; f < T; f += 10)
    for (const char* toe : {"LeftToe", "RightToe"}) hops[static_cast<size_t>(f) * s.size() + s.find(toe)].y += 0.05;
  CHECK(mg::gait_measure(s, hops.data(), T, fps, 16).flight == Approx(10));
  // A foot standing on its toe (pointing straight down) is on tiptoe; the
  // stick walk's feet, 34 degrees down, are not.
  std::vector<mg::Vec3> tiptoe = planted;
  for (int f = 0; f < T; ++f)
    for (const char* side : {"Left", "Right"}) {
      const size_t base = static_cast<size_t>(f) * s.size();
      mg::Vec3& toe = tiptoe[base + s.find(std::string(side) + "Toe")];
      if (toe.y < 0.015) toe.y = 0.005;  // the stance toe (at 1 cm) onto the floor
      tiptoe[base + s.find(std::string(side) + "Foot")] = toe + mg::Vec3{0, 0.14, 0};
    }
  const mg::GaitMeasures tt = mg::gait_measure(s, tiptoe.data(), T, fps, 16);
  INFO("tiptoe: planted " << a.tiptoe << " %, on tiptoe " << tt.tiptoe << " %");
  CHECK(a.tiptoe == 0);
  CHECK(tt.tiptoe > 100 * a.toe_still - 10);
  // Swings 10 cm up go high; ones 1 cm up are low. Ankles 9 cm up stand
  // above the floor; ones sunk to 2 cm in a tenth of the frames do not.
  CHECK(a.swing_height > 4);
  CHECK(dr.swing_height < 0.2);
  CHECK(a.ankle_low == Approx(9).margin(0.1));
  std::vector<mg::Vec3> sunk = planted;
  for (int f = 0; f < T; f += 10) sunk[static_cast<size_t>(f) * s.size() + s.find("LeftFoot")].y = 0.02;
  CHECK(mg::gait_measure(s, sunk.data(), T, fps, 16).ankle_low == Approx(2).margin(0.1));
  // A period of 32 frames repeats at 32, not at 16 (half a cycle mirrors the legs).
  CHECK(a.repetition > 5);
  CHECK(mg::gait_measure(s, planted.data(), T, fps, 32).repetition < 0.5);
  CHECK(a.spike_frames == 0);
  std::vector<mg::Vec3> pop = planted;
  pop[static_cast<size_t>(100) * s.size() + s.find("LeftHand")].y += 0.2;  // one frame 20 cm off
  CHECK(mg::gait_measure(s, pop.data(), T, fps, 16).spike_frames >= 1);
}

TEST_CASE("walk: export at a higher rate adds no acceleration kink", "[gait][walk]") {
  mg::Skeleton s = canonical();
  mg::Walk w = stick_walk_15(s, 90, 16, 0);
  std::vector<mg::Vec3> mean(s.size(), mg::Vec3{0, 1, 0});
  for (int j = 0; j < s.size(); ++j) mean[j] = w.positions[j];
  mg::skeleton_rest_offsets(s, mean.data(), &w.rest);
  w.globals.resize(w.positions.size());
  mg::skeleton_solve(s, w.rest, w.positions.data(), w.globals.data(), w.frames);
  for (int f = 0; f < w.frames; ++f) mg::skeleton_fk(s, w.rest, w.positions[static_cast<size_t>(f) * s.size()], &w.globals[static_cast<size_t>(f) * s.size()], &w.positions[static_cast<size_t>(f) * s.size()]);
  mg::WalkFrames f30, f60;
  REQUIRE(mg::walk_resample(w, s, 30, &f30).ok());
  REQUIRE(mg::walk_resample(w, s, 60, &f60).ok());
  CHECK(f30.frames == 2 * w.frames - 1);
  const double a15 = mg::gait_measure(s, w.positions.data(), w.frames, 15, 8).accel_p99;
  const double a30 = mg::gait_measure(s, f30.positions.data(), f30.frames, 30, 16).accel_p99;
  const double a60 = mg::gait_measure(s, f60.positions.data(), f60.frames, 60, 32).accel_p99;
  INFO("acceleration p99: 15 fps " << a15 << ", 30 fps " << a30 << ", 60 fps " << a60);
  CHECK(a30 <= 1.3 * a15);
  CHECK(a60 <= 1.3 * a15);
  // It passes closer to the generated frames than a plain B-spline (the
  // frames as control points: it missed them by up to a sixth of their
  // second difference, 6.8 mm here, 15-20 % of the knee range at 30 fps on
  // the shipped model), so the motion keeps more of its range.
  double miss = 0;
  for (int f = 0; f < w.frames; ++f)
    for (int j = 0; j < s.size(); ++j)
      miss = std::max(miss, mg::norm(f30.positions[static_cast<size_t>(2 * f) * s.size() + j] - w.positions[static_cast<size_t>(f) * s.size() + j]));
  INFO("largest distance of a 30 fps frame from its generated frame: " << miss * 100 << " cm");
  CHECK(miss < 0.004);
}

TEST_CASE("walk: foot locks next to each other blend without a jump", "[gait][walk]") {
  mg::Skeleton s = canonical();
  mg::Walk w = stick_walk_15(s, 120, 10, 0.3);  // swings shorter than two blends, sliding stance
  const std::vector<mg::Vec3> before = w.positions;
  mg::WalkOptions o;
  o.lock_residual = 0;  // the blends alone (the residual is checked below)
  mg::walk_foot_cleanup(s, o, &w);
  const int toe = s.find("LeftToe");
  auto worst = [&](const std::vector<mg::Vec3>& p) {
    double a = 0;
    for (int f = 1; f + 1 < w.frames; ++f) {
      auto P = [&](int t) { return p[static_cast<size_t>(t) * s.size() + toe]; };
      a = std::max(a, mg::norm(P(f + 1) - P(f) * 2 + P(f - 1)) * w.fps * w.fps);
    }
    return a;
  };
  INFO("largest toe acceleration " << worst(before) << " m/s^2 before cleanup, " << worst(w.positions) << " after");
  CHECK(worst(w.positions) < 2.0 * worst(before));  // overlapping blends that switch anchors gave 3x
  const mg::GaitMeasures g = mg::gait_measure(s, w.positions.data(), w.frames, w.fps, 8);
  CHECK(g.contact_speed < 5);
  auto shank = [&](const std::vector<mg::Vec3>& p, int f) {
    return mg::norm(p[static_cast<size_t>(f) * s.size() + s.find("LeftFoot")] - p[static_cast<size_t>(f) * s.size() + s.find("LeftLeg")]);
  };
  for (int f = 0; f < w.frames; ++f) CHECK(shank(w.positions, f) == Approx(shank(before, f)).margin(1e-6));  // the IK keeps the leg's lengths
  // With the default residual the toe still moves like a planted one (real toes: 1-15 cm/s while down).
  mg::Walk soft = stick_walk_15(s, 120, 10, 0.3);
  mg::walk_foot_cleanup(s, mg::WalkOptions(), &soft);
  const mg::GaitMeasures gs = mg::gait_measure(s, soft.positions.data(), soft.frames, soft.fps, 8);
  INFO("contact toe speed with the residual: " << gs.contact_speed << " cm/s");
  CHECK(gs.contact_speed < 15);
  CHECK(worst(soft.positions) < 2.0 * worst(before));
}

TEST_CASE("walk: toe End Sites point along the foot, level with the toe", "[walk][bvh]") {
  std::string bytes = read_src("models/default.safetensors");
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &m).ok());
  mg::Walker walker;
  REQUIRE(walker.init(m).ok());
  std::vector<double> xz = {0, 0, 0, 3};
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), 2, mg::CurveOptions(), &c).ok());
  std::vector<float> w = m.style_mean_w[0];
  mg::Walk walk;
  REQUIRE(walker.generate(c, w.data(), mg::WalkOptions(), &walk).ok());
  mg::Bvh b;
  REQUIRE(mg::walk_to_bvh(walk, m.skeleton, 30, &b).ok());
  for (const mg::BvhJoint& j : b.joints) {
    if (!j.has_end_site) continue;
    INFO(j.name << " End Site " << j.end_site.x << " " << j.end_site.y << " " << j.end_site.z);
    if (j.name.find("Toe") != std::string::npos) {
      CHECK(std::fabs(j.end_site.y) < 1e-9);
      CHECK(j.end_site.z > 3);  // forward, centimetres
    }
  }
  // Every toe End Site, posed (toe + its global rotation applied to the
  // offset: BVH offsets are in the rest frame), stays at the floor: the tip
  // of a foot pitched at toe-off stays up too, the toe bending (the old End Site, 8 cm
  // along the toe bone pointing 52 degrees down, sat 5-13 cm below it).
  mg::WalkFrames f30;
  REQUIRE(mg::walk_resample(walk, m.skeleton, 30, &f30).ok());
  double lowest = 1e9;
  for (const mg::BvhJoint& j : b.joints) {
    if (!j.has_end_site || j.name.find("Toe") == std::string::npos) continue;
    const int k = m.skeleton.find(j.name);
    for (int f = 0; f < f30.frames; ++f) {
      const size_t i = static_cast<size_t>(f) * m.skeleton.size() + k;
      lowest = std::min(lowest, (f30.positions[i] + mg::rotate(f30.globals[i], j.end_site * 0.01)).y);
    }
  }
  INFO("lowest toe End Site " << lowest << " m");
  CHECK(lowest > -0.005);
}

// Step times to a fraction of a frame: a regular walk whose step (7.85
// frames at 15 fps) is no whole number of frames measures as regular (whole
// frames alone give it 3-6 %), and one whose steps alternate 10 % longer
// and shorter (a limp) measures as irregular.
TEST_CASE("gait: step-to-step variation is measured to a fraction of a frame", "[gait]") {
  const mg::Skeleton s = canonical();
  const int T = 15 * 30;
  const std::vector<mg::Vec3> regular = stick_walk(s, T, 15, 1.2, 15.7, 0);
  const mg::GaitMeasures g = mg::gait_measure(s, regular.data(), T, 15, 0);
  INFO("regular: " << g.steps << " steps, cv " << g.step_cv);
  REQUIRE(g.steps > 40);
  CHECK(g.step_cv < 0.015);
  // The limp: time warped so every other step takes 1.1 x, the next 0.9 x (sd 10 %).
  std::vector<mg::Vec3> limp(regular.size());
  const int J = s.size();
  const double step = 15.7 / 2;
  for (int f = 0; f < T; ++f) {
    // source time u(f): within each pair of steps, the first runs slower
    const double pair = std::floor(f / (2 * step)), r = f - pair * 2 * step;
    const double u = pair * 2 * step + (r < 1.1 * step ? r / 1.1 : step + (r - 1.1 * step) / 0.9);
    const int a = std::min(static_cast<int>(u), T - 2);
    const double t = std::min(u - a, 1.0);
    for (int j = 0; j < J; ++j) {
      const mg::Vec3 p = regular[static_cast<size_t>(a) * J + j], q = regular[static_cast<size_t>(a + 1) * J + j];
      limp[static_cast<size_t>(f) * J + j] = p + (q - p) * t;
    }
  }
  const mg::GaitMeasures l = mg::gait_measure(s, limp.data(), T, 15, 0);
  INFO("limp: cv " << l.step_cv);
  CHECK(l.step_cv == Approx(0.10).epsilon(0.3));
}
