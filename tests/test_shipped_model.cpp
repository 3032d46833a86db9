// Tests of the shipped models (models/default.safetensors and models/wide.safetensors, F16).
#include <catch2/catch.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <tuple>

#include "curve.h"
#include "gait.h"
#include "gait_eval.h"
#include "skeleton.h"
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
const Shipped& shipped(const std::string& name = "default") {
  static std::map<std::string, Shipped> all;
  Shipped& s = all[name];
  if (s.bytes.empty()) {
    s.bytes = read_src("models/" + name + ".safetensors");
    mg::Status st = mg::model_load(reinterpret_cast<const uint8_t*>(s.bytes.data()), s.bytes.size(), &s.model);
    INFO(name << ": " << st.message());
    REQUIRE(st.ok());
  }
  return s;
}
// One of mg eval's drawn paths by name.
mg::DrawnPath drawn_path(const std::string& name) {
  const std::vector<mg::DrawnPath> paths = mg::drawn_paths();
  const auto it = std::find_if(paths.begin(), paths.end(), [&](const mg::DrawnPath& p) { return p.name == name; });
  REQUIRE(it != paths.end());
  return *it;
}
// The canonical skeleton and the Bandai-Namco joint map, for reading real takes.
struct Retarget {
  mg::Skeleton canon;
  mg::JointMap map;
};
const Retarget& bandai() {
  static Retarget r;
  if (r.canon.size() == 0) {
    REQUIRE(mg::skeleton_parse(read_src("data/skeletons/canonical.tsv"), &r.canon).ok());
    REQUIRE(mg::jointmap_parse(read_src("data/skeletons/bandai.tsv"), r.canon, &r.map).ok());
  }
  return r;
}
// A shipped model's walker, for mg eval's drawn walks (speed 0: the style's natural speed).
struct DrawnWalks {
  const mg::Model& m;
  mg::Walker walker;
  explicit DrawnWalks(const std::string& model = "default") : m(shipped(model).model) { REQUIRE(walker.init(m).ok()); }
  std::vector<float> mix(const std::string& style) const {
    std::vector<float> x;
    REQUIRE(mg::style_parse(m, style, &x).ok());
    return x;
  }
  // The gait metadata of one style.
  const mg::GaitStyle& gait(const std::string& style) const {
    const std::vector<float> x = mix(style);
    return m.gait[static_cast<size_t>(std::max_element(x.begin(), x.end()) - x.begin())];
  }
  mg::DrawnWalk walk(const std::string& style, const std::string& path, double speed, uint32_t seed = 1) {
    mg::DrawnWalk d;
    REQUIRE(mg::drawn_walk(m, walker, drawn_path(path), mg::StyleSpec{mix(style)}, speed, seed, &d).ok());
    return d;
  }
};
}  // namespace

TEST_CASE("shipped model: metadata says what it is, its licence and its styles' sources", "[shipped]") {
  for (const auto& [name, styles] : {std::pair<std::string, size_t>{"default", 16}, {"wide", 24}}) {
    INFO(name);
    const mg::Model& m = shipped(name).model;
    CHECK(m.config.name == name);
    CHECK(m.styles.size() == styles);
    CHECK(m.f16);
    CHECK(m.license.find("CC BY-NC 4.0") != std::string::npos);
    CHECK(m.license.find("non-commercial") != std::string::npos);
    CHECK(shipped(name).bytes.size() <= 2u * 1024 * 1024);
    REQUIRE(m.style_sources.size() == styles);
    REQUIRE(m.gait.size() == styles);
    for (size_t s = 0; s < styles; ++s) CHECK(m.style_sources[s].find("bandai-namco") + m.style_sources[s].find("xia") + m.style_sources[s].find("cmu") != 3 * std::string::npos);
  }
  // The wide model's label map: Xia's neutral is normal, CMU 142's happy joins Bandai's.
  const mg::Model& w = shipped("wide").model;
  CHECK(w.style_sources[w.style_index("normal")].find("xia (neutral)") != std::string::npos);
  CHECK(w.style_sources[w.style_index("happy")].find("cmu142-stylelearning (happy)") != std::string::npos);
  CHECK(w.license.find("mocap.cs.cmu.edu") != std::string::npos);
}

// F16 weights against the trainer's F32 outputs: the documented tolerance is
// 1e-2 of the output range (F16 keeps 11 significant bits).
TEST_CASE("shipped model: both backends match the golden vectors within the F16 tolerance", "[shipped][golden]") {
  for (const std::string name : {"default", "wide"}) {
    INFO(name);
    const mg::Model& m = shipped(name).model;
    std::string gb = read_src("models/" + name + ".golden.safetensors");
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
        REQUIRE(gen.forward(f.data(), static_cast<int>(f.size() / m.config.input_rows()), w.data()).ok());
        double scale = 0, worst = 0;
        for (float r : ref) scale = std::max(scale, static_cast<double>(std::fabs(r)));
        for (size_t i = 0; i < ref.size(); ++i) worst = std::max(worst, std::fabs(gen.output()[i] - ref[i]) / scale);
        INFO(mg::backend_name(b) << " " << c << " max error / range " << worst);
        CHECK(worst <= 1e-2);
      }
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

// What a user sees on the path drawn most: a straight line. Real takes of two
// styles (from data/, measured with the same code), then the shipped model
// on a 12 m line at the take's speed and 1.3 times faster: cadence within
// 25 % of the take's (rising with speed), no repetition at the network's
// time multiple, planted feet (height-only contact) in the 30 fps export.
TEST_CASE("shipped model: straight lines walk with the real style's cadence, no loop, planted feet", "[shipped][gait]") {
  const mg::Model& m = shipped().model;
  const mg::Skeleton& canon = bandai().canon;
  const mg::JointMap& map = bandai().map;
  mg::Walker walker;
  REQUIRE(walker.init(m).ok());
  const int lag = m.config.time_multiple();
  for (const auto& take : {std::pair<const char*, const char*>{"normal", "data/bandai-namco-2/dataset-2_walk_normal_001.bvh"},
                           std::pair<const char*, const char*>{"old", "data/bandai-namco-2/dataset-2_walk_elderly_001.bvh"}}) {
    mg::Bvh bvh;
    REQUIRE(mg::bvh_parse(read_src(take.second), &bvh).ok());
    mg::Motion mo;
    REQUIRE(mg::motion_from_bvh(bvh, canon, map, &mo).ok());
    mg::Motion rs = mg::motion_resample(mo, mo.fps, m.config.fps);
    const mg::GaitMeasures real = mg::gait_measure(canon, rs.positions.data(), rs.num_frames, rs.fps, lag);
    INFO(take.first << ": real take " << real.speed << " m/s, " << real.cadence << " steps/s, " << real.steps << " steps");
    REQUIRE(real.steps >= 6);
    double prev_cadence = 0;
    for (double factor : {1.0, 1.3}) {
      const double v = real.speed * factor;
      std::vector<double> xz = {0, 0, 0, 12};
      mg::CurveOptions co;
      co.speed = v;
      co.fps = m.config.fps;
      mg::CurveSamples c;
      REQUIRE(mg::curve_resample(xz.data(), 2, co, &c).ok());
      std::vector<float> mix, w(m.config.style_dim);
      REQUIRE(mg::style_parse(m, take.first, &mix).ok());
      mg::style_w(walker.generator(), m, mix, 1, 1.0f, w.data());
      mg::WalkOptions wo;
      mg::style_gait(m, mix, 1, 1.0f, &wo.gait);
      mg::Walk walk;
      REQUIRE(walker.generate(c, w.data(), wo, &walk).ok());
      mg::WalkFrames f30;
      REQUIRE(mg::walk_resample(walk, m.skeleton, 30, &f30).ok());
      const mg::GaitMeasures g15 = mg::gait_measure(m.skeleton, walk.positions.data(), walk.frames, walk.fps, lag);
      const mg::GaitMeasures g30 = mg::gait_measure(m.skeleton, f30.positions.data(), f30.frames, f30.fps, 2 * lag);
      // The real cadence at the faster speed: cadence ~ speed^0.2 .. speed^1 covers what walking data shows.
      const double lo = real.cadence * std::pow(factor, 0.2) * 0.75, hi = real.cadence * std::pow(factor, 1.0) * 1.25;
      INFO("at " << v << " m/s: cadence " << g30.cadence << " steps/s (want " << lo << " .. " << hi << "), repetition at " << lag
                 << " frames " << g15.repetition << " cm, contact toe speed " << g30.contact_speed << " cm/s, toes still "
                 << g30.toe_still << ", knee range " << g30.knee_range << " (real " << real.knee_range << "), penetration "
                 << g30.penetration << " cm (real " << real.penetration << ")");
      CHECK(g30.steps >= 6);
      CHECK(g30.cadence >= lo);
      CHECK(g30.cadence <= hi);
      CHECK(g30.cadence > prev_cadence);
      CHECK(g15.repetition >= 2.0);
      CHECK(g30.contact_speed <= 15.0);
      CHECK(g30.spike_frames == 0);
      CHECK(g30.penetration <= real.penetration);  // toes never below the floor at 30 fps (the spline used to dip them)
      // Knee flexion grows with speed (mg eval fits the exponent within styles: 0.18).
      CHECK(g30.knee_range >= 0.7 * real.knee_range * std::pow(factor, 0.18));
      prev_cadence = g30.cadence;
    }
  }
}

namespace {
// The sample standard deviation and the mean.
double sd(const std::vector<double>& v) {
  double m = 0, q = 0;
  for (double x : v) m += x;
  m /= v.size();
  for (double x : v) q += (x - m) * (x - m);
  return v.size() > 1 ? std::sqrt(q / (v.size() - 1)) : 0;
}
double mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  return m / v.size();
}
// A 12 m straight line in a style at its natural speed, set up as mg generate
// and the page do (the seed's gait plan, w track and take).
struct LineWalk {
  mg::CurveSamples curve;
  std::vector<float> w;
  mg::WalkOptions options;
};
LineWalk line_walk(const mg::Model& m, mg::Walker& walker, const std::vector<float>& mix, uint32_t seed) {
  LineWalk l;
  REQUIRE(mg::style_gait(m, mix, seed, 1.0f, &l.options.gait));
  const std::vector<double> xz = {0, 0, 0, 12};
  mg::CurveOptions co;
  co.speed = l.options.gait.gait.speed;
  co.fps = m.config.fps;
  REQUIRE(mg::curve_resample(xz.data(), 2, co, &l.curve).ok());
  mg::style_walk(walker.generator(), m, mg::StyleSpec{mix}, seed, 1.0f, l.curve.num_frames(), &l.w, &l.options);
  return l;
}

// A seed's line walk and the same walk without its take's arm swing gain
// (walks[1]); gain: the take's.
std::array<mg::Walk, 2> with_and_without_arm_gain(mg::Walker& walker, const mg::Model& m, const std::vector<float>& mix, uint32_t seed, double* gain) {
  std::array<mg::Walk, 2> walks;
  for (int pass = 0; pass < 2; ++pass) {
    LineWalk l = line_walk(m, walker, mix, seed);
    *gain = l.options.take.swing_gain;
    if (pass == 1) l.options.take.swing_gain = 1;
    REQUIRE(walker.generate(l.curve, l.w.data(), l.options, &walks[pass]).ok());
  }
  return walks;
}
}  // namespace

TEST_CASE("shipped model: strides and seeds vary like real steps and takes", "[shipped][gait]") {
  const mg::Model& m = shipped().model;
  const mg::Skeleton& canon = bandai().canon;
  const mg::JointMap& map = bandai().map;
  mg::Walker walker;
  REQUIRE(walker.init(m).ok());
  const std::string manifest = read_src("data/manifest.tsv");
  for (const char* style : {"normal", "old", "tired", "masculine"}) {
    // The real straight takes of the style (Bandai-Namco "walk" clips).
    std::vector<double> lean_r, arm_r, rep_r;
    size_t pos = 0;
    while (pos < manifest.size()) {
      size_t e = manifest.find('\n', pos);
      if (e == std::string::npos) e = manifest.size();
      const std::string line = manifest.substr(pos, e - pos);
      pos = e + 1;
      const size_t t1 = line.find('\t'), t2 = line.find('\t', t1 + 1);
      if (line.empty() || line[0] == '#' || t1 == std::string::npos || t2 == std::string::npos) continue;
      const std::string file = line.substr(0, t1);
      if (line.substr(t1 + 1, t2 - t1 - 1) != style || file.find("_walk_") == std::string::npos) continue;
      mg::Bvh bvh;
      REQUIRE(mg::bvh_parse(read_src("data/" + file), &bvh).ok());
      mg::Motion mo;
      REQUIRE(mg::motion_from_bvh(bvh, canon, map, &mo).ok());
      mg::Motion rs = mg::motion_resample(mo, mo.fps, m.config.fps);
      const mg::GaitMeasures g = mg::gait_measure(canon, rs.positions.data(), rs.num_frames, rs.fps, 8);
      lean_r.push_back(g.lean);
      arm_r.push_back(g.arm_swing);
      rep_r.push_back(g.closest_repetition);
    }
    REQUIRE(lean_r.size() >= 5);
    std::vector<double> lean_g, arm_g, rep_g;
    std::vector<float> mix;
    REQUIRE(mg::style_parse(m, style, &mix).ok());
    for (uint32_t seed = 1; seed <= 10; ++seed) {
      const LineWalk l = line_walk(m, walker, mix, seed);
      mg::Walk walk;
      REQUIRE(walker.generate(l.curve, l.w.data(), l.options, &walk).ok());
      const mg::GaitMeasures g = mg::gait_measure(m.skeleton, walk.positions.data(), walk.frames, walk.fps, 8);
      lean_g.push_back(g.lean);
      arm_g.push_back(g.arm_swing);
      rep_g.push_back(g.closest_repetition);
    }
    INFO(style << ": lean sd " << sd(lean_g) << " over seeds, " << sd(lean_r) << " over " << lean_r.size() << " real takes; arm swing sd "
               << sd(arm_g) << " / " << sd(arm_r) << " cm; closest self-repetition " << mean(rep_g) << " / " << mean(rep_r) << " cm");
    // The issue asks 0.5 x (over 10 seeds: 5 gave chance passes and failures). The network alone reached
    // lean 0.40 x for old, 0.25 x for tired and 0.18 x for masculine, arm swing 0.21 x for tired.
    CHECK(sd(lean_g) >= 0.5 * sd(lean_r));
    CHECK(sd(arm_g) >= 0.5 * sd(arm_r));
    // Strides differ as real ones do: no metronome (one w per walk: old 0.74). normal and old reach 0.9 x;
    // tired 0.78 x: mg eval's bar, 0.7 x, for the others.
    const bool first = std::string(style) == "normal" || std::string(style) == "old";
    CHECK(mean(rep_g) >= (first ? 0.9 : 0.7) * mean(rep_r));
  }
}

// Walks of mg eval's drawn paths where a fast-swinging toe under a low
// ankle was pitched out of the floor frame by frame, jerking past 100 m/s^2
// (1 frame each): a bent knee now lifts the leg instead.
TEST_CASE("shipped model: fast swings without a spike (skimming the floor or ending in a snap)", "[shipped][walk]") {
  // The default model's last two: a fast swing that snapped forward at its
  // end, and a short one the toe locks' blends sharpened (re-timed). The
  // wide model's: a swing whose export-rate clearance lift, pitched or
  // lifted, would have spiked (lowered instead).
  for (const auto& [model, style, p, speed, seed] :
       {std::tuple<const char*, const char*, const char*, double, uint32_t>{"default", "active", "circle", 1.8, 1},
        {"default", "active", "corners", 0, 1},
        {"default", "normal", "line", 1.8, 1},
        {"default", "angry", "corners", 0, 1},
        {"wide", "active", "circle", 0, 2}}) {
    const mg::DrawnWalk d = DrawnWalks(model).walk(style, p, speed, seed);
    INFO(model << ": " << style << ", " << p << " at " << d.speed << " m/s, seed " << seed);
    CHECK(d.g30.spike_frames == 0);
    CHECK(d.g30.penetration < 0.005);  // cm: never into the floor either
  }
}

TEST_CASE("shipped model: a slow style walked fast plants its feet: steps no longer than the data's", "[shipped][gait]") {
  DrawnWalks walks;
  for (const char* style : {"sad", "proud", "not-confident"}) {
    mg::GaitPlan plan;
    REQUIRE(mg::style_gait(walks.m, walks.mix(style), 1, 1.0f, &plan));
    for (double v : {1.4, 1.8}) {
      const mg::DrawnWalk d = walks.walk(style, "line", v);
      // Unbounded, the plan stepped 1.0 m (sad) and the network held both toes
      // up: the lower toe's median height was 0.94 and 1.19 cm (real takes
      // 0.01-0.06). Bounded, the support toe still slid 1-3 cm up while the
      // other foot swung: 0.22-0.43 cm, until it was held down (kSupportTail).
      INFO(style << " at " << v << " m/s: " << d.g30.cadence << " steps/s, toe float " << d.g30.float_height << " cm, longest step " << plan.max_step << " m");
      CHECK(plan.max_step < 0.9);
      CHECK(v / mg::gait_plan_cadence(plan, v) <= plan.max_step + 1e-9);
      CHECK(d.g30.cadence >= 0.85 * v / plan.max_step);
      CHECK(d.g30.float_height < 0.15);
      CHECK(d.g30.contact_speed <= 15.0);
      CHECK(d.g30.spike_frames == 0);
    }
  }
}

// Fast walks dragged their swinging toes along the floor (toes at 0 cm
// moving at up to 8 m/s: 4.2 % of the 30 fps frames of mg eval's drawn walks
// in which a toe moves faster than 1 m/s; the real takes 0.4 %); the
// cleanup now keeps a fast toe off the floor (walk_legs.cpp, swing_clearance).
TEST_CASE("shipped model: fast walks keep their swinging toes off the floor", "[shipped][gait]") {
  DrawnWalks walks;
  const struct {
    const char *style, *path;
    double speed;  // 0: natural
  } cases[] = {{"angry", "corners", 0}, {"active", "circle", 1.8}, {"happy", "circle", 1.8}, {"normal", "line", 1.8}};
  for (const auto& k : cases) {
    const mg::DrawnWalk d = walks.walk(k.style, k.path, k.speed);
    INFO(k.style << " on the " << k.path << " at " << d.speed << " m/s: toe scuff " << d.g30.scuff << " %, contact toe speed " << d.g30.contact_speed
                 << " cm/s, " << d.g30.spike_frames << " spike frames");
    CHECK(d.g30.scuff <= 0.4);
    CHECK(d.g30.contact_speed <= 15.0);
    CHECK(d.g30.spike_frames == 0);
  }
}

// The network's swinging toes skimmed the floor in styles whose real swings
// stay higher (active on the line at its natural speed: of the 30 fps frames
// a toe moves faster than 1 m/s, the lowest 5 % under 0.9 cm; its takes' 2.9
// cm). The model stores each style's real figure (GaitStyle::swing_clear)
// and the cleanup keeps fast toes that high at the generated rate (half of
// it again on the export's spline, whose frames between lie lower: 1.9-2.4
// cm at 30 fps for these three).
TEST_CASE("shipped model: swinging toes clear the floor as high as the style's real ones", "[shipped][gait]") {
  DrawnWalks walks;
  const mg::Model& m = walks.m;
  for (const char* style : {"active", "feminine", "youthful"}) {
    const double real = walks.gait(style).swing_clear;
    CHECK(real >= 0.02);  // the metadata holds it (2.8-2.9 cm)
    const mg::DrawnWalk d = walks.walk(style, "line", 0);
    mg::WalkFrames f30;
    REQUIRE(mg::walk_resample(d.walk, m.skeleton, 30, &f30).ok());
    std::vector<double> h;
    mg::gait_swing_heights(m.skeleton, f30.positions.data(), f30.frames, 30, &h);
    REQUIRE(h.size() > 20);
    std::sort(h.begin(), h.end());
    INFO(style << ": fast toes' 5th percentile height " << 100 * h[h.size() / 20] << " cm, real " << 100 * real << " cm; contact toe speed "
               << d.g30.contact_speed << " cm/s, " << d.g30.spike_frames << " spike frames");
    CHECK(h[h.size() / 20] >= 0.6 * real);
    CHECK(d.g30.contact_speed <= 15.0);
    CHECK(d.g30.spike_frames == 0);
  }
}

// The network's swings stayed lower than the style's real ones (a foot
// skimming the floor): of the toe frames faster than 2 m/s, 19-26 % under 3
// cm for active, feminine and youthful (real 3-8 %); the cleanup now raises
// them to the style's swing height (walk_legs.cpp, swing_raise).
TEST_CASE("shipped model: swings go as high as the style's real ones", "[shipped][gait]") {
  for (const char* model : {"default", "wide"}) {
    DrawnWalks walks(model);
    for (const char* style : {"active", "feminine", "youthful"})
      for (const char* path : {"line", "circle"}) {
        const double real = 100 * walks.gait(style).swing_height;
        CHECK(real >= 3);  // the metadata holds it (3.7-4.8 cm)
        const mg::DrawnWalk d = walks.walk(style, path, 0);
        INFO(model << " " << style << " on the " << path << ": swing height " << d.g30.swing_height << " cm, real " << real << " cm; "
                   << d.g30.spike_frames << " spike frames, hover " << d.g30.hover << " %");
        CHECK(d.g30.swing_height >= 0.95 * real);
        CHECK(d.g30.spike_frames == 0);
      }
  }
}

// Marching lifts its knees (real swings 24.5 cm): the wide model's seed 3
// swung 17-19 cm with the knee's range at 91-94 degrees (0.7 x real: 94.9),
// while the swing raise stopped at 5 cm; it may now go to a third of the
// style's swing height (walk_legs.cpp, swing_raise).
TEST_CASE("shipped model: high-knee swings are raised to the style's height", "[shipped][gait]") {
  DrawnWalks walks("wide");
  const double real = 100 * walks.gait("marching").swing_height;
  REQUIRE(real > 20);
  for (const char* path : {"line", "circle"}) {
    const mg::DrawnWalk d = walks.walk("marching", path, 0, 3);
    INFO("wide marching, seed 3, on the " << path << ": swing height " << d.g30.swing_height << " cm (real " << real << "), knee range "
                                          << d.g30.knee_range << " degrees; " << d.g30.spike_frames << " spike frames");
    CHECK(d.g30.swing_height >= 0.9 * real);
    CHECK(d.g30.knee_range >= 97);
    CHECK(d.g30.spike_frames == 0);
  }
}

// A slow style walked fast skimmed the floor: the wide model's not-confident
// (natural speed 0.46 m/s, swings 1.9 cm) at 1.8 m/s had its toes 1.4-2.4 cm
// up at 4-5 m/s for most of each swing, a median contact toe speed of 63
// cm/s (old: 19); the export now raises swings to the style's height at
// the walk's speed (gait.h, gait_swing_height).
TEST_CASE("shipped model: a slow style walked fast lifts its swings off the floor", "[shipped][gait]") {
  DrawnWalks walks("wide");
  for (const char* style : {"not-confident", "old"})
    for (const char* path : {"line", "circle"}) {
      const mg::DrawnWalk d = walks.walk(style, path, 1.8);
      INFO("wide " << style << " on the " << path << " at 1.8 m/s: contact toe speed " << d.g30.contact_speed << " cm/s, swing height "
                   << d.g30.swing_height << " cm; " << d.g30.spike_frames << " spike frames");
      CHECK(d.g30.contact_speed <= 15.0);
      CHECK(d.g30.spike_frames == 0);
    }
}

// The exported walks' heels dipped through the floor at landings (ankles
// 1.4 cm under any real take's, the median over mg eval's walks); the
// export now keeps an ankle over a slow toe at its style's real 1st
// percentile (walk_legs.cpp, heels_above_floor), and lifts a swinging leg whose
// ankle passes lower.
TEST_CASE("shipped model: heels stay above the floor at landings and in swings", "[shipped][gait]") {
  DrawnWalks walks;
  for (const char* style : {"active", "angry", "chimpira", "feminine", "giant"})
    for (const char* path : {"line", "circle"}) {
      const double real = 100 * walks.gait(style).ankle_floor;
      CHECK(real >= 6);  // the metadata holds it (7.0-7.5 cm)
      const mg::DrawnWalk d = walks.walk(style, path, 0);
      INFO(style << " on the " << path << ": ankle 1st percentile " << d.g30.ankle_low << " cm, real " << real << " cm; " << d.g30.spike_frames
                 << " spike frames");
      CHECK(d.g30.ankle_low >= real - 0.1);
      CHECK(d.g30.spike_frames == 0);
      mg::WalkFrames f15;  // a BVH at the generated rate gets the same fixes
      REQUIRE(mg::walk_resample(d.walk, walks.m.skeleton, d.walk.fps, &f15).ok());
      const mg::GaitMeasures g15 = mg::gait_measure(walks.m.skeleton, f15.positions.data(), f15.frames, f15.fps, 0);
      INFO("at " << f15.fps << " fps: ankle 1st percentile " << g15.ankle_low << " cm, " << g15.spike_frames << " spike frames");
      CHECK(g15.ankle_low >= real - 0.1);
      CHECK(g15.spike_frames == 0);
    }
  // In a swing the foot passed the floor flat and low (old, masculine, giant: 6.2-7.2 cm, real 7.5).
  const struct {
    const char *style, *path;
  } swings[] = {{"old", "line"}, {"old", "circle"}, {"masculine", "line"}, {"giant", "circle"}};
  for (const auto& k : swings) {
    const double real = 100 * walks.gait(k.style).ankle_floor;
    const mg::DrawnWalk d = walks.walk(k.style, k.path, k.style[0] == 'm' ? 1.4 : 1.0);
    INFO(k.style << " on the " << k.path << " at " << d.speed << " m/s: ankle 1st percentile " << d.g30.ankle_low << " cm, real " << real << " cm");
    CHECK(d.g30.ankle_low >= real - 0.1);
    CHECK(d.g30.spike_frames == 0);
  }
}

// A leg the cleanup lifted with its knee near straight could bend the knee
// sideways (the IK's bend plane taken from a knee a few millimetres off
// the hip-ankle line), and the heel fix, guarded against such jumps, then
// left the heel through the floor: not-confident's ankles at 5.5-5.8 cm on
// the line and the circle (real 7.5), musical's at 6.1 at 1.8 m/s. Such a
// knee now bends toward the foot's forward direction (walk_legs.cpp, two_bone_ik).
TEST_CASE("shipped model: lifted near-straight legs bend forward, and the heels stay up", "[shipped][gait]") {
  DrawnWalks walks;
  const struct {
    const char *style, *path;
    double speed;
  } cases[] = {{"not-confident", "line", 0}, {"not-confident", "circle", 0}, {"musical", "line", 1.8}};
  for (const auto& k : cases) {
    const double real = 100 * walks.gait(k.style).ankle_floor;
    const mg::DrawnWalk d = walks.walk(k.style, k.path, k.speed);
    INFO(k.style << " on the " << k.path << " at " << d.speed << " m/s: ankle 1st percentile " << d.g30.ankle_low << " cm, real " << real << " cm; "
                 << d.g30.spike_frames << " spike frames");
    CHECK(d.g30.ankle_low >= real - 0.1);
    CHECK(d.g30.spike_frames == 0);
  }
}

// A fast walk's stance leg, stretched by the network past its bones'
// length, held its toe 3-7 cm up on the rigid skeleton with no foot on the
// floor: the wide model's toe float (the lower toe's median height) was
// 0.24-0.40 cm for not-confident at 1.8 m/s (its real takes' largest:
// 0.001) and 0.63-0.98 for clumsy at 1.4-1.8 (0.525). The support foot now
// turns down about the ankle to the floor (walk_legs.cpp, lower_toe): 0, 0.12-0.45.
TEST_CASE("shipped model: in a fast walk one toe is always down", "[shipped][gait]") {
  DrawnWalks walks("wide");
  const struct {
    const char* style;
    double speed, most;  // most: the float allowed, cm (the style's real takes' largest)
  } cases[] = {{"not-confident", 1.8, 0.01}, {"clumsy", 1.4, 0.525}, {"clumsy", 1.8, 0.525}};
  for (const auto& k : cases)
    for (const char* path : {"line", "circle"}) {
      const mg::DrawnWalk d = walks.walk(k.style, path, k.speed);
      INFO("wide " << k.style << " on the " << path << " at " << d.speed << " m/s: toe float " << d.g30.float_height << " cm, contact toe speed "
                   << d.g30.contact_speed << " cm/s, " << d.g30.spike_frames << " spike frames");
      CHECK(d.g30.float_height <= k.most);
      CHECK(d.g30.contact_speed <= 15.0);
      CHECK(d.g30.spike_frames == 0);
    }
}

// The lock's blend out of a contact pulls the lifting toe back toward its
// anchor; over half of a fast walk's short swing it held the knee straighter:
// sad at 1.8 m/s, knee range 49.8 / 48.7 degrees on the line / circle (mg
// eval's bar, 0.7 x the real style's at that speed: 48.8). It now blends out
// over at most a third of the gap (walk_cleanup.cpp, walk_foot_cleanup): 52.4 / 52.7.
TEST_CASE("shipped model: a slow style walked fast bends its knees in the swing", "[shipped][gait]") {
  DrawnWalks walks;
  for (const char* path : {"line", "circle"}) {
    const mg::DrawnWalk d = walks.walk("sad", path, 1.8);
    INFO("sad on the " << path << " at 1.8 m/s: knee range " << d.g30.knee_range << " degrees, contact toe speed " << d.g30.contact_speed
                       << " cm/s, " << d.g30.spike_frames << " spike frames");
    CHECK(d.g30.knee_range >= 51.0);
    CHECK(d.g30.contact_speed <= 15.0);
    CHECK(d.g30.spike_frames == 0);
  }
}

// Frame-rate augmentation plays a take faster in the same poses, so past a
// style's fastest take the network keeps its knee range flat: the wide
// model's sad (fastest take 0.60 m/s, trained up to 0.90) swung its knees
// 57-58 degrees at 0.6-1.8 m/s, and at 1.8 m/s fell under mg eval's bar,
// 0.7 x the real style's range at that speed (80.9 degrees: 56.6), on the
// line and the circle: 56.0 / 53.2. Swinging knees now bend as the real
// takes' range grows with speed past the fastest seen (gait.h,
// gait_knee_gain; walk_cleanup.cpp, bend_swing_knees).
TEST_CASE("shipped model: a slow style walked past its fastest take bends its knees as real ones do", "[shipped][gait]") {
  DrawnWalks walks("wide");
  CHECK(walks.gait("sad").speed_top == Approx(0.9).margin(0.05));
  CHECK(walks.gait("sad").knee_exponent == Approx(0.31).margin(0.05));
  mg::Model flat = walks.m;  // the same network, the fastest seen not known
  for (mg::GaitStyle& g : flat.gait) g.speed_top = 0;
  mg::Walker flat_walker;
  REQUIRE(flat_walker.init(flat).ok());
  auto flat_walk = [&](const char* path, double speed) {
    mg::DrawnWalk d;
    REQUIRE(mg::drawn_walk(flat, flat_walker, drawn_path(path), mg::StyleSpec{walks.mix("sad")}, speed, 1, &d).ok());
    return d;
  };
  for (const char* path : {"line", "circle"}) {
    const mg::DrawnWalk d = walks.walk("sad", path, 1.8), f = flat_walk(path, 1.8);
    INFO("wide sad on the " << path << " at 1.8 m/s: knee range " << d.g30.knee_range << " degrees (without the bend " << f.g30.knee_range
                            << "), acceleration p99 at 30 fps " << d.g30.accel_p99 << " m/s^2, both toes up in " << d.g30.flight << " % of frames (without "
                            << f.g30.flight << "), contact toe speed " << d.g30.contact_speed << " cm/s, " << d.g30.spike_frames << " spike frames");
    CHECK(d.g30.knee_range >= 56.6);
    CHECK(d.g30.knee_range >= f.g30.knee_range + 4);
    CHECK(d.walk.knee_gain == Approx(std::pow(1.8 / walks.gait("sad").speed_top, walks.gait("sad").knee_exponent)).epsilon(0.01));
    CHECK(f.walk.knee_gain == 1);
    CHECK(d.g30.accel_p99 <= 51);
    CHECK(d.g30.flight <= f.g30.flight);
    CHECK(d.g30.contact_speed <= 15.0);
    CHECK(d.g30.spike_frames == 0);
    // Within the speeds it saw, the network's own knees.
    const mg::DrawnWalk n = walks.walk("sad", path, 0), nf = flat_walk(path, 0);
    CHECK(n.walk.knee_gain == 1);
    REQUIRE(n.walk.positions.size() == nf.walk.positions.size());
    double apart = 0;
    for (size_t i = 0; i < n.walk.positions.size(); ++i) apart = std::max(apart, mg::norm(n.walk.positions[i] - nf.walk.positions[i]));
    CHECK(apart == 0);
  }
  // A mix knows its fastest only where each style it draws on does (the
  // wide model's depressed: too little data).
  auto top = [&](const char* style) {
    mg::GaitPlan p;
    REQUIRE(mg::style_gait(walks.m, walks.mix(style), 1, 1.0f, &p));
    return p.gait.speed_top;
  };
  CHECK(walks.gait("depressed").speed_top == 0);
  CHECK(top("sad") == Approx(walks.gait("sad").speed_top));
  CHECK(top("sad:0.5,old:0.5") == Approx((walks.gait("sad").speed_top + walks.gait("old").speed_top) / 2));
  CHECK(top("sad:0.5,depressed:0.5") == 0);
  CHECK(top("sad:0.5") == 0);  // the rest from the styles' mean, which depressed is in
}

// Knees bent back for one frame (11-14 cm behind the hip-ankle line, the
// frames either side bent forward): wide marching on the S-curve (seed 3)
// and clumsy on the corners (seed 2) at their natural speeds, 103 and 123
// m/s^2 at 30 fps (walk_cleanup.cpp, unflip_knees).
TEST_CASE("shipped model: knees do not pop backward for a frame", "[shipped][walk]") {
  DrawnWalks walks("wide");
  for (auto [style, path, seed] : {std::tuple<const char*, const char*, uint32_t>{"marching", "s-curve", 3}, {"clumsy", "corners", 2}}) {
    const mg::DrawnWalk d = walks.walk(style, path, 0, seed);
    INFO(style << " on the " << path << ", seed " << seed << ": " << d.g30.spike_frames << " spike frames");
    CHECK(d.g30.spike_frames == 0);
  }
}

// A take's arm swing gain hardly moved the arms it was drawn for: the
// wide model's marching seed 1 (x 0.52) swung 26.4 cm against 30.1 without
// it, proud seed 1 (x 0.30, default model) 69.1 against 68.7 for musical:
// the arm's angle was scaled about a 2 s mean (the walk's slow drift left
// as it was), and a marching arm held forward swings its hand by the elbow.
// The hands' fore-aft range about the hips now follows the gain.
TEST_CASE("shipped model: a take's arm swing gain scales the walk's arm swing", "[shipped][take]") {
  struct Case {
    const char* model;
    const char* style;
    uint32_t seed;
    double within;  // of the gain, relative
  };
  // Musical's arms swing out to the side and up, where a turn about the
  // side axis hardly moves the hand forward (0.59 for 0.30 when the arms
  // turned only about it).
  for (const Case& k : {Case{"default", "proud", 1, 0.15}, Case{"default", "proud", 2, 0.15}, Case{"wide", "marching", 1, 0.15}, Case{"wide", "joy", 1, 0.15},
                        Case{"default", "musical", 1, 0.3}}) {
    DrawnWalks walks(k.model);
    const mg::Model& m = walks.m;
    double arm[2] = {0, 0}, gain = 1;
    const std::array<mg::Walk, 2> walk = with_and_without_arm_gain(walks.walker, m, walks.mix(k.style), k.seed, &gain);
    for (int pass = 0; pass < 2; ++pass) {
      const mg::GaitMeasures g = mg::gait_measure(m.skeleton, walk[pass].positions.data(), walk[pass].frames, walk[pass].fps, 8);
      arm[pass] = g.arm_swing;
      if (pass == 0) CHECK(g.spike_frames == 0);
    }
    INFO(k.model << " " << k.style << " seed " << k.seed << ": gain " << gain << ", arm swing " << arm[0] << " cm, without the take's " << arm[1]);
    REQUIRE(std::fabs(gain - 1) > 0.3);  // seeds whose take changes the arms
    CHECK(arm[0] / arm[1] == Approx(gain).epsilon(k.within));
  }
}

// A take's arm gain is made partly by boosting the arms' own turn (the
// trunk's part of the swing stays); boosted in full it jerked the hands:
// default happy seed 4 (x 1.5) had its hands' acceleration p99 at 15 fps
// go from 33 to 68 m/s^2 (the real happy takes' 25-29).
TEST_CASE("shipped model: a take's arm gain does not jerk the hands", "[shipped][take]") {
  DrawnWalks walks;
  const mg::Model& m = walks.m;
  const int J = m.skeleton.size();
  double p99[2] = {0, 0}, gain = 1;
  const std::array<mg::Walk, 2> walk = with_and_without_arm_gain(walks.walker, m, walks.mix("happy"), 4, &gain);
  for (int pass = 0; pass < 2; ++pass) {
    const mg::Walk& w = walk[pass];
    std::vector<double> a;
    for (const char* hand : {"LeftHand", "RightHand"})
      for (int f = 1; f + 1 < w.frames; ++f) {
        const size_t i = static_cast<size_t>(f) * J + m.skeleton.find(hand);
        a.push_back(mg::norm(w.raw[i + J] - w.raw[i] * 2.0 + w.raw[i - J]) * w.fps * w.fps);
      }
    p99[pass] = mg::percentile(a, 0.99);
  }
  INFO("happy seed 4: gain " << gain << ", hands' acceleration p99 " << p99[0] << " m/s^2, without the take's arms " << p99[1]);
  REQUIRE(gain > 1.3);
  CHECK(p99[0] <= 1.3 * gain * p99[1]);
}

// Issue 11's bar for smooth output: acceleration p99 at 30 fps within the
// real range (14-51 m/s^2). The furthest out were angry's walks at its
// natural 1.9 m/s (mg eval: 9 of 448 drawn walks above 51, up to 61.5):
// the locks pulled landing toes onto their anchors (knees and toes past 50
// m/s^2 at 15 fps) and wider takes swung the hands faster than any real
// take (seed 4: 58 against 45).
TEST_CASE("shipped model: walks accelerate within the real range at 30 fps", "[shipped][accel]") {
  DrawnWalks walks;
  for (const char* path : {"line", "circle"})
    for (uint32_t seed : {2u, 4u, 5u}) {
      const mg::DrawnWalk w = walks.walk("angry", path, 0, seed);
      INFO("angry, " << path << ", seed " << seed << ": acceleration p99 at 30 fps " << w.g30.accel_p99 << " m/s^2");
      CHECK(w.g30.accel_p99 >= 14);
      CHECK(w.g30.accel_p99 <= 51);
    }
  // A take whose hands were held says how wide it walked (mg generate and
  // the page print it): angry seed 4 (x 1.28) walks about as wide as the
  // take-free walk; proud seed 2 (x 1.5 at 0.74 m/s) is not held.
  const mg::DrawnWalk held = walks.walk("angry", "line", 0, 4), free = walks.walk("proud", "line", 0, 2);
  CHECK(mg::style_take(walks.m, walks.mix("angry"), 4).swing_gain > 1.2);
  CHECK(held.walk.swing_held > 0.9);
  CHECK(held.walk.swing_held < 1.15);
  CHECK(mg::style_take(walks.m, walks.mix("proud"), 2).swing_gain > 1.4);
  CHECK(free.walk.swing_held == 0);
}

// Issue 11's bar for seeds: over 16 seeds on the line at the natural speed,
// arm swing spreads at least half as much as the style's real takes at one
// speed (mg eval, wide model: clumsy's takes 18.63 cm, musical's 40.66).
// With the arm gain's spread at 0.85 of the takes' the seeds gave 8.86 and
// 20.30 cm.
TEST_CASE("shipped model: seeds spread in arm swing like the style's takes", "[shipped][take]") {
  DrawnWalks walks("wide");
  for (auto [style, takes_sd] : {std::pair<const char*, double>{"clumsy", 18.63}, {"musical", 40.66}}) {
    std::vector<double> swing;
    for (uint32_t seed = 1; seed <= 16; ++seed) swing.push_back(walks.walk(style, "line", 0, seed).g15.arm_swing);
    INFO(style << ": arm swing sd over " << swing.size() << " seeds " << sd(swing) << " cm, takes " << takes_sd);
    CHECK(sd(swing) >= 0.5 * takes_sd);
  }
}

// A walk keeps a foot down: the wide model's marching hovered one foot
// 4-12 cm up for whole steps while the other swung (on the line at its
// natural speed both toes were off the floor in 29 % of the frames; its
// real takes at most 11 %), and at 0.6 m/s on the circle its toes were
// still in 26.3 % of the frames against the 27.5. The cleanup now
// plants the slower toe through such a flight (walk_cleanup.cpp, support_flights).
TEST_CASE("shipped model: a walk keeps a foot on the floor", "[shipped][gait]") {
  DrawnWalks walks("wide");
  const double real_flight = 10.98, real_still_06 = 45.79;  // mg eval: marching's real takes (largest flight share; toes still at 0.6 m/s)
  for (auto [path, speed] : {std::pair<const char*, double>{"line", 0}, {"circle", 0}, {"circle", 0.6}}) {
    const mg::DrawnWalk d = walks.walk("marching", path, speed);
    INFO("marching on the " << path << " at " << d.speed << " m/s: both toes up in " << d.g30.flight << " % of the frames, toes still " << 100 * d.g30.toe_still
                            << " %, ankle p1 " << d.g30.ankle_low << " cm");
    CHECK(d.g30.flight <= real_flight);
    if (speed > 0) CHECK(100 * d.g30.toe_still >= 0.6 * real_still_06);
    CHECK(d.g30.spike_frames == 0);
    CHECK(d.g30.ankle_low > 0);  // a foot brought down is turned flat, its heel not through the floor
  }
}

// The cleanup lifted feet straight up and lowered them in place (its lock
// holds a lifting toe's ground position): mg eval's toe hover, the share of
// toe frames a toe is 2-6 cm up moving slower than 20 cm/s, was 9.1 % for
// childish on the line at 1.8 m/s, 9.7 % for sad at 1.4, 7.0 % for proud at
// 1.4 (real takes: at most 0, 1.2, 0.3); the foot now turns about the toe
// as it leaves and meets the floor, no steeper than a real foot (walk_legs.cpp,
// steep_toes): 1.3, 3.3, 2.0.
TEST_CASE("shipped model: feet leave and meet the floor moving, not in place", "[shipped][gait]") {
  DrawnWalks walks;
  const struct {
    const char* style;
    double speed, most;  // speed 0: natural; most: the hover allowed, %
  } cases[] = {{"childish", 1.8, 3.0}, {"sad", 1.4, 5.0}, {"proud", 1.4, 3.5}};
  for (const auto& k : cases) {
    const mg::DrawnWalk d = walks.walk(k.style, "line", k.speed);
    INFO(k.style << " on the line at " << d.speed << " m/s: toe hover " << d.g30.hover << " %, contact toe speed " << d.g30.contact_speed << " cm/s");
    CHECK(d.g30.hover <= k.most);
    CHECK(d.g30.contact_speed <= 15.0);
    CHECK(d.g30.spike_frames == 0);
  }
}

// The network stands a foot on tiptoe at push-off (toe on the floor, foot
// pitched past 72 degrees): active, sad and musical on the line did in
// 1.1-2.3 % of toe frames, their real takes' median in 0-0.5 %.
TEST_CASE("shipped model: no foot on tiptoe", "[shipped][gait]") {
  DrawnWalks walks;
  for (const char* style : {"active", "sad", "musical"}) {
    const mg::DrawnWalk d = walks.walk(style, "line", 0);
    INFO(style << " on the line at " << d.speed << " m/s: tiptoe " << d.g30.tiptoe << " %, contact toe speed " << d.g30.contact_speed << " cm/s");
    CHECK(d.g30.tiptoe == 0);
    CHECK(d.g30.contact_speed <= 15.0);
    CHECK(d.g30.spike_frames == 0);
  }
}
