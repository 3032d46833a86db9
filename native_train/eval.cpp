#include "eval.h"

#include <torch/torch.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <random>

#include "curve.h"
#include "gait_eval.h"
#include "dataset.h"
#include "io.h"
#include "model_file.h"
#include "style.h"
#include "train.h"
#include "walk.h"

namespace mg {

namespace F = torch::nn::functional;

namespace {

// ---- the independent style classifier (real data only) --------------------
struct ClassifierImpl : torch::nn::Module {
  ClassifierImpl(int in, int styles) {
    c1 = register_module("c1", torch::nn::Conv1d(torch::nn::Conv1dOptions(in, 64, 5).stride(2).padding(2)));
    c2 = register_module("c2", torch::nn::Conv1d(torch::nn::Conv1dOptions(64, 128, 5).stride(2).padding(2)));
    c3 = register_module("c3", torch::nn::Conv1d(torch::nn::Conv1dOptions(128, 128, 5).stride(2).padding(2)));
    fc = register_module("fc", torch::nn::Linear(128, styles));
  }
  torch::Tensor features(torch::Tensor x) {
    x = F::leaky_relu(c1->forward(x), F::LeakyReLUFuncOptions().negative_slope(0.2));
    x = F::leaky_relu(c2->forward(x), F::LeakyReLUFuncOptions().negative_slope(0.2));
    x = F::leaky_relu(c3->forward(x), F::LeakyReLUFuncOptions().negative_slope(0.2));
    return x.mean(2);
  }
  torch::Tensor forward(torch::Tensor x) { return fc->forward(features(x)); }
  torch::nn::Conv1d c1{nullptr}, c2{nullptr}, c3{nullptr};
  torch::nn::Linear fc{nullptr};
};
TORCH_MODULE(Classifier);

// A motion as the evaluator sees it: world positions on a path.
struct Clipish {
  int style = 0, frames = 0;
  std::vector<Vec3> world, path;  // frames x J, frames
};

// A generated walk as its file shows it: the export's frames at the generated rate.
Status shown_clip(const Walk& w, const Skeleton& sk, int style, Clipish* out) {
  WalkFrames f;
  MG_TRY(walk_resample(w, sk, w.fps, &f));
  *out = {style, f.frames, std::move(f.positions), w.path};
  return Status();
}

// Path-frame poses, normalised, as windows [N, 3J, W] (stride W/4).
torch::Tensor windows(const Clipish& c, int J, int W, const std::vector<float>& mean, const std::vector<float>& std) {
  std::vector<double> heading;
  path_headings(c.path.data(), c.frames, &heading);
  std::vector<torch::Tensor> out;
  for (int s = 0; s + W <= c.frames; s += std::max(1, W / 4)) {
    auto t = torch::empty({3 * J, W});
    auto a = t.accessor<float, 2>();
    for (int f = 0; f < W; ++f)
      for (int j = 0; j < J; ++j) {
        Vec3 l = path_to_local(c.world[static_cast<size_t>(s + f) * J + j], c.path[s + f], heading[s + f]);
        const double v[3] = {l.x, l.y, l.z};
        for (int k = 0; k < 3; ++k) a[3 * j + k][f] = static_cast<float>((v[k] - mean[3 * j + k]) / std[3 * j + k]);
      }
    out.push_back(t);
  }
  if (out.empty()) return torch::empty({0, 3 * J, W});
  return torch::stack(out);
}

// The old, speed-gated skate (secondary): horizontal toe speed over frames
// where a toe is below 5 cm and already slower than 0.45 m/s, cm/s. It cannot
// see a sliding foot by its definition; gait_measure's contact speed can.
double foot_skate(const Clipish& c, const Skeleton& sk, double fps) {
  double sum = 0;
  long n = 0;
  const int J = sk.size();
  for (const char* name : {"LeftToe", "RightToe"}) {
    const int t = sk.find(name);
    if (t < 0) continue;
    for (int f = 1; f < c.frames; ++f) {
      Vec3 a = c.world[static_cast<size_t>(f - 1) * J + t], b = c.world[static_cast<size_t>(f) * J + t];
      double v = std::hypot(b.x - a.x, b.z - a.z) * fps;
      if (std::max(a.y, b.y) < 0.05 && v < 0.45) {
        sum += v * 100;
        ++n;
      }
    }
  }
  return n ? sum / n : 0;
}

double trajectory_error(const Clipish& c, int J, double fps) {
  return mg::trajectory_error(c.world.data(), J, c.path.data(), c.frames, fps);
}

double bone_error_pct(const std::vector<Vec3>& world, int frames, const Skeleton& sk) {
  const int J = sk.size();
  double sum = 0;
  long n = 0;
  for (int f = 0; f < frames; ++f)
    for (int j = 1; j < J; ++j) {
      double L = sk.bone_length[j];
      if (L <= 0) continue;
      sum += std::fabs(norm(world[static_cast<size_t>(f) * J + j] - world[static_cast<size_t>(f) * J + sk.parents[j]]) - L) / L;
      ++n;
    }
  return n ? 100 * sum / n : 0;
}

// Frechet distance between Gaussians fitted to two feature sets [N, D].
double frechet(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.size(0) < 2 || b.size(0) < 2) return NAN;
  using M = Eigen::MatrixXd;
  auto stats = [](const torch::Tensor& x, Eigen::VectorXd* mu, M* cov) {
    auto xd = x.to(torch::kDouble).contiguous();
    const int64_t n = xd.size(0), d = xd.size(1);
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(xd.data_ptr<double>(), n, d);
    *mu = X.colwise().mean();
    M c = X.rowwise() - mu->transpose();
    *cov = c.transpose() * c / double(n - 1);
  };
  Eigen::VectorXd m1, m2;
  M s1, s2;
  stats(a, &m1, &s1);
  stats(b, &m2, &s2);
  Eigen::SelfAdjointEigenSolver<M> e1(s1);
  M r1 = e1.eigenvectors() * e1.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() * e1.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<M> e2(r1 * s2 * r1);
  double tr_sqrt = e2.eigenvalues().cwiseMax(0).cwiseSqrt().sum();
  return (m1 - m2).squaredNorm() + s1.trace() + s2.trace() - 2 * tr_sqrt;
}

std::string fmt(double v, int prec = 2) {  // "-" for what could not be measured
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

Status run_gnuplot(const std::string& script) {
  FILE* p = popen("gnuplot 2>&1", "w");
  if (!p) return Status::error("cannot run gnuplot (install gnuplot-nox: scripts/deps.sh)");
  std::fwrite(script.data(), 1, script.size(), p);
  if (pclose(p) != 0) return Status::error("gnuplot failed");
  return Status();
}

// ---- drawn paths: the walks a user meets ----------------------------------

// A style with less data than this is reported but not held to the bars
// (the wide model's issue: "every style with at least 20 s of data").
constexpr double kEvalMinStyleSeconds = 20;

struct Agg {
  std::vector<double> v;
  void add(double x) { if (std::isfinite(x)) v.push_back(x); }
  double median() const { return mg::median(v); }
  double max() const { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }
  double min() const { return v.empty() ? NAN : *std::min_element(v.begin(), v.end()); }
  double sd() const {
    if (v.size() < 2) return NAN;
    double m = 0, q = 0;
    for (double x : v) m += x;
    m /= v.size();
    for (double x : v) q += (x - m) * (x - m);
    return std::sqrt(q / (v.size() - 1));
  }
};

struct GaitAgg {
  Agg speed, cadence, cadence_speed, knee, still, cspeed, spikes, acc, rep, crep, swing, lean, pen, flt, scuff, hover, tiptoe, lift, ankle, flight;
  void add(const GaitMeasures& g) {
    speed.add(g.speed);
    if (g.steps >= 4) cadence.add(g.cadence), cadence_speed.add(g.speed);  // cadence and the speed of the same takes
    knee.add(g.knee_range);
    still.add(100 * g.toe_still);
    cspeed.add(g.contact_speed);
    spikes.add(g.spike_frames);
    acc.add(g.accel_p99);
    rep.add(g.repetition);
    if (std::isfinite(g.closest_repetition)) crep.add(g.closest_repetition);
    swing.add(g.arm_swing);
    lean.add(g.lean);
    pen.add(g.penetration);
    flt.add(g.float_height);
    scuff.add(g.scuff);
    hover.add(g.hover);
    tiptoe.add(g.tiptoe);
    lift.add(g.swing_height);  // NaN (no fast toe) left out
    ankle.add(g.ankle_low);
    flight.add(g.flight);
  }
};

using ClassifyFn = std::function<torch::Tensor(const Clipish&)>;

// Side-view stick figures of `poses` frames 0.2 s apart of each motion, one
// row per motion, each pose drawn about its own root (forward, height in
// the path's frame) and set 1 m after the previous one, as a gnuplot PNG.
Status filmstrips(const std::string& png, const std::vector<std::pair<std::string, const Clipish*>>& rows, const Skeleton& sk, double fps,
                  const std::string& legend = "blue: real take, red: generated") {
  const int J = sk.size(), poses = 8;
  const int step = std::max(1, static_cast<int>(std::lround(0.2 * fps)));
  std::string dat = png + ".dat", text;
  for (size_t r = 0; r < rows.size(); ++r) {
    const Clipish& c = *rows[r].second;
    const int first = std::max(0, std::min(c.frames / 3, c.frames - 1 - poses * step));
    std::vector<double> heading;
    path_headings(c.path.data(), c.frames, &heading);
    for (int k = 0; k < poses; ++k) {
      const int f = std::min(c.frames - 1, first + k * step);
      const Vec3 root = c.world[static_cast<size_t>(f) * J];
      for (int j = 1; j < J; ++j) {
        for (int e : {sk.parents[j], j}) {
          Vec3 l = path_to_local(c.world[static_cast<size_t>(f) * J + e], Vec3{root.x, 0, root.z}, heading[f]);
          text += fmt(l.z + k, 3) + " " + fmt(l.y, 3) + "\n";
        }
        text += "\n";
      }
    }
    text += "\n";  // two blank lines end a gnuplot data set
  }
  MG_TRY(file_write_atomic(dat, text));
  const int row_px = 230;
  std::string scr = "set terminal pngcairo size 1500," + std::to_string(row_px * rows.size() + 50) + " font 'DejaVu Sans,11'\nset output '" + png + "'\n" +
                    "set multiplot layout " + std::to_string(rows.size()) + ",1 title 'Side views: " + std::to_string(poses) +
                    " poses 0.2 s apart, each about its own root, 1 m apart (" + legend + ")'\n" +
                    "set size ratio -1\nunset key\nunset xtics\nset ytics 0.5\nset xrange [-0.8:" + std::to_string(poses) + ".2]\nset yrange [-0.05:1.9]\nset tmargin 1.5\nset bmargin 0.5\n";
  for (size_t r = 0; r < rows.size(); ++r)
    scr += "set title '" + rows[r].first + "' noenhanced offset 0,-0.6\nplot '" + dat + "' index " + std::to_string(r) + " with lines lw 2 lc rgb '" +
           (rows[r].first.find("real") != std::string::npos ? "#1f77b4" : "#d62728") + "', 0 lc rgb '#888888'\n";
  scr += "unset multiplot\n";
  Status st = run_gnuplot(scr);
  std::remove(dat.c_str());
  return st;
}

// Seeds on the line whose spread is compared with the takes'.
constexpr int kSpreadSeeds = 16;

Status eval_drawn(const Model& m, const Dataset& d, int seeds, bool quick, const std::string& out, const ClassifyFn& classify,
                  std::string* report, std::string* summary) {
  const int S = static_cast<int>(d.styles.size()), lag = m.config.time_multiple();
  // Real clips as captured (speed factor 1, both splits).
  TrainConfig tc;
  tc.speed_factors = {1.0};
  std::vector<GaitAgg> real(S);
  std::vector<std::vector<std::pair<double, double>>> real_pts(S);  // speed, cadence per take
  std::vector<Clipish> real_clip(S);
  TrainData takes = train_data_build(d, tc, 2 * lag, false);
  train_data_add_test(d, tc, 2 * lag, &takes);
  const std::vector<TrainData::Entry>& all = takes.entries;
  // (log speed, log cadence) and (log speed, log knee range) per take, per style.
  StyleGroups cad_logs(S), knee_logs(S), still_logs(S), lean_pts(S), swing_logs(S);
  for (const TrainData::Entry& e : all) {
    GaitMeasures g = gait_measure(d.skeleton, e.world.data(), e.frames, d.fps, lag);
    real[e.style].add(g);
    if (g.speed > 0.3) {
      lean_pts[e.style].push_back({std::log(g.speed), g.lean});
      swing_logs[e.style].push_back({std::log(g.speed), std::log(std::max(g.arm_swing, 1.0))});
    }
    if (g.steps >= 4 && g.speed > 0.3) {
      real_pts[e.style].push_back({g.speed, g.cadence});
      cad_logs[e.style].push_back({std::log(g.speed), std::log(g.cadence)});
      knee_logs[e.style].push_back({std::log(g.speed), std::log(std::max(g.knee_range, 1.0))});
      still_logs[e.style].push_back({std::log(g.speed), std::log(std::max(100 * g.toe_still, 1.0))});
    }
    if (e.frames > real_clip[e.style].frames) real_clip[e.style] = {e.style, e.frames, e.world, e.path};
  }
  const double beta = within_style_slope(cad_logs, 0.2, 1.0, 0.5);
  const double knee_beta = within_style_slope(knee_logs, 0.0, 1.0, 0.0);
  const double still_beta = within_style_slope(still_logs, -1.0, 0.0, 0.0);  // faster walking, shorter stance
  // A style's cadence is scaled from the median speed of the takes it was measured on (a 2 s take has too few steps for one).
  auto real_cadence_at = [&](int s, double v) { return real[s].cadence.median() * std::pow(v / real[s].cadence_speed.median(), beta); };
  auto real_knee_at = [&](int s, double v) { return real[s].knee.median() * std::pow(v / real[s].speed.median(), knee_beta); };
  auto real_still_at = [&](int s, double v) { return real[s].still.median() * std::pow(v / real[s].speed.median(), still_beta); };
  // Seeds walk at one speed; takes differ in speed too, and cadence follows
  // it: each take's cadence scaled to the style's median speed.
  std::vector<Agg> real_cadence_one(S);
  for (int s = 0; s < S; ++s)
    for (const auto& [v, c] : real_pts[s]) real_cadence_one[s].add(c * std::pow(real[s].cadence_speed.median() / v, beta));
  // Lean and arm swing the same way (lean linear, arm swing a power of speed).
  const double lean_beta = within_style_slope(lean_pts, -30, 30, 0), swing_beta = within_style_slope(swing_logs, 0, 2, 0);
  std::vector<Agg> real_lean_one(S), real_swing_one(S);
  for (int s = 0; s < S; ++s) {
    const double lm = std::log(std::max(real[s].speed.median(), 0.3));
    for (const auto& [lv, l] : lean_pts[s]) real_lean_one[s].add(l + lean_beta * (lm - lv));
    for (const auto& [lv, lw] : swing_logs[s]) real_swing_one[s].add(std::exp(lw + swing_beta * (lm - lv)));
  }

  struct Row {
    int style;
    std::string path;
    double speed;
    bool natural;
    uint32_t seed;
    DrawnWalk w;
  };
  std::vector<Row> rows;
  std::vector<DrawnPath> paths = drawn_paths();
  if (quick) paths.resize(2);
  const std::vector<double> sweep = quick ? std::vector<double>{1.0} : std::vector<double>{0.6, 1.0, 1.4, 1.8};
  Walker walker;
  MG_TRY(walker.init(m));
  std::vector<std::vector<int>> conf(S, std::vector<int>(S, 0));
  std::vector<GaitAgg> seed_var(S);
  int correct = 0, total = 0;
  for (int s = 0; s < S; ++s) {
    std::vector<float> mix(S, 0.f);
    mix[s] = 1;
    for (const DrawnPath& p : paths) {
      for (int k = 1; k <= seeds; ++k) {
        Row r{s, p.name, 0, true, static_cast<uint32_t>(k), {}};
        MG_TRY(drawn_walk(m, walker, p, StyleSpec{mix}, 0, static_cast<uint32_t>(k), &r.w));
        r.speed = r.w.speed;
        Clipish g{s, r.w.walk.frames, r.w.walk.positions, r.w.walk.path};
        auto pr = classify(g);
        if (pr.defined()) {
          int got = static_cast<int>(pr.argmax().item<int64_t>());
          conf[s][got]++;
          correct += got == s;
          ++total;
        }
        if (p.name == "line") seed_var[s].add(r.w.g15);
        r.w.walk = Walk();  // keep the figures only
        rows.push_back(std::move(r));
      }
      // More seeds on the line for their spread alone: with 5 a style whose
      // seeds spread as its takes do reads below half of that 1 time in 11
      // (the sample sd of n normals: chi-square, n - 1 degrees), with 16 1 in 640.
      for (int k = seeds + 1; p.name == "line" && !quick && k <= kSpreadSeeds; ++k) {
        DrawnWalk w;
        MG_TRY(drawn_walk(m, walker, p, StyleSpec{mix}, 0, static_cast<uint32_t>(k), &w));
        seed_var[s].add(w.g15);
      }
      if (p.name != "line" && p.name != "circle") continue;
      for (double v : sweep) {
        Row r{s, p.name, v, false, 1, {}};
        MG_TRY(drawn_walk(m, walker, p, StyleSpec{mix}, v, 1, &r.w));
        r.w.walk = Walk();
        rows.push_back(std::move(r));
      }
    }
  }

  // The real clips' range of acceleration p99 (every take, every style).
  double acc_lo = INFINITY, acc_hi = 0;
  for (const GaitAgg& g : real)
    if (!g.acc.v.empty()) acc_lo = std::min(acc_lo, g.acc.min()), acc_hi = std::max(acc_hi, g.acc.max());
  constexpr double kFlightSlack = 2;  // %: a frame or so per take at 30 fps
  const std::string flight_bar = "a foot on the floor: frames with both toes more than " + fmt(100 * kFlightHeight, 0) +
                                 " cm up at 30 fps <= the style's real takes' share (largest) + " + fmt(kFlightSlack, 0) + " %";
  const std::string acc_range = "acceleration p99 at " + fmt(d.fps, 0) + " fps within the real takes' range there (" + fmt(acc_lo, 1) + "-" + fmt(acc_hi, 1) + " m/s^2, every take; bar 7 holds 30 fps to it)";
  // The bars, per walk.
  struct Bar {
    const char* what;
    int pass = 0, n = 0;
  };
  Bar bars[] = {{"no repetition at the time multiple (>= 2 cm)"}, {"cadence within 25 % of the real style's at that speed"},
                {"knee flexion range >= 0.7 x the real style's at that speed"}, {"toes still >= 0.6 x the real style's share at that speed"},
                {"median contact toe speed <= 15 cm/s"},          {"no spike frame (> 100 m/s^2 at 30 fps)"},
                {"30 fps acceleration p99 <= 1.3 x the 15 fps figure"},
                {"strides differ like real ones: closest self-repetition >= 0.7 x real"},
                {"floor penetration at 30 fps <= the style's real takes' (largest)"},
                {"toe float at 30 fps <= the style's real takes' (largest)"},
                {"(knee flexion range >= 0.7 x the real style's median at any speed)"},
                {"swinging toes off the floor: toe scuff at 30 fps <= the style's real takes' (largest)"},
                {"feet leave and meet the floor moving: toe hover at 30 fps <= the style's real takes' (largest)"},
                {"no foot on tiptoe: tiptoe share at 30 fps <= the style's real takes' (largest)"},
                {"swings as high as real ones: swing height at 30 fps >= the style's real takes' (lowest)"},
                {"heels above the floor: ankle height (1st percentile) at 30 fps >= the style's real takes' (lowest)"},
                {flight_bar.c_str()},
                {acc_range.c_str()}};
  constexpr int kBars = sizeof(bars) / sizeof(bars[0]);
  std::vector<std::array<int, kBars>> style_miss(S);  // per style, walks missing each bar
  std::vector<int> style_walks(S, 0), style_all(S, 0);
  for (auto& misses : style_miss) misses.fill(0);
  std::string csv;  // every walk's figures, its bounds and the bars it misses (walks.csv)
  for (const Row& r : rows) {
    const GaitMeasures &g = r.w.g15, &g30 = r.w.g30;
    const int s = r.style;
    const double cadence_at = real_cadence_at(s, r.speed), knee_at = real_knee_at(s, r.speed), still_at = real_still_at(s, r.speed);
    const bool ok[] = {g.repetition >= 2, g30.steps >= 4 && std::fabs(g30.cadence / cadence_at - 1) <= 0.25,
                       g30.knee_range >= 0.7 * knee_at, 100 * g30.toe_still >= 0.6 * still_at,
                       g30.contact_speed <= 15, g30.spike_frames == 0, g30.accel_p99 <= 1.3 * g.accel_p99,
                       g.closest_repetition >= 0.7 * real[s].crep.median(), g30.penetration <= real[s].pen.max(),
                       g30.float_height <= real[s].flt.max(), g30.knee_range >= 0.7 * real[s].knee.median(),
                       g30.scuff <= real[s].scuff.max(), g30.hover <= real[s].hover.max(), g30.tiptoe <= real[s].tiptoe.max(),
                       !(g30.swing_height < real[s].lift.min()), g30.ankle_low >= real[s].ankle.min(),  // a walk without a fast toe has no swing to judge
                       g30.flight <= real[s].flight.max() + kFlightSlack, g.accel_p99 >= acc_lo && g.accel_p99 <= acc_hi};
    static_assert(sizeof(ok) / sizeof(ok[0]) == kBars, "one test per bar");
    bool all_ok = true;
    for (int b = 0; b < kBars; ++b) {
      bars[b].n++;
      bars[b].pass += ok[b];
      style_miss[s][b] += !ok[b];
      all_ok &= ok[b];
    }
    ++style_walks[s];
    style_all[s] += all_ok;
    std::string miss;
    for (int b = 0; b < kBars; ++b)
      if (!ok[b]) miss += (miss.empty() ? "" : " ") + std::to_string(b + 1);
    const std::pair<const char*, double> fig[] = {{"repetition_cm", g.repetition},
                                                  {"cadence", g30.cadence},
                                                  {"real_cadence", cadence_at},
                                                  {"knee_deg", g30.knee_range},
                                                  {"real_knee_deg", knee_at},
                                                  {"toe_still_pct", 100 * g30.toe_still},
                                                  {"real_toe_still_pct", still_at},
                                                  {"contact_speed_cms", g30.contact_speed},
                                                  {"spike_frames", double(g30.spike_frames)},
                                                  {"accel_p99_30fps", g30.accel_p99},
                                                  {"accel_p99_15fps", g.accel_p99},
                                                  {"closest_repetition_cm", g.closest_repetition},
                                                  {"real_closest_repetition_cm", real[s].crep.median()},
                                                  {"penetration_cm", g30.penetration},
                                                  {"real_penetration_max_cm", real[s].pen.max()},
                                                  {"float_cm", g30.float_height},
                                                  {"real_float_max_cm", real[s].flt.max()},
                                                  {"real_knee_median_deg", real[s].knee.median()},
                                                  {"scuff_pct", g30.scuff},
                                                  {"real_scuff_max_pct", real[s].scuff.max()},
                                                  {"hover_pct", g30.hover},
                                                  {"real_hover_max_pct", real[s].hover.max()},
                                                  {"tiptoe_pct", g30.tiptoe},
                                                  {"real_tiptoe_max_pct", real[s].tiptoe.max()},
                                                  {"swing_height_cm", g30.swing_height},
                                                  {"real_swing_height_min_cm", real[s].lift.min()},
                                                  {"ankle_low_cm", g30.ankle_low},
                                                  {"real_ankle_low_min_cm", real[s].ankle.min()},
                                                  {"flight_pct", g30.flight},
                                                  {"real_flight_max_pct", real[s].flight.max()}};
    if (csv.empty()) {
      csv = "style,path,speed_mps,natural,seed";
      for (const auto& f : fig) csv += std::string(",") + f.first;
      csv += ",misses\n";
    }
    csv += d.styles[s] + "," + r.path + "," + fmt(r.speed, 2) + "," + (r.natural ? "1" : "0") + "," + std::to_string(r.seed);
    for (const auto& f : fig) csv += "," + fmt(f.second, 3);
    csv += "," + miss + "\n";
  }
  MG_TRY(file_write_atomic(out + "/walks.csv", csv));

  std::string r;
  r += "## Walks on drawn paths (what a user sees)\n\n";
  r += "Every style walks four drawn paths (a 12 m line, a circle of radius 2.5 m, an S-curve, a polyline with 90-degree corners) at its natural speed (the model's stored mean real speed of the style; " +
       std::to_string(seeds) + " seed(s) each), and the line and the circle at " ;
  for (size_t k = 0; k < sweep.size(); ++k) r += (k ? ", " : "") + fmt(sweep[k], 1);
  r += " m/s. Each walk is measured as exported at 30 fps (cleanup on), with the same code that measures the real clips (`shared/gait.h`): "
       "cadence from the fore-aft extremes of the feet, knee flexion range (p95 - p5), the share of frames a toe moves slower than 15 cm/s, "
       "the median horizontal toe speed while the toe is within 3 cm of the floor (height only: no speed gate), frames with a joint accelerating past 100 m/s^2, "
       "the acceleration p99 at 30 fps and at the generated 15 fps, floor penetration (the mean depth of the lower toe below the floor) and toe float (the median height of the lower toe), flight (the share of frames with both toes more than " + fmt(100 * kFlightHeight, 0) + " cm up: no foot on the floor), toe scuff (of the frames a toe moves faster than " + fmt(kScuffSpeed, 0) + " m/s, the share it is within " + fmt(100 * kScuffHeight, 2) + " cm of the floor: a swing dragging along it), toe hover (the share of toe frames a toe is " + fmt(100 * kHoverLow, 0) + "-" + fmt(100 * kHoverHigh, 0) + " cm up moving slower than " + fmt(100 * kHoverSpeed, 0) + " cm/s horizontally: a foot lifted or lowered in place), tiptoe (the share of toe frames a toe is under " + fmt(100 * kTiptoeHeight, 0) + " cm with the foot, ankle to toe, pitched more than " + fmt(kMaxFootPitch, 0) + " degrees down), swing height (the lower quartile of a toe's height while it moves faster than " + fmt(kSwingFast, 0) + " m/s: how high swings go; a foot skimming the floor is low), ankle height (the 1st percentile of the ankles' height: a foot turned heel-down past flat, its heel through the floor, is low), and self-repetition: the median over frames of the largest root-relative joint move between t and t + " +
       std::to_string(lag) + " generated frames (the network's time multiple), and the closest self-repetition: the same at the lag between " + fmt(kRepeatMinSeconds, 2) + " and " + fmt(kRepeatMaxSeconds, 1) + " s where it is smallest (strides that are copies of each other give near 0; real strides never repeat exactly). Real clips: every take of the dataset (train and test), at the dataset's " + fmt(d.fps, 0) + " fps. "
       "The real style's cadence at another speed is its median cadence times (v / its median speed)^" + fmt(beta, 2) +
       ", its knee flexion range its median range times (v / its median speed)^" + fmt(knee_beta, 2) +
       " and its toe-still share its median share times (v / its median speed)^" + fmt(still_beta, 2) +
       ", the exponents fitted within styles on the real takes (knee flexion grows with walking speed, Lelas et al., Gait & Posture 2003; the stance share of the gait cycle falls). "
       "The last bar, in brackets, holds every speed to the style's own median range.\n\n";
  r += "| bar (from the issue) | walks that pass |\n|---|---|\n";
  for (int b = 0; b < kBars; ++b) r += "| " + std::to_string(b + 1) + ". " + bars[b].what + " | " + std::to_string(bars[b].pass) + " / " + std::to_string(bars[b].n) + " |\n";
  {  // issue 11 holds the 30 fps export itself to the real clips' range (its 14-51 m/s^2; the Bandai-Namco set built at 30 fps: 12.1-56.0)
    Agg a30;
    for (const Row& row : rows) a30.add(row.w.g30.accel_p99);
    if (!a30.v.empty())
      r += "\nAcceleration p99 as exported at 30 fps, over the " + std::to_string(a30.v.size()) + " drawn walks: " + fmt(a30.min(), 1) + "-" + fmt(a30.max(), 1) +
           " m/s^2 (median " + fmt(a30.median(), 1) + ").\n";
  }
  r += "\nEvery walk's figures, the bounds it is held to and the bars it misses: `walks.csv` in this folder.\n";
  {  // per style, with its seconds of data (the wide model's issue holds every style with at least 20 s to every bar)
    std::vector<double> seconds(S, 0.0);
    for (const Clip& c : d.clips) seconds[c.style] += c.frames / d.fps;
    r += "\nPer style: its seconds of data (train and test), its drawn walks, those that pass every bar, and the bars (numbered as above) its other walks miss.\n\n"
         "| style | data s | walks | pass every bar | misses (bar: walks) |\n|---|---|---|---|---|\n";
    int big = 0, big_ok = 0, big_walks = 0, big_walks_ok = 0;
    for (int s = 0; s < S; ++s) {
      std::string miss;
      for (int b = 0; b < kBars; ++b)
        if (style_miss[s][b]) miss += (miss.empty() ? "" : ", ") + std::to_string(b + 1) + ": " + std::to_string(style_miss[s][b]);
      r += "| " + d.styles[s] + " | " + fmt(seconds[s], 0) + " | " + std::to_string(style_walks[s]) + " | " + std::to_string(style_all[s]) + " | " + miss + " |\n";
      if (seconds[s] >= kEvalMinStyleSeconds) {
        ++big;
        big_ok += style_all[s] == style_walks[s];
        big_walks += style_walks[s];
        big_walks_ok += style_all[s];
      }
    }
    r += "\nStyles with at least " + fmt(kEvalMinStyleSeconds, 0) + " s of data: " + std::to_string(big) + "; every walk passes every bar in " +
         std::to_string(big_ok) + " of them; their walks passing every bar: " + std::to_string(big_walks_ok) + " of " + std::to_string(big_walks) + ".\n";
  }
  r += "\nStyle accuracy of the independent classifier on the drawn-path walks: **" + fmt(total ? 100.0 * correct / total : NAN, 1) + " %** (" +
       std::to_string(total) + " walks).\n\n";
  auto cell = [](double gen, double real, int prec) { return fmt(gen, prec) + " / " + fmt(real, prec); };
  auto table = [&](const std::string& path, bool natural, const std::string& title) {
    std::string t = "### " + title + "\n\nGenerated / real. Cadence in steps/s, knee in degrees, toe-still in %, contact toe speed in cm/s, acceleration p99 at 30 fps in m/s^2 (its ratio to the 15 fps figure), penetration and float in cm (real: the median take), toe scuff, hover and tiptoe in %, swing height and ankle height in cm, repetition and closest self-repetition (at its lag) in cm, trajectory error in cm.\n\n"
                    "| style | speed m/s | cadence | knee range | toe still | contact speed | spike frames | accel p99 (30/15) | penetration | float | scuff | hover | tiptoe | swing height | ankle height | repetition | closest repetition | trajectory |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (int s = 0; s < S; ++s)
      for (const Row& w : rows) {
        if (w.style != s || w.path != path || w.natural != natural || w.seed != 1) continue;
        const GaitMeasures &g = w.w.g30, &g15 = w.w.g15;
        t += "| " + d.styles[s] + " | " + fmt(w.speed, 2) + " | " + cell(g.cadence, real_cadence_at(s, w.speed), 2) + " | " + cell(g.knee_range, real_knee_at(s, w.speed), 0) +
             " | " + cell(100 * g.toe_still, real_still_at(s, w.speed), 0) + " | " + cell(g.contact_speed, real[s].cspeed.median(), 1) + " | " +
             std::to_string(g.spike_frames) + " | " + fmt(g.accel_p99, 1) + " (" + fmt(g.accel_p99 / std::max(g15.accel_p99, 1e-9), 2) + ") | " +
             cell(g.penetration, real[s].pen.median(), 2) + " | " + cell(g.float_height, real[s].flt.median(), 2) + " | " + cell(g.scuff, real[s].scuff.median(), 2) + " | " + cell(g.hover, real[s].hover.median(), 2) + " | " + cell(g.tiptoe, real[s].tiptoe.median(), 2) + " | " + cell(g.swing_height, real[s].lift.median(), 1) + " | " + cell(g.ankle_low, real[s].ankle.median(), 1) + " | " + cell(g15.repetition, real[s].rep.median(), 1) + " | " + cell(g15.closest_repetition, real[s].crep.median(), 1) + " (" +
             fmt(g15.closest_lag, 2) + " s) | " + fmt(100 * w.w.trajectory_error, 1) + " |\n";
      }
    return t + "\n";
  };
  r += table("line", true, "Straight line, each style at its natural speed (seed 1)");
  r += table("circle", true, "Circle (r 2.5 m), natural speed (seed 1)");
  if (!quick) r += table("corners", true, "90-degree corners, natural speed (seed 1)");
  {
    std::string t = "### Speeds on the straight line\n\n| style | speed m/s | cadence gen / real | knee | toe still % | contact speed cm/s | spike frames |\n|---|---|---|---|---|---|---|\n";
    for (int s = 0; s < S; ++s)
      for (const Row& w : rows) {
        if (w.style != s || w.path != "line" || w.natural) continue;
        const GaitMeasures& g = w.w.g30;
        t += "| " + d.styles[s] + " | " + fmt(w.speed, 1) + " | " + cell(g.cadence, real_cadence_at(s, w.speed), 2) + " | " + cell(g.knee_range, real_knee_at(s, w.speed), 0) +
             " | " + cell(100 * g.toe_still, real_still_at(s, w.speed), 0) + " | " + fmt(g.contact_speed, 1) + " | " + std::to_string(g.spike_frames) + " |\n";
      }
    r += t + "\n";
  }
  {
    std::string t = "### Seeds that differ like takes\n\nStandard deviation over " + std::to_string(quick ? seeds : std::max(seeds, kSpreadSeeds)) +
                    " seeds (the line, natural speed) against the standard deviation over the real takes of the style. The seeds walk at one "
                    "speed, the takes at their own: the real cadence's spread is given at one speed (each take's cadence times (median speed / its "
                    "speed)^" + fmt(beta, 2) + ") and, in brackets, as taken; lean and arm swing likewise (lean + " + fmt(lean_beta, 1) +
                    " degrees per unit of log speed, arm swing times speed^" + fmt(swing_beta, 2) + ", fitted within styles). A style passes a feature where the seeds' spread is at least half the "
                    "takes' at one speed (the issue's bar); with two takes the real spread is one difference. The model's take spreads (style_take) come from these takes.\n\n"
                    "| style | cadence sd gen / real at one speed (as taken) | lean sd, degrees (as taken) | arm swing sd, cm (as taken) | real takes |\n|---|---|---|---|---|\n";
    int pass_c = 0, pass_l = 0, pass_s = 0, pass_all = 0, n = 0;
    for (int s = 0; s < S; ++s) {
      t += "| " + d.styles[s] + " | " + cell(seed_var[s].cadence.sd(), real_cadence_one[s].sd(), 3) + " (" + fmt(real[s].cadence.sd(), 3) + ") | " +
           cell(seed_var[s].lean.sd(), real_lean_one[s].sd(), 2) + " (" + fmt(real[s].lean.sd(), 2) + ") | " + cell(seed_var[s].swing.sd(), real_swing_one[s].sd(), 2) +
           " (" + fmt(real[s].swing.sd(), 2) + ") | " + std::to_string(real[s].cadence.v.size()) + " |\n";
      if (!(real_cadence_one[s].sd() >= 0) || !(real_lean_one[s].sd() >= 0) || !(real_swing_one[s].sd() >= 0)) continue;  // fewer than two takes
      const bool c = seed_var[s].cadence.sd() >= 0.5 * real_cadence_one[s].sd(), l = seed_var[s].lean.sd() >= 0.5 * real_lean_one[s].sd(),
                 w = seed_var[s].swing.sd() >= 0.5 * real_swing_one[s].sd();
      ++n;
      pass_c += c, pass_l += l, pass_s += w, pass_all += c && l && w;
    }
    t += "\nSeeds spread at least half as much as takes: cadence (at one speed) in " + std::to_string(pass_c) + " of " + std::to_string(n) +
         " styles, lean in " + std::to_string(pass_l) + ", arm swing in " + std::to_string(pass_s) + ", all three in " + std::to_string(pass_all) + ".\n";
    r += t + "\n";
  }
  {
    std::string t = "### Real clips, per style (medians over takes)\n\n| style | takes | speed m/s | cadence | knee | toe still % | contact speed cm/s | accel p99 15 fps | penetration cm | float cm | scuff % (largest) | hover % (largest) | tiptoe % (largest) | swing height cm (lowest) | ankle height cm (lowest) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (int s = 0; s < S; ++s)
      t += "| " + d.styles[s] + " | " + std::to_string(real[s].speed.v.size()) + " | " + fmt(real[s].speed.median(), 2) + " | " + fmt(real[s].cadence.median(), 2) + " | " +
           fmt(real[s].knee.median(), 0) + " | " + fmt(real[s].still.median(), 0) + " | " + fmt(real[s].cspeed.median(), 1) + " | " + fmt(real[s].acc.median(), 1) +
           " | " + fmt(real[s].pen.median(), 2) + " | " + fmt(real[s].flt.median(), 1) + " | " + fmt(real[s].scuff.median(), 2) + " (" + fmt(real[s].scuff.max(), 2) + ") | " + fmt(real[s].hover.median(), 2) + " (" + fmt(real[s].hover.max(), 2) + ") | " + fmt(real[s].tiptoe.median(), 2) + " (" + fmt(real[s].tiptoe.max(), 2) + ") | " + fmt(real[s].lift.median(), 1) + " (" + fmt(real[s].lift.min(), 1) + ") | " + fmt(real[s].ankle.median(), 1) + " (" + fmt(real[s].ankle.min(), 1) + ") |\n";
    r += t + "\n";
  }

  // Cadence against speed, per style: real takes and the generated sweep.
  {
    std::string dat = out + "/cadence.dat", text;
    for (int s = 0; s < S; ++s) {
      for (auto& p : real_pts[s]) text += fmt(p.first, 3) + " " + fmt(p.second, 3) + "\n";
      text += "\n\n";
      std::vector<std::pair<double, double>> g;
      for (const Row& w : rows)
        if (w.style == s && w.path == "line" && w.seed == 1 && w.w.g30.steps >= 4) g.push_back({w.speed, w.w.g30.cadence});
      std::sort(g.begin(), g.end());
      for (auto& p : g) text += fmt(p.first, 3) + " " + fmt(p.second, 3) + "\n";
      text += "\n\n";
    }
    MG_TRY(file_write_atomic(dat, text));
    const int cols = 4, rws = (S + cols - 1) / cols;
    std::string scr = "set terminal pngcairo size 1400," + std::to_string(260 * rws + 40) + "\nset output '" + out + "/cadence_speed.png'\n" +
                      "set multiplot layout " + std::to_string(rws) + "," + std::to_string(cols) +
                      " title 'Cadence (steps/s) against speed (m/s): real takes (blue points), generated on the line (red)'\nunset key\nset xrange [0.3:2.0]\nset yrange [0.6:3.2]\n";
    for (int s = 0; s < S; ++s)
      scr += "set title '" + d.styles[s] + "'\nplot '" + dat + "' index " + std::to_string(2 * s) + " with points pt 7 lc rgb '#1f77b4', '' index " +
             std::to_string(2 * s + 1) + " with linespoints pt 5 lc rgb '#d62728'\n";
    scr += "unset multiplot\n";
    MG_TRY(run_gnuplot(scr));
    std::remove(dat.c_str());
  }
  // Filmstrips: real takes and generated lines of a few styles.
  {
    std::vector<std::string> pick;
    for (const char* n : {"normal", "old", "proud", "happy"})
      if (std::find(d.styles.begin(), d.styles.end(), n) != d.styles.end()) pick.push_back(n);
    for (int s = 0; s < S && pick.size() < 2; ++s) pick.push_back(d.styles[s]);
    std::vector<Clipish> gen;
    std::vector<double> gen_speed;
    gen.reserve(pick.size());
    std::vector<std::pair<std::string, const Clipish*>> strips;
    for (const std::string& name : pick) {
      const int s = static_cast<int>(std::find(d.styles.begin(), d.styles.end(), name) - d.styles.begin());
      std::vector<float> mix(S, 0.f);
      mix[s] = 1;
      DrawnWalk w;
      MG_TRY(drawn_walk(m, walker, drawn_paths()[0], StyleSpec{mix}, 0, 1, &w));
      gen.emplace_back();
      MG_TRY(shown_clip(w.walk, m.skeleton, s, &gen.back()));
      gen_speed.push_back(w.speed);
    }
    for (size_t k = 0; k < pick.size(); ++k) {
      const int s = gen[k].style;
      strips.push_back({pick[k] + ": real take", &real_clip[s]});
      strips.push_back({pick[k] + ": generated, straight line at " + fmt(gen_speed[k], 2) + " m/s", &gen[k]});
    }
    MG_TRY(filmstrips(out + "/filmstrips.png", strips, m.skeleton, d.fps));
  }
  r += "### Cadence against speed\n\n![cadence against speed](cadence_speed.png)\n\n### Side views (blue: real takes, red: generated on the line)\n\n![filmstrips](filmstrips.png)\n\n";
  *report = r;
  char buf[400];
  std::snprintf(buf, sizeof buf, "eval: drawn paths: %d/%d walks with cadence within 25 %%, %d/%d contact speed <= 15 cm/s, %d/%d without spikes, %d/%d without repetition, %d/%d with strides that differ like real ones; style accuracy %.1f %%",
                bars[1].pass, bars[1].n, bars[4].pass, bars[4].n, bars[5].pass, bars[5].n, bars[0].pass, bars[0].n, bars[7].pass, bars[7].n, total ? 100.0 * correct / total : NAN);
  *summary = buf;
  return Status();
}

}  // namespace

// Layer mixing: which AdaIN levels carry which part of a style. Pairs of
// styles far apart in gait walk the straight line at one speed, pure and
// mixed both ways (coarse=A;fine=B and coarse=B;fine=A) at every split;
// "fine's share" of a feature is (mix - pure coarse) / (pure fine - pure
// coarse), seed means, over the pairs whose pure walks differ by more than
// the feature's noise floor.
Status eval_layer_mix(const Model& m, const Dataset& d, bool quick, const std::string& out, const ClassifyFn& classify, std::string* report) {
  const int S = static_cast<int>(d.styles.size()), seeds = quick ? 1 : 3, L = m.config.levels();
  const double speed = 1.1;
  std::vector<std::pair<int, int>> pairs;
  for (auto [a, b] : {std::pair<const char*, const char*>{"old", "happy"}, {"proud", "tired"}, {"sad", "active"}, {"giant", "feminine"}}) {
    const int ia = m.style_index(a), ib = m.style_index(b);
    if (ia >= 0 && ib >= 0) pairs.push_back({ia, ib});
  }
  if (pairs.empty() && S >= 2) pairs.push_back({0, S - 1});
  if (pairs.empty()) return Status();
  if (quick) pairs.resize(1);
  Walker walker;
  MG_TRY(walker.init(m));
  const DrawnPath line = drawn_paths()[0];
  struct Feat {
    double v[5] = {0, 0, 0, 0, 0};  // lean, arm swing, knee range, toe still %, cadence
    double p_coarse = 0, p_fine = 0;
  };
  const double floor_[5] = {2.0, 4.0, 5.0, 5.0, 0.1};  // degrees, cm, degrees, %, steps/s
  auto walk = [&](const StyleSpec& spec, int coarse, int fine, Feat* f, Walk* keep) -> Status {
    *f = Feat();
    for (int k = 1; k <= seeds; ++k) {
      DrawnWalk w;
      MG_TRY(drawn_walk(m, walker, line, spec, speed, static_cast<uint32_t>(k), &w));
      const GaitMeasures& g = w.g30;
      const double v[5] = {g.lean, g.arm_swing, g.knee_range, 100 * g.toe_still, g.cadence};
      for (int i = 0; i < 5; ++i) f->v[i] += v[i] / seeds;
      auto pr = classify(Clipish{coarse, w.walk.frames, w.walk.positions, w.walk.path});
      if (pr.defined()) {
        f->p_coarse += pr[coarse].item<double>() / seeds;
        f->p_fine += pr[fine].item<double>() / seeds;
      }
      if (keep && k == 1) *keep = std::move(w.walk);
    }
    return Status();
  };
  auto one = [&](int s) {
    std::vector<float> mix(S, 0.f);
    mix[s] = 1;
    return mix;
  };
  std::vector<Feat> pure(S);
  for (auto [a, b] : pairs)
    for (int s : {a, b}) MG_TRY(walk(StyleSpec(one(s)), s, s, &pure[s], nullptr));
  std::string r = "## Layer mixing\n\n`--style \"coarse=A;fine=B\"` (and the page's layer control) gives the AdaIN layers of the levels below the split B's style and the rest A's; "
                  "the walk's cadence and natural speed are A's (the gait plan comes from the coarse mix). Level l runs at 1/2^l of the frame rate: "
                  "level 0 holds enc0, up1 and dec1 (the finest time steps and the full joint axis), the deepest level enc" + std::to_string(L) + " alone. "
                  "Measured on the straight line at " + fmt(speed, 1) + " m/s, " + std::to_string(seeds) + " seed(s), for the pairs ";
  for (size_t k = 0; k < pairs.size(); ++k) r += (k ? ", " : "") + d.styles[pairs[k].first] + " / " + d.styles[pairs[k].second];
  r += " in both directions. Fine's share: (mixed - pure coarse) / (pure fine - pure coarse) of each feature, the median over the pairs whose pure walks differ by at least "
       "2 degrees of lean, 4 cm of arm swing, 5 degrees of knee range, 5 % toe still, 0.1 steps/s (n: how many); 0 % means the coarse layers set it, 100 % the fine layers. "
       "Classified: the independent classifier's mean probability of the coarse and the fine style.\n\n"
       "| split (fine levels) | lean | arm swing | knee range | toe still | cadence | classified coarse / fine |\n|---|---|---|---|---|---|---|\n";
  Walk example[3];
  const int ex_split = std::min(kStyleSplit, L);
  for (int split = 1; split <= L; ++split) {
    Agg share[5], pc, pf;
    int n[5] = {0, 0, 0, 0, 0};
    for (auto [a, b] : pairs)
      for (int dir = 0; dir < 2; ++dir) {
        const int c = dir ? b : a, f = dir ? a : b;
        StyleSpec spec(one(c));
        spec.fine = one(f);
        spec.split = split;
        Feat x;
        MG_TRY(walk(spec, c, f, &x, split == ex_split && dir == 0 && a == pairs[0].first ? &example[2] : nullptr));
        for (int i = 0; i < 5; ++i) {
          const double den = pure[f].v[i] - pure[c].v[i];
          if (std::fabs(den) < floor_[i]) continue;
          share[i].add(100 * (x.v[i] - pure[c].v[i]) / den);
          ++n[i];
        }
        pc.add(x.p_coarse);
        pf.add(x.p_fine);
      }
    r += "| " + std::to_string(split) + " (0" + (split > 1 ? "-" + std::to_string(split - 1) : std::string()) + ") |";
    for (int i = 0; i < 5; ++i) r += " " + (n[i] ? fmt(share[i].median(), 0) + " % (n " + std::to_string(n[i]) + ")" : std::string("-")) + " |";
    double mc = 0, mf = 0;
    for (double v : pc.v) mc += v / pc.v.size();
    for (double v : pf.v) mf += v / pf.v.size();
    r += " " + fmt(mc) + " / " + fmt(mf) + " |\n";
  }
  // The first pair, pure and mixed at the default split, side by side.
  const int a = pairs[0].first, b = pairs[0].second;
  r += "\nThe first pair at split " + std::to_string(ex_split) + " (the default), seed means:\n\n| walk | lean | arm swing cm | knee range | toe still % | cadence |\n|---|---|---|---|---|---|\n";
  auto row = [&](const std::string& what, const Feat& f) {
    r += "| " + what + " | " + fmt(f.v[0], 1) + " | " + fmt(f.v[1], 1) + " | " + fmt(f.v[2], 0) + " | " + fmt(f.v[3], 0) + " | " + fmt(f.v[4], 2) + " |\n";
  };
  Feat fa, fb, fx;
  MG_TRY(walk(StyleSpec(one(a)), a, a, &fa, &example[0]));
  MG_TRY(walk(StyleSpec(one(b)), b, b, &fb, &example[1]));
  StyleSpec mixed(one(a));
  mixed.fine = one(b);
  mixed.split = ex_split;
  MG_TRY(walk(mixed, a, b, &fx, nullptr));
  row(d.styles[a], fa);
  row(d.styles[b], fb);
  const std::string mixed_text = "coarse=" + d.styles[a] + ";fine=" + d.styles[b];
  row("`" + mixed_text + "`", fx);
  std::vector<Clipish> strips_c(3);
  for (int k = 0; k < 3; ++k) MG_TRY(shown_clip(example[k], m.skeleton, k == 1 ? b : a, &strips_c[k]));
  MG_TRY(filmstrips(out + "/layer_mix.png", {{d.styles[a], &strips_c[0]}, {d.styles[b], &strips_c[1]}, {mixed_text, &strips_c[2]}}, m.skeleton, d.fps,
                    "all generated, straight line at " + fmt(speed, 1) + " m/s, seed 1"));
  r += "\n![layer mix filmstrips](layer_mix.png)\n\n";
  *report = r;
  return Status();
}

Status eval_run(const EvalOptions& o) {
  torch::manual_seed(7);
  train_set_threads(2);
  std::string bytes, mbytes;
  MG_TRY(file_read_safetensors(o.data, &bytes, kMaxDatasetBytes));
  Dataset d;
  MG_TRY(dataset_parse(bytes, &d));
  MG_TRY(file_read_safetensors(o.model, &mbytes, kMaxModelBytes));
  Model m;
  MG_TRY(model_load(reinterpret_cast<const uint8_t*>(mbytes.data()), mbytes.size(), &m));
  if (m.styles != d.styles) return Status::error("the model's styles differ from the dataset's; evaluate a model on its own data");
  const int J = d.num_joints(), S = static_cast<int>(d.styles.size()), W = o.window;
  const int iters = o.quick ? 60 : o.classifier_iters, seeds = o.quick ? 1 : o.seeds;
  TrainConfig tc;
  std::printf("eval: %s on %s: %d styles, window %d frames\n", o.model.c_str(), o.data.c_str(), S, W);

  // Real clips: training windows (all speed factors) for the classifier,
  // test clips (as captured) for everything else; the trainer's own builder.
  TrainData td_train = train_data_build(d, tc, W, false);
  TrainConfig tc_test = tc;
  tc_test.speed_factors = {1.0};
  TrainData td_test = train_data_build(d, tc_test, W, true);
  std::vector<float> mean, stdv;
  train_pose_stats(td_train, &mean, &stdv);
  std::vector<Clipish> train, test;
  for (const TrainData::Entry& e : td_train.entries) train.push_back({e.style, e.frames, e.world, e.path});
  for (const TrainData::Entry& e : td_test.entries) test.push_back({e.style, e.frames, e.world, e.path});
  if (test.empty()) return errorf("no test clip is at least %d frames long", W);
  if (o.quick && test.size() > 6) test.resize(6);
  std::vector<torch::Tensor> tw(S);
  for (const Clipish& c : train) {
    auto w = windows(c, J, W, mean, stdv);
    tw[c.style] = tw[c.style].defined() ? torch::cat({tw[c.style], w}) : w;
  }

  // Train the classifier, style-balanced.
  Classifier clf(3 * J, S);
  torch::optim::Adam opt(clf->parameters(), torch::optim::AdamOptions(1e-3));
  std::mt19937 rng(11);
  for (int it = 0; it < iters; ++it) {
    std::vector<torch::Tensor> xs;
    std::vector<int64_t> ys;
    for (int b = 0; b < 64; ++b) {
      int s = static_cast<int>(rng() % S);
      if (!tw[s].defined() || tw[s].size(0) == 0) continue;
      xs.push_back(tw[s][static_cast<int64_t>(rng() % tw[s].size(0))]);
      ys.push_back(s);
    }
    auto x = torch::stack(xs) + 0.02 * torch::randn({static_cast<int64_t>(xs.size()), 3 * J, W});
    auto loss = F::cross_entropy(clf->forward(x), torch::tensor(ys));
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  clf->eval();
  torch::NoGradGuard ng;

  // Classify a motion: mean softmax over its windows; features for the Frechet distance.
  auto classify = [&](const Clipish& c, torch::Tensor* feats) {
    auto w = windows(c, J, W, mean, stdv);
    if (w.size(0) == 0) return torch::Tensor();
    auto f = clf->features(w);
    if (feats) *feats = feats->defined() ? torch::cat({*feats, f}) : f;
    return F::softmax(clf->fc->forward(f), F::SoftmaxFuncOptions(1)).mean(0);
  };

  struct Tally {
    std::vector<std::vector<int>> confusion;
    std::vector<int> correct, total;
    double traj = 0, bone = 0, skate = 0, skate_clean = 0;
    int n = 0;
    torch::Tensor feats;
    std::vector<torch::Tensor> feats_style;
    explicit Tally(int S) : confusion(S, std::vector<int>(S, 0)), correct(S, 0), total(S, 0), feats_style(S) {}
    void add(int want, const torch::Tensor& p) {
      int got = static_cast<int>(p.argmax().item<int64_t>());
      confusion[want][got]++;
      total[want]++;
      if (got == want) correct[want]++;
    }
    double acc() const {
      int c = 0, t = 0;
      for (size_t i = 0; i < correct.size(); ++i) { c += correct[i]; t += total[i]; }
      return t ? 100.0 * c / t : NAN;
    }
  };
  Tally real(S), gen(S), shuf(S);
  for (const Clipish& c : test) {
    torch::Tensor f;
    auto p = classify(c, &f);
    if (!p.defined()) continue;
    real.add(c.style, p);
    real.feats = real.feats.defined() ? torch::cat({real.feats, f}) : f;
    real.feats_style[c.style] = real.feats_style[c.style].defined() ? torch::cat({real.feats_style[c.style], f}) : f;
    real.traj += trajectory_error(c, J, d.fps);
    real.bone += bone_error_pct(c.world, c.frames, d.skeleton);
    real.skate += foot_skate(c, d.skeleton, d.fps);
    real.n++;
  }

  // Generated: every test curve with every style (and the shuffled baseline).
  Walker walker;
  MG_TRY(walker.init(m));
  Walker walker_nc;  // same model, cleanup off, for the before/after skate
  std::mt19937 srng(5);
  auto generate = [&](const Clipish& c, const std::vector<float>& mix, uint32_t seed, bool cleanup, Walk* out) -> Status {
    CurveSamples cs;
    cs.position = c.path;
    cs.velocity.resize(c.path.size());
    // As mg generate walks a mix: its gait plan, w track and take.
    WalkOptions wo;
    wo.foot_cleanup = cleanup;
    style_gait(m, mix, seed, 1.0f, &wo.gait);
    std::vector<float> w;
    style_walk(walker.generator(), m, StyleSpec{mix}, seed, 1.0f, cs.num_frames(), &w, &wo);
    return walker.generate(cs, w.data(), wo, out);
  };
  double diversity = 0;
  int div_n = 0;
  for (const Clipish& c : test) {
    for (int s = 0; s < S; ++s) {
      std::vector<float> mix(S, 0.f);
      mix[s] = 1;
      std::vector<Walk> per_seed;
      for (int k = 1; k <= seeds; ++k) {
        Walk wk, raw;
        MG_TRY(generate(c, mix, static_cast<uint32_t>(k), true, &wk));
        MG_TRY(generate(c, mix, static_cast<uint32_t>(k), false, &raw));
        Clipish g{s, wk.frames, wk.positions, c.path}, gr{s, raw.frames, raw.positions, c.path};
        torch::Tensor f;
        auto p = classify(g, &f);
        if (!p.defined()) continue;
        gen.add(s, p);
        gen.feats = gen.feats.defined() ? torch::cat({gen.feats, f}) : f;
        gen.feats_style[s] = gen.feats_style[s].defined() ? torch::cat({gen.feats_style[s], f}) : f;
        gen.traj += trajectory_error(g, J, d.fps);
        gen.bone += bone_error_pct(wk.raw, wk.frames, m.skeleton);
        gen.skate += foot_skate(gr, m.skeleton, d.fps);
        gen.skate_clean += foot_skate(g, m.skeleton, d.fps);
        gen.n++;
        per_seed.push_back(std::move(wk));
        // Shuffled baseline: a random style in, the wanted style as the label.
        std::vector<float> other(S, 0.f);
        other[srng() % S] = 1;
        Walk ws;
        MG_TRY(generate(c, other, static_cast<uint32_t>(k), true, &ws));
        Clipish gs{s, ws.frames, ws.positions, c.path};
        auto ps = classify(gs, nullptr);
        if (ps.defined()) shuf.add(s, ps);
      }
      for (size_t a = 0; a < per_seed.size(); ++a)
        for (size_t b = a + 1; b < per_seed.size(); ++b) {
          double sum = 0;
          for (size_t i = 0; i < per_seed[a].positions.size(); ++i) sum += norm(per_seed[a].positions[i] - per_seed[b].positions[i]);
          diversity += sum / per_seed[a].positions.size();
          ++div_n;
        }
    }
  }

  if (std::system(("mkdir -p '" + o.out + "'").c_str()) != 0) return Status::error("cannot create the folder " + o.out);
  std::string drawn_report, drawn_summary;
  MG_TRY(eval_drawn(m, d, o.quick ? 1 : std::max(seeds, 5), o.quick, o.out, [&](const Clipish& c) { return classify(c, nullptr); }, &drawn_report,
                    &drawn_summary));
  std::string layer_report;
  MG_TRY(eval_layer_mix(m, d, o.quick, o.out, [&](const Clipish& c) { return classify(c, nullptr); }, &layer_report));

  // ---- the paper's analyses -------------------------------------------------
  // Nearest styles in w-space (Euclidean between mean w).
  std::vector<std::vector<int>> nearest(S);
  for (int a = 0; a < S; ++a) {
    std::vector<std::pair<double, int>> dist;
    for (int b = 0; b < S; ++b) {
      if (a == b) continue;
      double s2 = 0;
      for (int k = 0; k < m.config.style_dim; ++k) s2 += std::pow(m.style_mean_w[a][k] - m.style_mean_w[b][k], 2);
      dist.push_back({std::sqrt(s2), b});
    }
    std::sort(dist.begin(), dist.end());
    for (int k = 0; k < 3 && k < static_cast<int>(dist.size()); ++k) nearest[a].push_back(dist[k].second);
  }
  // PCA of the mean w.
  auto Wm = torch::empty({S, m.config.style_dim});
  for (int s = 0; s < S; ++s) Wm[s] = torch::tensor(m.style_mean_w[s]);
  auto Wc = Wm - Wm.mean(0, true);
  auto svd = torch::linalg::svd(Wc, false, c10::nullopt);
  auto proj = torch::matmul(Wc, std::get<2>(svd).slice(0, 0, 2).t());
  auto sv = std::get<1>(svd);
  const double var2 = (sv.slice(0, 0, 2).pow(2).sum() / sv.pow(2).sum()).item<double>();
  // Interpolation between the two styles farthest apart in w, and one arithmetic example.
  int ia = 0, ib = 1;
  double far = -1;
  for (int a = 0; a < S; ++a)
    for (int b = a + 1; b < S; ++b) {
      double s2 = (Wm[a] - Wm[b]).pow(2).sum().item<double>();
      if (s2 > far) { far = s2; ia = a; ib = b; }
    }
  const Clipish& probe = test.front();
  std::vector<std::string> interp_rows;
  const float ratios[5][2] = {{0.8f, 0.2f}, {0.6f, 0.4f}, {0.5f, 0.5f}, {0.4f, 0.6f}, {0.2f, 0.8f}};  // 4:1 .. 1:4
  for (const auto& ab : ratios) {
    std::vector<float> mix(S, 0.f);
    mix[ia] = ab[0];
    mix[ib] = ab[1];
    Walk wk;
    MG_TRY(generate(probe, mix, 1, true, &wk));
    auto p = classify(Clipish{0, wk.frames, wk.positions, probe.path}, nullptr);
    char buf[200];
    std::snprintf(buf, sizeof buf, "| %.1f : %.1f | %.2f | %.2f | %s |", mix[ia], mix[ib], p[ia].item<double>(), p[ib].item<double>(),
                  d.styles[p.argmax().item<int64_t>()].c_str());
    interp_rows.push_back(buf);
  }
  std::string arith_text;
  {
    const char* A = m.style_index("old") >= 0 ? "old - normal + proud" : nullptr;
    std::string expr = A ? A : d.styles[0] + " - " + d.styles[1 % S] + " + " + d.styles[2 % S];
    std::vector<float> mix;
    MG_TRY(style_parse(m, expr, &mix));
    Walk wk;
    MG_TRY(generate(probe, mix, 1, true, &wk));
    auto p = classify(Clipish{0, wk.frames, wk.positions, probe.path}, nullptr);
    auto top = p.topk(3);
    arith_text = "`" + expr + "`: the classifier says ";
    for (int k = 0; k < 3; ++k)
      arith_text += (k ? ", " : "") + d.styles[std::get<1>(top)[k].item<int64_t>()] + " " + fmt(std::get<0>(top)[k].item<double>());
  }

  // ---- report ------------------------------------------------------------------
  {  // PCA plot
    std::string dat = o.out + "/pca.dat", scr;
    std::string rows;
    for (int s = 0; s < S; ++s) rows += fmt(proj[s][0].item<double>(), 4) + " " + fmt(proj[s][1].item<double>(), 4) + " " + d.styles[s] + "\n";
    MG_TRY(file_write_atomic(dat, rows));
    scr = "set terminal pngcairo size 800,600\nset output '" + o.out + "/pca.png'\nset title 'Style vectors w (mean per style), PCA'\n"
          "set xlabel 'PC1'\nset ylabel 'PC2'\nunset key\nplot '" + dat + "' using 1:2 with points pt 7 ps 1.5, '' using 1:2:3 with labels offset 1,1\n";
    MG_TRY(run_gnuplot(scr));
    std::remove(dat.c_str());
  }
  {  // confusion matrix of generated clips
    std::string dat = o.out + "/confusion.dat", rows;
    for (int a = 0; a < S; ++a)
      for (int b = 0; b < S; ++b) rows += std::to_string(b) + " " + std::to_string(a) + " " + std::to_string(gen.total[a] ? double(gen.confusion[a][b]) / gen.total[a] : 0.0) + "\n";
    MG_TRY(file_write_atomic(dat, rows));
    std::string tics;
    for (int s = 0; s < S; ++s) tics += (s ? ", \"" : "\"") + d.styles[s] + "\" " + std::to_string(s);
    std::string scr = "set terminal pngcairo size 900,800\nset output '" + o.out + "/confusion.png'\nset title 'Generated clips: requested style (rows) vs classified (columns)'\n"
                      "set xtics (" + tics + ") rotate by 60 right\nset ytics (" + tics + ")\nset yrange [] reverse\nset cbrange [0:1]\n"
                      "plot '" + dat + "' using 1:2:3 with image notitle\n";
    MG_TRY(run_gnuplot(scr));
    std::remove(dat.c_str());
  }
  std::string r;
  r += "# Evaluation of `" + o.model + "`\n\nProduced by `mg eval --model " + o.model + " --data " + o.data + " --out " + o.out + "`" +
       (o.quick ? " --quick (CI smoke run: numbers are not meaningful)" : "") + ". Model: " + m.config.name + ", " +
       std::to_string(m.iterations) + " training iterations, " + std::to_string(S) + " styles. Test data: " + std::to_string(test.size()) +
       " held-out clips (the manifest's `test` split) at " + fmt(d.fps, 0) + " fps.\n\n";
  r += "## Definitions\n"
       "- **Style classifier**: a 3-layer 1-D conv net on path-frame poses (" + std::to_string(W) + "-frame windows, stride " +
       std::to_string(W / 4) + "), trained only on real training clips (" + std::to_string(iters) + " Adam steps, style-balanced), separate from the GAN's discriminator. A clip's class is the argmax of its mean window softmax.\n"
       "- **Generated clips**: every test clip's smoothed root path, walked in every style, " + std::to_string(seeds) + " noise seed(s) each.\n"
       "- **Shuffled baseline**: the same, but the model gets a random style while the requested one is the label.\n"
       "- **Trajectory error**: mean over frames of the distance (m) from the root (Hips, on the ground) to the nearest path sample within 1 s.\n"
       "- **Bone error**: mean |bone length - skeleton bone length| / skeleton bone length, in %, on the network's raw positions (before the rigid-skeleton solve).\n"
       "- **Speed-gated skate** (secondary, kept for comparison with earlier reports): mean horizontal toe speed (cm/s) over frames where a toe is below 5 cm and already slower than 0.45 m/s; a sliding foot is excluded by this definition, so it is no measure of sliding (the drawn-path section's contact speed is).\n"
       "- **Frechet distance**: between Gaussians fitted to classifier features (128-d) of real test windows and generated windows.\n"
       "- **Diversity**: mean distance (m) between joint positions of walks with different seeds, same style and path.\n\n";
  r += drawn_report;
  r += layer_report;
  r += "## Headline (test clips' own smoothed root paths)\n\n| | real test clips | model | shuffled-style baseline |\n|---|---|---|---|\n";
  r += "| style accuracy (%) | " + fmt(real.acc(), 1) + " | " + fmt(gen.acc(), 1) + " | " + fmt(shuf.acc(), 1) + " |\n";
  r += "| trajectory error (m) | " + fmt(real.traj / std::max(1, real.n), 3) + " | " + fmt(gen.traj / std::max(1, gen.n), 3) + " | - |\n";
  r += "| bone error (%) | " + fmt(real.bone / std::max(1, real.n), 2) + " | " + fmt(gen.bone / std::max(1, gen.n), 2) + " | - |\n";
  r += "| speed-gated skate (cm/s, secondary) | " + fmt(real.skate / std::max(1, real.n), 1) + " | " + fmt(gen.skate / std::max(1, gen.n), 1) + " raw, " +
       fmt(gen.skate_clean / std::max(1, gen.n), 1) + " after cleanup | - |\n";
  r += "| Frechet distance (features) | 0 | " + fmt(frechet(real.feats, gen.feats), 2) + " | - |\n";
  r += "| diversity over seeds (m) | - | " + (div_n ? fmt(diversity / div_n, 3) : std::string("-")) + " | - |\n\n";
  r += "## Per style\n\n| style | real acc (%) | generated acc (%) | shuffled acc (%) | Frechet | nearest in w |\n|---|---|---|---|---|---|\n";
  for (int s = 0; s < S; ++s) {
    auto pct = [](const Tally& t, int s) { return t.total[s] ? fmt(100.0 * t.correct[s] / t.total[s], 0) : std::string("-"); };
    std::string near;
    for (int k : nearest[s]) near += (near.empty() ? "" : ", ") + d.styles[k];
    double fd = real.feats_style[s].defined() && gen.feats_style[s].defined() ? frechet(real.feats_style[s], gen.feats_style[s]) : NAN;
    r += "| " + d.styles[s] + " | " + pct(real, s) + " | " + pct(gen, s) + " | " + pct(shuf, s) + " | " + (std::isfinite(fd) ? fmt(fd, 1) : "-") + " | " + near + " |\n";
  }
  r += "\nPer-style Frechet distances use few windows (one or two test clips per style) and are noisy.\n\n";
  {  // Per source: does a style learned from one dataset look like that dataset's takes (the classifier learned them)?
    std::vector<std::string> srcs;
    std::vector<std::vector<int>> of;  // per source: its styles
    std::vector<int> n_sources(S, 0);  // per style: how many sources have it
    for (const Clip& c : d.clips) {
      if (c.source.empty()) continue;
      size_t k = std::find(srcs.begin(), srcs.end(), c.source) - srcs.begin();
      if (k == srcs.size()) srcs.push_back(c.source), of.emplace_back();
      if (std::find(of[k].begin(), of[k].end(), c.style) == of[k].end()) of[k].push_back(c.style), ++n_sources[c.style];
    }
    if (srcs.size() > 1) {
      r += "## Per source\n\nEach source's styles (those only it contributes in bold) and the independent classifier's accuracy on the generated test-path walks of them (every style trains the classifier on all its sources' takes, so for a style only one source has, this is whether the walks look like that source's takes).\n\n"
           "| source | styles | generated acc (%), all its styles | generated acc (%), its own styles |\n|---|---|---|---|\n";
      for (size_t k = 0; k < srcs.size(); ++k) {
        std::string names;
        int c_all = 0, t_all = 0, c_own = 0, t_own = 0;
        for (int s : of[k]) {
          const bool own = n_sources[s] == 1;
          names += (names.empty() ? "" : ", ") + (own ? "**" + d.styles[s] + "**" : d.styles[s]);
          c_all += gen.correct[s], t_all += gen.total[s];
          if (own) c_own += gen.correct[s], t_own += gen.total[s];
        }
        r += "| " + srcs[k] + " | " + names + " | " + (t_all ? fmt(100.0 * c_all / t_all, 1) : "-") + " | " + (t_own ? fmt(100.0 * c_own / t_own, 1) : "-") + " |\n";
      }
      r += "\n";
    }
  }
  r += "## Confusion matrix (generated clips)\n\n![confusion](confusion.png)\n\n";
  r += "## Style map: PCA of the mean w per style\n\n![pca](pca.png)\n\nThe first two components hold " + fmt(100 * var2, 0) + " % of the variance.\n\n";
  r += "## Interpolation: " + d.styles[ia] + " to " + d.styles[ib] + " (the pair farthest apart in w)\n\n| " + d.styles[ia] + " : " + d.styles[ib] +
       " | p(" + d.styles[ia] + ") | p(" + d.styles[ib] + ") | top class |\n|---|---|---|---|\n";
  for (const std::string& row : interp_rows) r += row + "\n";
  r += "\n## Arithmetic\n\n" + arith_text + ".\n";
  MG_TRY(file_write_atomic(o.out + "/README.md", r));
  std::printf("eval: style accuracy real %.1f %%, generated %.1f %%, shuffled %.1f %%; trajectory %.3f m; bone %.2f %%; skate %.1f -> %.1f cm/s (real %.1f)\n",
              real.acc(), gen.acc(), shuf.acc(), gen.traj / std::max(1, gen.n), gen.bone / std::max(1, gen.n), gen.skate / std::max(1, gen.n),
              gen.skate_clean / std::max(1, gen.n), real.skate / std::max(1, real.n));
  std::printf("%s\n", drawn_summary.c_str());
  std::printf("eval: wrote %s/README.md, walks.csv, confusion.png, pca.png, cadence_speed.png, filmstrips.png, layer_mix.png\n", o.out.c_str());
  return Status();
}

}  // namespace mg
