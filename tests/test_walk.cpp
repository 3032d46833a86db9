#include <catch2/catch.hpp>
#include <atomic>
#include <functional>
#include <cmath>
#include <cstdlib>
#include <new>

#include "bvh.h"
#include "curve.h"
#include "gait.h"
#include "style.h"
#include "test_util.h"
#include "walk.h"

// Counting allocator: lets a test assert that a call allocates nothing.
// (Not under AddressSanitizer, which owns operator new itself.)
static std::atomic<long> g_allocs{0};
#if defined(__SANITIZE_ADDRESS__)
#define MG_COUNT_ALLOCS 0
#else
#define MG_COUNT_ALLOCS 1
// GCC 12 inlines these into callers and then flags free() of a new'd pointer (malloc underneath: a false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(size_t n) {
  ++g_allocs;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) {
  ++g_allocs;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
#endif

namespace {

struct Loaded {
  std::string bytes;
  mg::Model model;
};

Loaded load(const std::string& rel) {
  Loaded l;
  l.bytes = read_src(rel);
  mg::Status st = mg::model_load(reinterpret_cast<const uint8_t*>(l.bytes.data()), l.bytes.size(), &l.model);
  INFO(st.message());
  REQUIRE(st.ok());
  return l;
}

// A synthetic walk: the left leg's hip at (0.1, 0.9, 0), its ankle and toe
// slid along x by x(f) with the toe y(f) up (the knee bent halfway, so the
// ankle can reach the floor), the right toe on the floor where other_down,
// every other joint 1 m up.
mg::Walk sliding_leg(const mg::Skeleton& s, int frames, double fps, const std::function<double(int)>& x, const std::function<double(int)>& y,
                     bool other_down) {
  mg::Walk w;
  w.frames = frames;
  w.joints = s.size();
  w.fps = fps;
  w.positions.assign(static_cast<size_t>(w.frames) * w.joints, mg::Vec3{0, 1, 0});
  const int hip = s.find("LeftUpLeg"), knee = s.find("LeftLeg"), ank = s.find("LeftFoot"), toe = s.find("LeftToe");
  for (int f = 0; f < w.frames; ++f) {
    w.positions[f * w.joints + hip] = {0.1, 0.9, 0};
    w.positions[f * w.joints + knee] = {0.1 + x(f) / 2, 0.5, 0.15};
    w.positions[f * w.joints + ank] = {0.1 + x(f), 0.08 + y(f), 0};
    w.positions[f * w.joints + toe] = {0.1 + x(f), y(f), 0.12};
    if (other_down) w.positions[f * w.joints + s.find("RightToe")] = {-0.1, 0, 0.12};
  }
  return w;
}

mg::CurveSamples circle(double r, int points, double speed = 1.3) {
  std::vector<double> xz;
  for (int i = 0; i <= points; ++i) xz.insert(xz.end(), {r * std::sin(2 * mg::kPi * i / points), r - r * std::cos(2 * mg::kPi * i / points)});
  mg::CurveOptions o;
  o.speed = speed;
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), xz.size() / 2, o, &c).ok());
  return c;
}

}  // namespace

TEST_CASE("generator: forward allocates nothing", "[generator]") {
  Loaded l = load("models/tiny.safetensors");
  mg::Generator g;
  REQUIRE(g.init(l.model, 128, mg::Backend::Portable).ok());
  std::vector<float> feat(3 * 128, 0.5f), w(l.model.config.style_dim, 0.1f), track(128 * w.size(), 0.2f);
  REQUIRE(g.forward(feat.data(), 128, w.data()).ok());  // warm
  long before = g_allocs.load();
  for (int i = 0; i < 6; ++i) REQUIRE(g.forward(feat.data(), 64 + 32 * (i % 2), w.data(), i % 3 == 2 ? track.data() : nullptr).ok());
  if (!MG_COUNT_ALLOCS) WARN("allocation counting is off under AddressSanitizer");
  CHECK(g_allocs.load() - before == 0);
}

TEST_CASE("generator: bad sizes and values are refused", "[generator][bad]") {
  Loaded l = load("models/tiny.safetensors");
  mg::Generator g;
  CHECK_FALSE(g.init(l.model, 7).ok());
  REQUIRE(g.init(l.model, 64, mg::Backend::Portable).ok());
  std::vector<float> feat(3 * 128, 0.f), w(l.model.config.style_dim, 0.f);
  CHECK_THAT(g.forward(feat.data(), 128, w.data()).message(), Catch::Contains("between"));
  CHECK_THAT(g.forward(feat.data(), 30, w.data()).message(), Catch::Contains("multiple"));
  feat[5] = NAN;
  CHECK_THAT(g.forward(feat.data(), 64, w.data()).message(), Catch::Contains("non-finite"));
}

TEST_CASE("walk: a layer mix walks between its two styles; the same style on both sides is the plain walk", "[walk][layers]") {
  Loaded l = load("models/default.safetensors");
  const mg::Model& m = l.model;
  mg::Walker walker;
  REQUIRE(walker.init(m, mg::Backend::Portable, 256, 1).ok());
  const mg::CurveSamples c = circle(2.5, 16, 1.1);
  auto walk = [&](const std::string& text) {
    mg::StyleSpec spec;
    REQUIRE(mg::style_spec_parse(m, text, &spec).ok());
    mg::WalkOptions wo;
    REQUIRE(mg::style_gait(m, spec, 3, 1.0f, &wo.gait));
    std::vector<float> w;
    mg::style_walk(walker.generator(), m, spec, 3, 1.0f, c.num_frames(), &w, &wo);
    CHECK(wo.fine_layers.size() == (spec.layered() ? static_cast<size_t>(walker.generator().adain_layers()) : 0u));
    mg::Walk out;
    REQUIRE(walker.generate(c, w.data(), wo, &out).ok());
    return out.positions;
  };
  auto dist = [](const std::vector<mg::Vec3>& a, const std::vector<mg::Vec3>& b) {
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += mg::norm(a[i] - b[i]);
    return s / a.size();
  };
  const auto old = walk("old"), happy = walk("happy"), same = walk("coarse=old;fine=old;split=2"), mixed = walk("coarse=old;fine=happy;split=2");
  REQUIRE(old.size() == happy.size());
  CHECK(dist(same, old) == 0);
  const double ab = dist(old, happy);
  CHECK(ab > 0.02);
  CHECK(dist(mixed, old) > 0.1 * ab);
  CHECK(dist(mixed, happy) > 0.1 * ab);
  // Each split gives its own walk (the fine side grows with it).
  const auto split1 = walk("coarse=old;fine=happy;split=1"), split3 = walk("coarse=old;fine=happy;split=3");
  CHECK(dist(split1, mixed) > 0.05 * ab);
  CHECK(dist(split3, mixed) > 0.05 * ab);
  // The gait plan (cadence, natural speed) is the coarse mix's.
  mg::StyleSpec spec, coarse;
  REQUIRE(mg::style_spec_parse(m, "coarse=old;fine=happy", &spec).ok());
  REQUIRE(mg::style_spec_parse(m, "old", &coarse).ok());
  mg::GaitPlan p1, p2;
  REQUIRE(mg::style_gait(m, spec, 3, 1.0f, &p1));
  REQUIRE(mg::style_gait(m, coarse, 3, 1.0f, &p2));
  CHECK(p1.gait.cadence == p2.gait.cadence);
  CHECK(p1.gait.speed == p2.gait.speed);
  // A mask of the wrong size is refused.
  mg::WalkOptions wo;
  std::vector<float> w;
  mg::style_walk(walker.generator(), m, spec, 3, 1.0f, c.num_frames(), &w, &wo);
  wo.fine_layers.pop_back();
  mg::Walk out;
  mg::Status st = walker.generate(c, w.data(), wo, &out);
  CHECK_THAT(st.message(), Catch::Contains("AdaIN layers"));
}

TEST_CASE("walk: BVH export reproduces the walk's positions by FK", "[walk][bvh]") {
  Loaded l = load("models/tiny.safetensors");
  mg::Walker walker;
  REQUIRE(walker.init(l.model, mg::Backend::Portable, 64).ok());  // small window: exercises blending
  mg::CurveSamples c = circle(2.0, 12);
  std::vector<float> mix, w(l.model.config.style_dim);
  REQUIRE(mg::style_parse(l.model, "happy", &mix).ok());
  mg::style_w(walker.generator(), l.model, mix, 3, 1.0f, w.data());
  for (bool cleanup : {false, true}) {
    mg::WalkOptions o;
    o.foot_cleanup = cleanup;
    mg::Walk walk;
    REQUIRE(walker.generate(c, w.data(), o, &walk).ok());
    REQUIRE(walk.frames == c.num_frames());
    // At the generated rate the export's frames are the walk's (with the
    // cleanup, after the export's own fixes: within centimetres of them).
    mg::WalkFrames r;
    REQUIRE(mg::walk_resample(walk, l.model.skeleton, walk.fps, &r).ok());
    REQUIRE(r.frames == walk.frames);
    double moved = 0;
    for (size_t i = 0; i < r.positions.size(); ++i) moved = std::max(moved, mg::norm(r.positions[i] - walk.positions[i]));
    INFO("cleanup " << cleanup << ": the export moved a joint " << moved << " m");
    CHECK(moved <= (cleanup ? 0.1 : 0.0));
    mg::Bvh b, b15;
    REQUIRE(mg::walk_to_bvh(walk, l.model.skeleton, walk.fps, &b15).ok());
    mg::Status st = mg::bvh_parse(mg::bvh_write(b15), &b);
    INFO(st.message());
    REQUIRE(st.ok());
    REQUIRE(b.num_frames == walk.frames);
    std::vector<mg::Vec3> p;
    mg::bvh_forward_kinematics(b, &p);
    double worst = 0;
    const size_t J = b.joints.size();
    for (int f = 0; f < walk.frames; ++f)
      for (size_t j = 0; j < J; ++j) worst = std::max(worst, mg::norm(p[f * J + j] * 0.01 - r.positions[f * J + j]));
    INFO("worst " << worst);
    CHECK(worst <= 1e-3);
    // Bones of the exported skeleton are the model's.
    for (int f = 0; f < walk.frames; f += 7)
      for (int j = 1; j < walk.joints; ++j)
        CHECK(mg::norm(walk.at(f, j) - walk.at(f, l.model.skeleton.parents[j])) == Approx(l.model.skeleton.bone_length[j]).margin(1e-6));
    // 30 fps resampling keeps the duration.
    mg::Bvh b30;
    REQUIRE(mg::walk_to_bvh(walk, l.model.skeleton, 30, &b30).ok());
    CHECK(b30.num_frames == 2 * walk.frames - 1);
    // Output rates a user can type but no one can use are errors, not allocations.
    for (double bad : {0.0, -30.0, 1e-300, 1e9, std::nan(""), HUGE_VAL}) {
      mg::Status bs = mg::walk_to_bvh(walk, l.model.skeleton, bad, &b30);
      INFO(bad << ": " << bs.message());
      CHECK((!bs.ok() && bs.message().find("output frame rate") != std::string::npos));
    }
  }
}

TEST_CASE("walk: long paths run in windows with bounded buffers", "[walk]") {
  Loaded l = load("models/tiny.safetensors");
  mg::Walker walker;
  REQUIRE(walker.init(l.model, mg::Backend::Portable, 64).ok());
  std::vector<double> xz = {0, 0, 60, 0};
  mg::CurveSamples c;
  REQUIRE(mg::curve_resample(xz.data(), 2, mg::CurveOptions(), &c).ok());
  std::vector<float> w(l.model.config.style_dim, 0.f);
  w = l.model.style_mean_w[0];
  mg::Walk walk;
  REQUIRE(walker.generate(c, w.data(), mg::WalkOptions(), &walk).ok());
  CHECK(walk.frames == c.num_frames());
  for (const mg::Vec3& p : walk.positions) REQUIRE(std::isfinite(p.x + p.y + p.z));
}

namespace {
// The canonical skeleton (data/skeletons/canonical.tsv: names and directions).
mg::Skeleton canonical_skeleton() {
  mg::Skeleton s;
  REQUIRE(mg::skeleton_parse(read_src("data/skeletons/canonical.tsv"), &s).ok());
  return s;
}
}  // namespace

TEST_CASE("walk: foot cleanup plants a sliding foot", "[walk]") {
  const mg::Skeleton s = canonical_skeleton();
  // A synthetic leg: the toe slides 2 cm per frame at floor height.
  mg::Walk w = sliding_leg(s, 12, 15, [](int f) { return 0.02 * f; }, [](int) { return 0.02; }, false);
  const int hip = s.find("LeftUpLeg"), knee = s.find("LeftLeg"), toe = s.find("LeftToe");
  const mg::Walk raw = w;
  mg::WalkOptions o;
  o.lock_residual = 0;  // locked still
  mg::walk_foot_cleanup(s, o, &w);
  auto spread = [&](const mg::Walk& v) {  // on the ground (the lock's height is tested below)
    double d = 0;
    for (int f = 1; f < v.frames; ++f) {
      mg::Vec3 m = v.positions[f * v.joints + toe] - v.positions[toe];
      d = std::max(d, std::hypot(m.x, m.z));
    }
    return d;
  };
  CHECK(spread(w) < 0.005);
  CHECK(w.contact[2 * 5] == 1);
  // By default the toe keeps some of its own motion, within twice the residual of where it stands (22 cm of sliding before).
  mg::Walk soft = raw;
  mg::walk_foot_cleanup(s, mg::WalkOptions(), &soft);
  CHECK(spread(soft) < 2 * mg::WalkOptions().lock_residual + 0.001);
  CHECK(spread(soft) > 0.001);
  for (int f = 0; f < w.frames; ++f) {  // leg lengths are kept
    CHECK(mg::norm(w.positions[f * w.joints + knee] - w.positions[f * w.joints + hip]) == Approx(std::sqrt(0.01 * 0.01 * f * f + 0.16 + 0.0225)).margin(0.03));
  }
}

// Where the model knows when its style's feet are planted (GaitStyle::stance)
// and the walk its phase, a toe low and slow but rising fast at a phase the
// real takes have that foot in the air is not locked (a lock there held a
// lifting toe in place: a foot raised straight up); one that stays low is.
TEST_CASE("walk: foot cleanup lets go of a toe lifting off at a phase its style has that foot up", "[walk]") {
  const mg::Skeleton s = canonical_skeleton();
  auto leg = [&](bool lift) {  // 30 cm/s along, then 72 cm/s up
    mg::Walk w = sliding_leg(s, 20, 60, [](int f) { return 0.005 * f; }, [lift](int f) { return 0.01 + (lift && f >= 10 ? 0.012 * (f - 9) : 0.0); }, true);
    for (int f = 0; f < w.frames; ++f) w.phase.push_back(f / 20.0);  // one cycle
    return w;
  };
  mg::WalkOptions o;
  o.gait.gait.stance.assign(2 * mg::kStanceBins, 0.f);
  for (int b = 0; b < mg::kStanceBins / 2; ++b) o.gait.gait.stance[b] = 1.f;  // left foot planted in the first half cycle
  mg::Walk lifting = leg(true), low = leg(false), unphased = leg(true);
  unphased.phase.clear();
  mg::walk_foot_cleanup(s, o, &lifting);
  mg::walk_foot_cleanup(s, o, &low);
  mg::walk_foot_cleanup(s, o, &unphased);
  for (int f : {2, 5, 8}) CHECK(lifting.contact[2 * f] == 1);  // stance
  for (int f : {10, 11}) {
    INFO("frame " << f);
    CHECK(lifting.contact[2 * f] == 0);   // swing, rising: let go
    CHECK(low.contact[2 * f] == 1);       // swing but not rising: the toe alone decides
    CHECK(unphased.contact[2 * f] == 1);  // no phase: likewise
  }
}

// A planted toe whose ankle stands almost straight above it (the foot
// pitched 80 degrees down: on tiptoe, which real takes hardly do) has its
// foot turned flatter, the toe leaving the floor, its bone length kept;
// a foot at 34 degrees is left as it is.
TEST_CASE("walk: foot cleanup takes a planted foot off tiptoe", "[walk]") {
  const mg::Skeleton s = canonical_skeleton();
  const int ank = s.find("LeftFoot"), toe = s.find("LeftToe");
  auto pitch = [&](const mg::Walk& w, int f) { return mg::foot_pitch(w.positions[f * w.joints + ank], w.positions[f * w.joints + toe]); };
  for (bool steep : {true, false}) {
    INFO((steep ? "steep" : "flat") << " foot");
    mg::Walk w = sliding_leg(s, 12, 15, [](int) { return 0.0; }, [](int) { return 0.0; }, true);
    if (steep)
      for (int f = 0; f < w.frames; ++f) w.positions[f * w.joints + ank] = {0.1, 0.12, 0.1};
    const double before = pitch(w, 3), len = mg::norm(w.positions[toe] - w.positions[ank]);
    mg::walk_foot_cleanup(s, mg::WalkOptions(), &w);
    for (int f = 0; f < w.frames; ++f) {
      INFO("frame " << f);
      const double y = w.positions[f * w.joints + toe].y;
      CHECK(y >= 0);
      if (y < mg::kTiptoeHeight) CHECK(pitch(w, f) <= mg::kMaxFootPitch);
      CHECK(mg::norm(w.positions[f * w.joints + toe] - w.positions[f * w.joints + ank]) == Approx(len).margin(1e-9));
      if (!steep) CHECK(pitch(w, f) == Approx(before).margin(0.5));
    }
    if (steep) CHECK(before > 80);
  }
}

// A still toe the network holds 4 cm up is planted on the floor (to half a
// millimetre: at 1.25 mm, 19 slow walks floated over their real takes); one that
// moves like a lifting toe (0.6 m/s, still under the contact speed) keeps
// its height, so the knee that swings it is not straightened.
TEST_CASE("walk: foot cleanup puts a still toe on the floor, not a lifting one", "[walk]") {
  const mg::Skeleton s = canonical_skeleton();
  const int hip = s.find("LeftUpLeg"), knee = s.find("LeftLeg"), ank = s.find("LeftFoot"), toe = s.find("LeftToe");
  auto leg = [&](double speed) {
    mg::Walk w;
    w.frames = 12;
    w.joints = s.size();
    w.fps = 15;
    w.positions.assign(static_cast<size_t>(w.frames) * w.joints, mg::Vec3{0, 1, 0});
    for (int f = 0; f < w.frames; ++f) {
      const double x = speed / w.fps * f;
      w.positions[f * w.joints + hip] = {0.1 + x, 0.9, 0};
      w.positions[f * w.joints + knee] = {0.1 + x, 0.5, 0.15};
      w.positions[f * w.joints + ank] = {0.1 + x, 0.12, 0};
      w.positions[f * w.joints + toe] = {0.1 + x, 0.04, 0.12};
      w.positions[f * w.joints + s.find("RightToe")] = {-0.1, 0, 0.12};  // the other foot down
    }
    mg::walk_foot_cleanup(s, mg::WalkOptions(), &w);
    return w;
  };
  const mg::Walk still = leg(0.0), lifting = leg(0.6);
  for (int f = 0; f < still.frames; ++f) {
    CAPTURE(f);
    CHECK(still.contact[2 * f] == 1);
    CHECK(lifting.contact[2 * f] == 1);
    CHECK(still.positions[f * still.joints + toe].y < 0.0006);  // within 0.6 mm (real still toes: 0-5 mm; slow styles' float 0.1 mm)
    CHECK(still.positions[f * still.joints + toe].y >= 0.0);
    CHECK(lifting.positions[f * lifting.joints + toe].y == Approx(0.04).margin(0.002));
    // bone lengths kept
    CHECK(mg::norm(still.positions[f * still.joints + knee] - still.positions[f * still.joints + hip]) == Approx(std::sqrt(0.16 + 0.0225)).epsilon(1e-9));
    CHECK(mg::norm(still.positions[f * still.joints + ank] - still.positions[f * still.joints + knee]) == Approx(std::sqrt(0.38 * 0.38 + 0.0225)).epsilon(1e-9));
    CHECK(mg::norm(still.positions[f * still.joints + toe] - still.positions[f * still.joints + ank]) == Approx(std::sqrt(0.08 * 0.08 + 0.0144)).epsilon(1e-9));
  }
}

TEST_CASE("walk: foot cleanup lowers a body that floats with both toes up onto the lower toe, smoothly", "[walk]") {
  const mg::Skeleton s = canonical_skeleton();
  const int lt = s.find("LeftToe"), rt = s.find("RightToe");
  mg::Walk w;
  w.frames = 30;
  w.joints = s.size();
  w.fps = 15;
  w.positions.assign(static_cast<size_t>(w.frames) * w.joints, mg::Vec3{0, 1, 0});
  // Both toes swing past each other 2 to 6 cm above the floor (1.5 m/s: never planted).
  auto lift = [](int f) { return 0.04 + 0.02 * std::sin(f * 0.9); };
  for (int f = 0; f < w.frames; ++f) {
    w.positions[f * w.joints + lt] = {0.1 * f, lift(f), 0.1};
    w.positions[f * w.joints + rt] = {0.1 * f, lift(f + 3), -0.1};
  }
  const mg::Walk before = w;
  mg::walk_foot_cleanup(s, mg::WalkOptions(), &w);
  std::vector<double> drop(w.frames), lows(w.frames), lows_before(w.frames);
  for (int f = 0; f < w.frames; ++f) {
    CAPTURE(f);
    drop[f] = before.positions[f * w.joints].y - w.positions[f * w.joints].y;
    for (int j = 0; j < w.joints; ++j) {  // a rigid move down
      if (j == lt || j == rt) continue;
      CHECK(w.positions[f * w.joints + j].x == before.positions[f * w.joints + j].x);
      CHECK(before.positions[f * w.joints + j].y - w.positions[f * w.joints + j].y == Approx(drop[f]).margin(1e-12));
    }
    // The toes too, but for the swing clearance, which only raises them (to
    // 1 cm at 1.5 m/s: a toe that fast is swinging).
    for (int j : {lt, rt}) {
      CHECK(w.positions[f * w.joints + j].y >= before.positions[f * w.joints + j].y - drop[f] - 1e-12);
      CHECK(w.positions[f * w.joints + j].y >= 0.01 - 1e-9);
    }
    lows[f] = std::min(before.positions[f * w.joints + lt].y, before.positions[f * w.joints + rt].y) - drop[f];
    lows_before[f] = std::min(lift(f), lift(f + 3));
    CHECK(lows[f] >= -1e-12);  // never into the floor
  }
  std::sort(lows.begin(), lows.end());
  std::sort(lows_before.begin(), lows_before.end());
  CHECK(lows[w.frames / 2] < 0.25 * lows_before[w.frames / 2]);  // median float 2.5 cm before, 0.5 after
  for (int f = 1; f + 1 < w.frames; ++f) CHECK(std::fabs(drop[f + 1] - 2 * drop[f] + drop[f - 1]) * w.fps * w.fps < 3);  // m/s^2
}

TEST_CASE("walk: Euler export round-trips rotations", "[walk][bvh]") {
  for (double a : {-170.0, -45.0, 0.0, 30.0, 89.0, 120.0})
    for (double b : {-80.0, -10.0, 0.0, 45.0, 85.0})
      for (double c : {-179.0, 0.0, 60.0}) {
        auto r = [](double d) { return d * mg::kPi / 180; };
        mg::Quat q = mg::quat_axis_angle({0, 0, 1}, r(a)) * mg::quat_axis_angle({1, 0, 0}, r(b)) * mg::quat_axis_angle({0, 1, 0}, r(c));
        mg::Vec3 e = mg::quat_to_euler_zxy(q, nullptr);
        mg::Quat back = mg::quat_axis_angle({0, 0, 1}, r(e.x)) * mg::quat_axis_angle({1, 0, 0}, r(e.y)) * mg::quat_axis_angle({0, 1, 0}, r(e.z));
        double d = std::fabs(q.w * back.w + q.x * back.x + q.y * back.y + q.z * back.z);
        CHECK(d == Approx(1.0).margin(1e-9));
      }
}

// Issue 14 (3): a weight file of finite but huge weights made a BVH of nan
// and inf with exit 0; the walker now says the output is not a pose.
TEST_CASE("walk: a network output that is not a pose is an error, not nan in the file", "[walk][bad][hostile]") {
  Loaded l = load("models/tiny.safetensors");
  for (float big : {1e38f, 1e6f}) {
    mg::Model m = l.model;
    for (float& b : m.tensors["out.bias"]) b = big;
    mg::Walker walker;
    REQUIRE(walker.init(m, mg::Backend::Portable).ok());
    std::vector<float> w = m.style_mean_w[0];
    mg::Walk walk;
    mg::Status st = walker.generate(circle(2, 16), w.data(), mg::WalkOptions(), &walk);
    INFO(big << ": " << st.message());
    CHECK_THAT(st.message(), Catch::Contains("not a pose"));
  }
}

TEST_CASE("walk: a take out of range is an error", "[walk][bad][take]") {
  Loaded l = load("models/tiny.safetensors");
  mg::Walker walker;
  REQUIRE(walker.init(l.model, mg::Backend::Portable).ok());
  std::vector<float> w = l.model.style_mean_w[0];
  for (auto [lean, gain] : {std::pair<double, double>{NAN, 1}, {90, 1}, {0, -1}, {0, INFINITY}}) {
    mg::WalkOptions o;
    o.take.lean = lean;
    o.take.swing_gain = gain;
    mg::Walk walk;
    mg::Status st = walker.generate(circle(2, 16), w.data(), o, &walk);
    CHECK_THAT(st.message(), Catch::Contains("take"));
  }
  mg::WalkOptions o;
  o.take.lean = 10;
  o.take.swing_gain = 1.4;
  mg::Walk walk;
  CHECK(walker.generate(circle(2, 16), w.data(), o, &walk).ok());
}

// walk_to_json writes "%.4f" through std::to_chars: the same bytes as snprintf.
TEST_CASE("walk: JSON positions are printf's %.4f byte for byte", "[walk]") {
  Loaded l = load("models/tiny.safetensors");
  mg::Walker walker;
  REQUIRE(walker.init(l.model, mg::Backend::Portable).ok());
  std::vector<float> w = l.model.style_mean_w[0];
  mg::Walk walk;
  mg::WalkOptions raw;
  raw.foot_cleanup = false;  // the frames exported as they are
  REQUIRE(walker.generate(circle(2, 16), w.data(), raw, &walk).ok());
  walk.positions[0] = {-0.00004, 0.00005, 123456.78905};  // rounding and sign edge cases
  walk.positions[1] = {-0.0, 1e-9, -999.99995};
  std::string ref = "\"positions\":[";
  char buf[64];
  for (size_t i = 0; i < walk.positions.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4f,%.4f,%.4f", i ? "," : "", walk.positions[i].x, walk.positions[i].y, walk.positions[i].z);
    ref += buf;
  }
  ref += "]";
  mg::WalkFrames frames;
  REQUIRE(mg::walk_resample(walk, l.model.skeleton, walk.fps, &frames).ok());  // at the generated rate: the frames as they are
  CHECK(mg::walk_to_json(frames, l.model.skeleton).find(ref) != std::string::npos);
}

// A synthetic walk in the path frame: the trunk upright, both arms swinging
// +-20 degrees about hanging, the left one (in a second run) held up
// overhead and swinging across straight up, where its forward angle crosses
// +-pi.
namespace {
std::vector<mg::Vec3> arms_pose(const mg::Skeleton& s, int T, bool raised) {
  const int J = s.size();
  std::vector<mg::Vec3> L(static_cast<size_t>(T) * J);
  for (int f = 0; f < T; ++f) {
    mg::Vec3* P = &L[static_cast<size_t>(f) * J];
    for (int j = 0; j < J; ++j) P[j] = j == 0 ? mg::Vec3{0, 1, 0} : P[s.parents[j]] + s.rest_dir[j] * 0.15;  // (canonical.tsv has directions only)
    const double a = 20 * mg::kPi / 180 * std::sin(2 * mg::kPi * f / 15.0);
    for (int k = 0; k < 2; ++k) {
      const std::string side = k ? "Right" : "Left";
      const int arm = s.find(side + "Arm"), fore = s.find(side + "ForeArm"), hand = s.find(side + "Hand");
      const double up = raised && k == 0 ? mg::kPi : 0, b = (k ? -a : a) + up;  // forward angle from straight down
      const mg::Vec3 dir{0, -std::cos(b), std::sin(b)};
      P[fore] = P[arm] + dir * 0.28;
      P[hand] = P[fore] + dir * 0.25;
    }
  }
  return L;
}
}  // namespace

TEST_CASE("walk: a take's lean and arm swing turn whole sub-chains, bones kept", "[walk][take]") {
  const mg::Skeleton s = canonical_skeleton();
  const int J = s.size(), T = 60;
  const std::vector<mg::Vec3> L0 = arms_pose(s, T, false);
  mg::GaitJoints gj = mg::gait_joints(s);
  auto measure = [&](const std::vector<mg::Vec3>& L) {
    std::vector<mg::Vec3> world(L);  // walking along +z at 1.2 m/s: the path frame turned into the world by a shift
    for (size_t i = 0; i < world.size(); ++i) world[i].z += 0.08 * static_cast<double>(i / J);
    return mg::gait_measure(s, world.data(), T, 15, 0);
  };
  auto bones_kept = [&](const std::vector<mg::Vec3>& L) {
    double worst = 0;
    for (int f = 0; f < T; ++f)
      for (int j = 1; j < J; ++j) {
        const double a = mg::norm(L[f * J + j] - L[f * J + s.parents[j]]), b = mg::norm(L0[f * J + j] - L0[f * J + s.parents[j]]);
        worst = std::max(worst, std::fabs(a - b));
      }
    return worst;
  };
  mg::TakeVariation none;
  std::vector<mg::Vec3> L = L0;
  mg::walk_take_variation(s, none, 15, T, L.data());
  CHECK(bones_kept(L) == 0);
  CHECK(mg::norm(L[5 * J + gj.hand[0]] - L0[5 * J + gj.hand[0]]) == 0);

  mg::TakeVariation lean;
  lean.lean = 6;
  L = L0;
  mg::walk_take_variation(s, lean, 15, T, L.data());
  CHECK(bones_kept(L) < 1e-9);
  CHECK(measure(L).lean - measure(L0).lean == Approx(6).margin(1e-6));
  for (int leg : {gj.hip[0], gj.knee[0], gj.toe[1]}) CHECK(mg::norm(L[7 * J + leg] - L0[7 * J + leg]) < 1e-12);  // legs untouched

  for (double gain : {0.3, 1.5}) {
    mg::TakeVariation sw;
    sw.swing_gain = gain;
    L = L0;
    mg::walk_take_variation(s, sw, 15, T, L.data());
    CHECK(bones_kept(L) < 1e-9);
    // The hands' fore-aft range about the hips (gait's arm swing) scales by the gain.
    CHECK(measure(L).arm_swing / measure(L0).arm_swing == Approx(gain).epsilon(0.12));  // one secant step
  }

  // An arm held overhead: its angle crosses +-pi every half swing; the turn
  // must follow the swing, not jump by 2 pi x (gain - 1).
  const std::vector<mg::Vec3> R0 = arms_pose(s, T, true);
  mg::TakeVariation sw;
  sw.swing_gain = 1.5;
  std::vector<mg::Vec3> R = R0;
  mg::walk_take_variation(s, sw, 15, T, R.data());
  double step = 0;
  for (int f = 1; f < T; ++f) {
    const mg::Vec3 h = R[f * J + gj.hand[0]], h0 = R[(f - 1) * J + gj.hand[0]];
    CHECK(std::isfinite(h.x + h.y + h.z));
    step = std::max(step, mg::norm(h - h0));
  }
  CHECK(step < 0.15);  // the raw hand moves at most 0.11 m per frame; x 1.5
}

// A hand that flicks (one frame of the forearm turned 60 degrees: 150 m/s^2
// at 15 fps; real takes' hands stay under 64) is eased, bones kept; an arm
// that swings as real ones do is left alone.
TEST_CASE("walk: foot cleanup eases an arm's flick, bone lengths kept", "[walk]") {
  const mg::Skeleton s = canonical_skeleton();
  mg::Walk w;
  w.frames = 30;
  w.joints = s.size();
  w.fps = 15;
  w.positions = arms_pose(s, w.frames, false);
  const int J = w.joints, arm = s.find("RightArm"), fore = s.find("RightForeArm"), hand = s.find("RightHand"), lhand = s.find("LeftHand");
  auto P = [&](mg::Walk& v, int f, int j) -> mg::Vec3& { return v.positions[static_cast<size_t>(f) * J + j]; };
  {  // the flick: the forearm turned forward about the elbow at frame 15
    const mg::Vec3 d = P(w, 15, hand) - P(w, 15, fore);
    const double a = 60 * mg::kPi / 180, c = std::cos(a), sn = std::sin(a);
    P(w, 15, hand) = P(w, 15, fore) + mg::Vec3{d.x, d.y * c - d.z * sn, d.y * sn + d.z * c};
  }
  auto peak = [&](mg::Walk& v, int j) {
    double m = 0;
    for (int f = 1; f + 1 < v.frames; ++f) m = std::max(m, mg::norm(P(v, f + 1, j) - P(v, f, j) * 2 + P(v, f - 1, j)) * v.fps * v.fps);
    return m;
  };
  mg::Walk before = w;
  mg::walk_foot_cleanup(s, mg::WalkOptions(), &w);
  INFO("right hand peak " << peak(before, hand) << " -> " << peak(w, hand) << " m/s^2, left " << peak(before, lhand) << " -> " << peak(w, lhand));
  CHECK(peak(before, hand) > 100);
  CHECK(peak(w, hand) < 0.5 * peak(before, hand));
  CHECK(peak(w, lhand) == Approx(peak(before, lhand)).margin(1e-9));  // a real swing: untouched
  for (int f = 0; f < w.frames; ++f) {
    CAPTURE(f);
    CHECK(mg::norm(P(w, f, fore) - P(w, f, arm)) == Approx(0.28).margin(1e-9));
    CHECK(mg::norm(P(w, f, hand) - P(w, f, fore)) == Approx(0.25).margin(1e-9));
    if (f < 11 || f > 19) {  // away from the flick, as it was (the body moved down as a whole)
      const mg::Vec3 a = P(w, f, hand) - P(w, f, 0), b = P(before, f, hand) - P(before, f, 0);
      CHECK(mg::norm(a - b) < 1e-9);
    }
  }
}
