#include "train.h"

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <numeric>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>
#include <type_traits>

#include "curve.h"
#include "distributed.h"
#include "gait_eval.h"
#include "io.h"
#include "plot.h"
#include "progress.h"
#include "style.h"

namespace mg {

using json = nlohmann::json;
namespace F = torch::nn::functional;

namespace {

std::atomic<int> g_signal{0};
// The first SIGINT/SIGTERM asks for a checkpoint after this iteration; a
// second one stops at once (the last checkpoint on disk is whole: it is
// written by rename).
void on_signal(int sig) {
  if (g_signal.exchange(sig) != 0) {
    static const char msg[] = "\ntrain: second signal: stopped without saving; the last checkpoint is intact\n";
    if (::write(2, msg, sizeof msg - 1) < 0) {}
    std::_Exit(128 + sig);
  }
}
constexpr double kSignalGraceSeconds = 30;  // an iteration still running this long after a signal is abandoned

// Checkpoint files: a line "mg-checkpoint 1 <bytes> <checksum64 hex>" and the
// LibTorch archive, so a damaged file is refused instead of resumed.
constexpr char kCheckpointMagic[] = "mg-checkpoint 1 ";

// A number of the config within [lo, hi] (whole for integer fields), read as
// double first so that no value converts out of range.
template <class T>
Status read_num(const json& j, const char* k, T* v, double lo, double hi) {
  if (!j.contains(k)) return Status();
  if (!j[k].is_number()) return errorf("train config '%s' must be a number", k);
  const double x = j[k].get<double>();
  if (!(x >= lo && x <= hi)) return errorf("train config '%s' = %g is outside [%g, %g]", k, x, lo, hi);
  if (std::is_integral<T>::value && x != std::floor(x)) return errorf("train config '%s' must be a whole number", k);
  *v = static_cast<T>(x);
  return Status();
}

}  // namespace

void train_set_threads(int threads) {
  using SetFn = void (*)(int);
  if (auto fn = reinterpret_cast<SetFn>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) fn(1);
  torch::set_num_threads(threads);
}

Status run_config_parse(const std::string& text, RunConfig* out) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Status::error("config is not a JSON object");
  RunConfig rc;
  rc.text = text;
  if (!j.contains("model")) return Status::error("config has no 'model' section");
  MG_TRY(model_config_parse(j["model"].dump(), &rc.model));
  if (j.contains("train")) {
    const json& t = j["train"];
    if (!t.is_object()) return Status::error("config 'train' must be an object");
    TrainConfig& c = rc.train;
    MG_TRY(read_num(t, "batch", &c.batch, 1, kMaxBatch));
    MG_TRY(read_num(t, "iters", &c.iters, 0, 1e10));
    MG_TRY(read_num(t, "lr_g", &c.lr_g, 0, 1));
    MG_TRY(read_num(t, "lr_d", &c.lr_d, 0, 1));
    MG_TRY(read_num(t, "beta1", &c.beta1, 0, 1));
    MG_TRY(read_num(t, "beta2", &c.beta2, 0, 1));
    MG_TRY(read_num(t, "w_adv", &c.w_adv, 0, 1e4));
    MG_TRY(read_num(t, "w_style", &c.w_style, 0, 1e4));
    MG_TRY(read_num(t, "w_curve", &c.w_curve, 0, 1e4));
    MG_TRY(read_num(t, "w_bone", &c.w_bone, 0, 1e4));
    MG_TRY(read_num(t, "w_div", &c.w_div, 0, 1e4));
    MG_TRY(read_num(t, "div_cap", &c.div_cap, 1e-9, 1e4));
    if (c.w_div < 0 || c.div_cap <= 0) return Status::error("train 'w_div' must be >= 0 and 'div_cap' > 0");
    MG_TRY(read_num(t, "w_d_style", &c.w_d_style, 0, 1e4));
    MG_TRY(read_num(t, "real_target", &c.real_target, -10, 10));
    MG_TRY(read_num(t, "fake_target", &c.fake_target, -10, 10));
    MG_TRY(read_num(t, "smooth_sigma", &c.smooth_sigma, 0, 1000));
    MG_TRY(read_num(t, "w_foot", &c.w_foot, 0, 1e4));
    MG_TRY(read_num(t, "w_tiptoe", &c.w_tiptoe, 0, 1e4));
    MG_TRY(read_num(t, "w_hover", &c.w_hover, 0, 1e4));
    if (t.contains("foot_stance")) {
      if (!t["foot_stance"].is_boolean()) return Status::error("train 'foot_stance' must be true or false");
      c.foot_stance = t["foot_stance"].get<bool>();
    }
    if (t.contains("smooth_twice")) {
      if (!t["smooth_twice"].is_boolean()) return Status::error("train 'smooth_twice' must be true or false");
      c.smooth_twice = t["smooth_twice"].get<bool>();
    }
    MG_TRY(read_num(t, "curve_pool", &c.curve_pool, 1, 1e6));
    MG_TRY(read_num(t, "checkpoint_minutes", &c.checkpoint_minutes, 1e-3, 1e6));
    MG_TRY(read_num(t, "checkpoint_every", &c.checkpoint_every, 0, 1e10));
    MG_TRY(read_num(t, "log_every", &c.log_every, 1, 1e9));
    MG_TRY(read_num(t, "seed", &c.seed, 0, 4294967295));
    MG_TRY(read_num(t, "threads", &c.threads, 1, 256));
    if (t.contains("speed_factors")) {
      if (!t["speed_factors"].is_array() || t["speed_factors"].empty()) return Status::error("train 'speed_factors' must be a list");
      c.speed_factors.clear();
      for (const json& f : t["speed_factors"]) {
        if (!f.is_number() || f.get<double>() < 0.25 || f.get<double>() > 4) return Status::error("speed factors must be in [0.25, 4]");
        c.speed_factors.push_back(f.get<double>());
      }
    }
    if (t.contains("license") && t["license"].is_string()) c.license = t["license"].get<std::string>();
    if (t.contains("disc_widths")) {
      c.disc.widths.clear();
      for (const json& w : t["disc_widths"]) {
        if (!w.is_number_integer() || w.get<int>() < 1) return Status::error("train 'disc_widths' must be positive integers");
        c.disc.widths.push_back(w.get<int>());
      }
    }
    if (c.batch < 1 || c.batch > kMaxBatch) return errorf("train 'batch' must be in [1, %d]", kMaxBatch);
    if (c.threads < 1 || c.threads > 256) return Status::error("train 'threads' must be in [1, 256]");
    if (c.log_every < 1) c.log_every = 1;
    if (c.curve_pool < 1) c.curve_pool = 1;
  }
  *out = std::move(rc);
  return Status();
}

void clip_to_path_frame(const Dataset& d, const Clip& c, double factor, double sigma, TrainData::Entry* e, bool twice) {
  const int J = d.num_joints();
  Motion m;
  m.num_frames = c.frames;
  m.num_joints = J;
  m.fps = d.fps;
  m.positions.resize(static_cast<size_t>(c.frames) * J);
  for (int f = 0; f < c.frames; ++f) {
    const float* r = &d.root[static_cast<size_t>(c.start + f) * 3];
    for (int j = 0; j < J; ++j) {
      const float* p = &d.positions[(static_cast<size_t>(c.start + f) * J + j) * 3];
      m.at(f, j) = {p[0] + r[0], p[1], p[2] + r[2]};
    }
  }
  Motion rs = factor == 1.0 ? m : motion_resample(m, d.fps * factor, d.fps);
  const int T = rs.num_frames;
  std::vector<Vec3> root(T), path;
  for (int f = 0; f < T; ++f) root[f] = {rs.at(f, 0).x, 0, rs.at(f, 0).z};
  path_smooth(root.data(), T, sigma, &path, twice);
  std::vector<double> heading;
  path_headings(path.data(), T, &heading);
  e->style = c.style;
  e->frames = T;
  e->feat.resize(static_cast<size_t>(T) * kPathFeatures);
  path_features(path.data(), heading.data(), T, e->feat.data());
  e->pose.resize(static_cast<size_t>(T) * J * 3);
  e->path = path;
  e->world = rs.positions;
  e->factor = factor;
  for (int f = 0; f < T; ++f)
    for (int j = 0; j < J; ++j) {
      Vec3 l = path_to_local(rs.at(f, j), path[f], heading[f]);
      float* o = &e->pose[(static_cast<size_t>(f) * J + j) * 3];
      o[0] = static_cast<float>(l.x);
      o[1] = static_cast<float>(l.y);
      o[2] = static_cast<float>(l.z);
    }
  // Gait phase from the feet; its rate smoothed over about a step (sigma 4
  // frames at 15 fps), as the phase inference integrates is smooth too.
  std::vector<double> lead, phase, rate(T), smooth(T);
  gait_lead(gait_joints(d.skeleton), rs.positions.data(), J, heading.data(), T, &lead);
  e->steps = gait_phase(lead.data(), T, 0.9 / d.fps, &phase);
  for (int f = 0; f + 1 < T; ++f) rate[f] = phase[f + 1] - phase[f];
  if (T >= 2) rate[T - 1] = rate[T - 2];
  const double sg = 4 * d.fps / 15;
  const int r = static_cast<int>(std::ceil(3 * sg));
  for (int f = 0; f < T; ++f) {
    double s = 0, ws = 0;
    for (int k = -r; k <= r; ++k) {
      if (f + k < 0 || f + k >= T) continue;
      double wk = std::exp(-0.5 * k * k / (sg * sg));
      s += wk * rate[f + k];
      ws += wk;
    }
    rate[f] = s / ws;
  }
  double off = 0;
  smooth[0] = 0;
  for (int f = 1; f < T; ++f) smooth[f] = smooth[f - 1] + rate[f - 1];
  for (int f = 0; f < T; ++f) off += phase[f] - smooth[f];
  for (int f = 0; f < T; ++f) smooth[f] += off / T;
  e->phase.resize(static_cast<size_t>(T) * kPhaseFeatures);
  gait_phase_features(smooth.data(), T, e->phase.data());
}

namespace {

// A take's speed and cadence over the frames where it walks (path faster
// than 0.3 m/s), so standing at the start or end counts for neither; false
// for other entries than captured takes and takes without a gait.
bool take_gait(const TrainData::Entry& e, double fps, double* speed, double* cadence) {
  if (e.factor != 1.0 || e.steps < 3 || e.frames < 2) return false;  // 3 steps: a 2 s take (Xia) has 3-4
  double vs = 0, rate = 0;
  int n = 0;
  for (int f = 0; f < e.frames; ++f) {
    const double v = e.feat[static_cast<size_t>(f) * kPathFeatures] / 10 * fps;
    if (v < 0.3) continue;
    vs += v;
    rate += e.phase[static_cast<size_t>(f) * kPhaseFeatures + 2] / 10;  // cycles per frame
    ++n;
  }
  if (n < fps) return false;
  *speed = vs / n;
  *cadence = rate / n * fps * 2;
  return *speed >= 0.2 && *cadence >= 0.3;  // in-place cycles and takes without a gait
}

}  // namespace

void train_gait_stats(const TrainData& td, int S, double fps, std::vector<GaitStyle>* out, double* exponent) {
  struct Take { int style; double lv, lc; };
  std::vector<Take> takes;
  for (const TrainData::Entry& e : td.entries) {
    double v = 0, cad = 0;
    if (take_gait(e, fps, &v, &cad)) takes.push_back({e.style, std::log(v), std::log(cad)});
  }
  std::vector<double> mv(S, 0), mc(S, 0);
  std::vector<int> n(S, 0);
  for (const Take& t : takes) {
    mv[t.style] += t.lv;
    mc[t.style] += t.lc;
    ++n[t.style];
  }
  double sxy = 0, sxx = 0;
  for (int s = 0; s < S; ++s)
    if (n[s]) mv[s] /= n[s], mc[s] /= n[s];
  for (const Take& t : takes) {
    sxy += (t.lv - mv[t.style]) * (t.lc - mc[t.style]);
    sxx += (t.lv - mv[t.style]) * (t.lv - mv[t.style]);
  }
  // Within-style speed varies little in most data; without a clear slope the
  // exponent stays at 0.5 (cadence ~ sqrt(speed)), clamped to [0.2, 1].
  *exponent = sxx > 1e-3 ? std::clamp(sxy / sxx, 0.2, 1.0) : 0.5;
  double all_v = 0, all_c = 0;
  for (const Take& t : takes) all_v += t.lv, all_c += t.lc;
  out->assign(S, GaitStyle());
  if (!takes.empty()) {
    for (GaitStyle& g : *out) g = {std::exp(all_v / takes.size()), std::exp(all_c / takes.size()), 0.05};  // spread: train_take_spreads
  }
  for (int s = 0; s < S; ++s) {
    if (!n[s]) continue;
    (*out)[s].speed = std::exp(mv[s]);
    (*out)[s].cadence = std::exp(mc[s]);
  }
}

double train_top_factor(const TrainConfig& tc) {
  double top = 1;
  for (double f : tc.speed_factors) top = std::max(top, f);
  return top;
}

void train_take_spreads(const TrainData& td, const Skeleton& sk, double fps, double top_factor, std::vector<GaitStyle>* gait) {
  const int S = static_cast<int>(gait->size());
  // (log speed, log cadence), (log speed, lean in degrees), (log speed, log arm swing), (log speed, log knee range)
  StyleGroups cadence(S), lean(S), swing(S), knee(S);
  std::vector<std::vector<double>> step_cv(S), swing_heights(S), mid_swings(S), ankles(S);
  std::vector<double> accel(S, 0.0), fastest(S, 0.0);
  for (const TrainData::Entry& e : td.entries) {
    double v = 0, cad = 0;
    if (e.style >= S || !take_gait(e, fps, &v, &cad)) continue;
    cadence[e.style].push_back({std::log(v), std::log(cad)});
    const GaitMeasures g = gait_measure(sk, e.world.data(), e.frames, fps, 0);
    lean[e.style].push_back({std::log(v), g.lean});
    swing[e.style].push_back({std::log(v), std::log(std::max(g.arm_swing, 1.0))});
    knee[e.style].push_back({std::log(v), std::log(std::max(g.knee_range, 1.0))});  // as mg eval fits it
    fastest[e.style] = std::max(fastest[e.style], v);
    if (std::isfinite(g.step_cv)) step_cv[e.style].push_back(g.step_cv);
    gait_swing_heights(sk, e.world.data(), e.frames, fps, &swing_heights[e.style]);
    gait_swing_heights(sk, e.world.data(), e.frames, fps, &mid_swings[e.style], kSwingFast);
    gait_ankle_heights(sk, e.world.data(), e.frames, &ankles[e.style]);
    accel[e.style] = std::max(accel[e.style], g.accel_p99);
  }
  // Slopes fitted within styles over these takes, as mg eval puts takes at one speed.
  const std::vector<double> cadence_sd = within_style_sd(cadence, within_style_slope(cadence, 0.2, 1.0, 0.5)),
                            lean_sd = within_style_sd(lean, within_style_slope(lean, -30, 30, 0)),
                            swing_sd = within_style_sd(swing, within_style_slope(swing, 0, 2, 0));
  const double knee_exponent = within_style_slope(knee, 0, 1, 0);
  for (int s = 0; s < S; ++s) {
    // The take-to-take cadence factor at one speed; one take: 5 %.
    (*gait)[s].spread = std::isfinite(cadence_sd[s]) ? std::clamp(cadence_sd[s], 0.02, 0.15) : 0.05;
    (*gait)[s].lean_sd = std::isfinite(lean_sd[s]) ? std::min(lean_sd[s], 20.0) : 0;
    (*gait)[s].swing_sd = std::isfinite(swing_sd[s]) ? std::min(swing_sd[s], 3.0) : 0;
    // The median take's (one stumbling take is not the style's walk).
    (*gait)[s].step_sd = step_cv[s].empty() ? 0 : std::min(0.2, median(step_cv[s]));
    std::vector<double>& h = swing_heights[s];  // its 5th percentile
    if (!h.empty()) std::nth_element(h.begin(), h.begin() + h.size() / 20, h.end());
    (*gait)[s].swing_clear = h.empty() ? 0 : std::clamp(h[h.size() / 20], 0.0, 0.2);
    (*gait)[s].swing_height = std::clamp(percentile(mid_swings[s], 0.25), 0.0, 0.3);  // as GaitMeasures::swing_height
    (*gait)[s].ankle_floor = std::clamp(percentile(ankles[s], 0.01), 0.0, 0.3);         // as GaitMeasures::ankle_low
    (*gait)[s].accel_top = std::clamp(accel[s], 0.0, 1000.0);
    (*gait)[s].speed_top = std::clamp(fastest[s] * top_factor, 0.0, 10.0);
    (*gait)[s].knee_exponent = knee_exponent;
  }
}

void train_stance_set(const std::vector<float>& table, std::vector<GaitStyle>* gait) {
  for (size_t s = 0; s < gait->size() && (s + 1) * 2 * kStanceBins <= table.size(); ++s)
    (*gait)[s].stance.assign(table.begin() + s * 2 * kStanceBins, table.begin() + (s + 1) * 2 * kStanceBins);
}

std::vector<float> train_stance_table(const TrainData& td, const Skeleton& sk, double fps, int S) {
  const GaitJoints gj = gait_joints(sk);
  const int J = td.num_joints;
  std::vector<double> down(static_cast<size_t>(S) * 2 * kStanceBins, 0.0), all(down.size(), 0.0);
  for (const TrainData::Entry& e : td.entries) {
    if (e.style >= S || e.factor != 1.0 || e.steps < 3 || !gj.ok) continue;
    for (int f = 1; f + 1 < e.frames; ++f) {
      const float* ph = &e.phase[static_cast<size_t>(f) * kPhaseFeatures];
      const int bin = gait_stance_bin(std::atan2(ph[0], ph[1]) / (2 * kPi));
      for (int k = 0; k < 2; ++k) {
        const int toe = gj.toe[k];
        const Vec3 v = (e.world[static_cast<size_t>(f + 1) * J + toe] - e.world[static_cast<size_t>(f - 1) * J + toe]) * (fps / 2);
        const size_t i = (static_cast<size_t>(e.style) * 2 + k) * kStanceBins + bin;
        all[i] += 1;
        down[i] += e.world[static_cast<size_t>(f) * J + toe].y < kStanceToeHeight && std::hypot(v.x, v.z) < kToeStillSpeed;
      }
    }
  }
  std::vector<float> out(down.size(), 0.f);
  for (size_t i = 0; i < out.size(); ++i) out[i] = all[i] > 0 ? static_cast<float>(down[i] / all[i]) : 0.f;
  return out;
}

void train_data_add_test(const Dataset& d, const TrainConfig& tc, int window, TrainData* td) {
  TrainData test = train_data_build(d, tc, window, true);
  for (TrainData::Entry& e : test.entries) td->entries.push_back(std::move(e));
}

void train_pose_stats(const TrainData& td, std::vector<float>* mean, std::vector<float>* stdv) {
  const int C = td.num_joints * 3;
  std::vector<double> s(C, 0), s2(C, 0);
  long long n = 0;
  for (const TrainData::Entry& e : td.entries)
    for (int f = 0; f < e.frames; ++f, ++n)
      for (int k = 0; k < C; ++k) {
        double v = e.pose[static_cast<size_t>(f) * C + k];
        s[k] += v;
        s2[k] += v * v;
      }
  mean->assign(C, 0.f);
  stdv->assign(C, 1.f);
  if (n == 0) return;
  for (int k = 0; k < C; ++k) {
    double mu = s[k] / n;
    (*mean)[k] = static_cast<float>(mu);
    (*stdv)[k] = static_cast<float>(std::sqrt(std::max(s2[k] / n - mu * mu, 1e-6)));
  }
}

TrainData train_data_build(const Dataset& d, const TrainConfig& tc, int window, bool test_split) {
  TrainData td;
  td.num_joints = d.num_joints();
  td.by_style.resize(d.styles.size());
  for (const Clip& c : d.clips) {
    if (c.test != test_split) continue;
    for (double f : tc.speed_factors) {
      TrainData::Entry e;
      clip_to_path_frame(d, c, f, tc.smooth_sigma, &e, tc.smooth_twice);
      if (e.frames < window) continue;
      td.by_style[c.style].push_back(static_cast<int>(td.entries.size()));
      td.entries.push_back(std::move(e));
    }
  }
  return td;
}

namespace {

struct Batch {
  torch::Tensor pose, feat, style;  // [B, 3J, T] (normalised), [B, 3, T], [B]
};

class Sampler {
 public:
  // rows: floats per frame of the generator's input (3, or 6 with the phase).
  Sampler(const TrainData& td, int window, int rows, torch::Tensor mean, torch::Tensor std)
      : td_(td), window_(window), rows_(rows), mean_(mean.view({1, -1, 1})), std_(std.view({1, -1, 1})) {
    for (size_t s = 0; s < td.by_style.size(); ++s)
      if (!td.by_style[s].empty()) styles_.push_back(static_cast<int>(s));
  }
  bool ok() const { return !styles_.empty(); }
  int styles_available() const { return static_cast<int>(styles_.size()); }

  // Style-balanced real windows: a style uniformly, then a clip of it, then an offset.
  Batch real(int B, std::mt19937_64& rng) {
    std::vector<int> idx(B), off(B);
    for (int b = 0; b < B; ++b) {
      int s = styles_[rng() % styles_.size()];
      const std::vector<int>& es = td_.by_style[s];
      idx[b] = es[rng() % es.size()];
      off[b] = static_cast<int>(rng() % (td_.entries[idx[b]].frames - window_ + 1));
    }
    return make(idx, off);
  }
  // Curves from any clip, for the generator.
  Batch any(int B, std::mt19937_64& rng) {
    std::vector<int> idx(B), off(B);
    for (int b = 0; b < B; ++b) {
      idx[b] = static_cast<int>(rng() % td_.entries.size());
      off[b] = static_cast<int>(rng() % (td_.entries[idx[b]].frames - window_ + 1));
    }
    return make(idx, off);
  }

 private:
  Batch make(const std::vector<int>& idx, const std::vector<int>& off) {
    const int B = static_cast<int>(idx.size()), T = window_, C = td_.num_joints * 3, R = rows_;
    auto pose = torch::empty({B, T, C});
    auto feat = torch::empty({B, T, R});
    auto style = torch::empty({B}, torch::kLong);
    for (int b = 0; b < B; ++b) {
      const TrainData::Entry& e = td_.entries[idx[b]];
      std::memcpy(pose[b].data_ptr<float>(), &e.pose[static_cast<size_t>(off[b]) * C], sizeof(float) * T * C);
      float* fo = feat[b].data_ptr<float>();
      for (int t = 0; t < T; ++t) {
        const size_t src = static_cast<size_t>(off[b] + t);
        std::memcpy(fo + static_cast<size_t>(t) * R, &e.feat[src * kPathFeatures], sizeof(float) * kPathFeatures);
        if (R > kPathFeatures) std::memcpy(fo + static_cast<size_t>(t) * R + kPathFeatures, &e.phase[src * kPhaseFeatures], sizeof(float) * kPhaseFeatures);
      }
      style[b] = e.style;
    }
    return {(pose.transpose(1, 2) - mean_) / std_, feat.transpose(1, 2).contiguous(), style};
  }
  const TrainData& td_;
  int window_, rows_;
  torch::Tensor mean_, std_;
  std::vector<int> styles_;
};

struct Losses {
  double d_total = 0, d_real = 0, d_fake = 0, d_style = 0, d_acc = 0;
  double g_total = 0, g_adv = 0, g_style = 0, g_curve = 0, g_bone = 0, g_acc = 0, g_foot = 0;
};

const char* kLogHeader = "iter,seconds,d_total,d_real,d_fake,d_style,d_style_acc,g_total,g_adv,g_style,g_curve_cm,g_bone_pct,g_style_acc,g_foot_cms";

torch::Tensor bce(const torch::Tensor& logit, double target) {
  return F::binary_cross_entropy_with_logits(logit, torch::full_like(logit, target));
}

// Bone-length error in percent of each bone and root drift from the path in cm.
std::pair<torch::Tensor, torch::Tensor> shape_losses(const torch::Tensor& pose_norm, const torch::Tensor& mean, const torch::Tensor& std,
                                                     const Skeleton& sk, const torch::Tensor& lengths, int pool) {
  auto p = pose_norm * std.view({1, -1, 1}) + mean.view({1, -1, 1});  // [B, 3J, T] metres
  const int64_t B = p.size(0), T = p.size(2), J = sk.size();
  auto pj = p.view({B, J, 3, T});
  std::vector<int64_t> child, parent;
  for (int j = 1; j < J; ++j) {
    child.push_back(j);
    parent.push_back(sk.parents[j]);
  }
  auto ci = torch::tensor(child), pi = torch::tensor(parent);
  auto bone = pj.index_select(1, ci) - pj.index_select(1, pi);  // [B, J-1, 3, T]
  auto len = bone.pow(2).sum(2).add(1e-12).sqrt();               // [B, J-1, T]
  auto L = lengths.index_select(0, ci).view({1, -1, 1});
  auto bone_pct = ((len - L).abs() / L).mean() * 100;
  auto hips_xz = torch::stack({pj.select(1, 0).select(1, 0), pj.select(1, 0).select(1, 2)}, 1);  // [B, 2, T]
  auto drift = F::avg_pool1d(hips_xz, F::AvgPool1dFuncOptions(pool).stride(pool));
  auto curve_cm = drift.abs().mean() * 100;
  return {curve_cm, bone_pct};
}

// The world ground speed (m/s) of a toe over each pair of frames, [B, T-1].
// Poses are in the path frame, so a toe's world displacement over a frame,
// seen from frame t, is (0, v_t) + R(w_t) l_{t+1} - l_t, with v, w the
// path's speed and yaw rate (feature rows 0, 1) and R(a) the path frame's
// rotation (path_to_world).
torch::Tensor toe_ground_speed(const torch::Tensor& toe, const torch::Tensor& feat, double fps) {
  const int64_t T = toe.size(2);
  auto v = feat.select(1, 0).slice(1, 0, T - 1) / 10, w = feat.select(1, 1).slice(1, 0, T - 1) / 10;  // [B, T-1]
  auto x0 = toe.select(1, 0).slice(1, 0, T - 1), z0 = toe.select(1, 2).slice(1, 0, T - 1);
  auto x1 = toe.select(1, 0).slice(1, 1, T), z1 = toe.select(1, 2).slice(1, 1, T);
  auto c = torch::cos(w), s = torch::sin(w);
  auto dx = x1 * c + z1 * s - x0, dz = -x1 * s + z1 * c + v - z0;
  return torch::sqrt(dx * dx + dz * dz + 1e-8) * fps;
}

// kStanceHeight: metres per second of foot loss per metre a planted toe is
// above 1 cm.
constexpr double kStanceHeight = 5;
// The share of real frames planted from which a phase bin counts in the
// foot loss (weight 0 there, 1 at all frames planted).
constexpr double kSurelyPlanted = 0.8;

}  // namespace

torch::Tensor foot_loss(const torch::Tensor& pose_norm, const torch::Tensor& feat, const torch::Tensor& mean, const torch::Tensor& std,
                        const Skeleton& sk, double fps, const torch::Tensor& style, const torch::Tensor& stance, double w_tiptoe,
                        double w_hover) {
  auto p = pose_norm * std.view({1, -1, 1}) + mean.view({1, -1, 1});
  const int64_t B = p.size(0), T = p.size(2), J = sk.size();
  auto pj = p.view({B, J, 3, T});
  GaitJoints gj = gait_joints(sk);
  torch::Tensor total = torch::zeros({});
  if (!gj.ok) return total;
  torch::Tensor bin;
  if (stance.defined()) {
    const int64_t bins = stance.size(2);
    auto a = torch::atan2(feat.select(1, kPathFeatures), feat.select(1, kPathFeatures + 1)).slice(1, 0, T - 1) / (2 * kPi);  // cycles
    bin = torch::remainder(torch::floor((a - torch::floor(a)) * bins), bins).to(torch::kLong) + style.view({B, 1}) * (2 * bins);
  }
  for (int k = 0; k < 2; ++k) {
    auto toe = pj.select(1, gj.toe[k]);  // [B, 3, T]
    auto sp = toe_ground_speed(toe, feat, fps);
    auto y = (toe.select(1, 1).slice(1, 0, T - 1) + toe.select(1, 1).slice(1, 1, T)) / 2;
    if (!stance.defined()) {
      auto wt = torch::clamp((0.05 - y.detach()) / 0.02, 0.0, 1.0);
      total = total + (wt * sp).sum() / (wt.sum() + 1e-6) / 2;
      continue;
    }
    // Only where the real takes are (almost) surely planted: at a stance's
    // edges a third of them lift off or land, and weighting those frames by
    // their share held lifting toes down (old's swing toe rose 2 cm, real 6-9).
    auto share = stance.flatten().index({(bin + k * stance.size(2)).flatten()}).view({B, T - 1});
    auto wt = torch::clamp((share - kSurelyPlanted) / (1 - kSurelyPlanted), 0.0, 1.0);
    total = total + (wt * (sp + kStanceHeight * torch::relu(y - 0.01))).sum() / (wt.sum() + 1e-6) / 2;
    auto foot = pj.select(1, gj.ankle[k]) - toe;  // [B, 3, T]
    auto pitch = foot.select(1, 1) / torch::sqrt((foot * foot).sum(1) + 1e-8);
    auto low = torch::clamp((0.02 - toe.select(1, 1).detach()) / 0.01, 0.0, 1.0);
    total = total + w_tiptoe * (low * torch::relu(pitch - std::sin(kMaxFootPitch * kPi / 180))).mean();
    if (w_hover > 0) {
      auto yd = y.detach();
      auto band = torch::clamp((yd - kHoverLow + 0.01) / 0.01, 0.0, 1.0) * torch::clamp((kHoverHigh + 0.01 - yd) / 0.01, 0.0, 1.0);
      total = total + w_hover * (band * torch::relu(kHoverSpeed - sp)).mean();
    }
  }
  return total;
}

namespace {

std::string losses_csv(long long it, double secs, const Losses& l) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%.1f,%.5f,%.5f,%.5f,%.5f,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.3f\n", it, secs, l.d_total, l.d_real,
                l.d_fake, l.d_style, l.d_acc, l.g_total, l.g_adv, l.g_style, l.g_curve, l.g_bone, l.g_acc, l.g_foot * 100);
  return buf;
}

Status mkdir_p(const std::string& dir) {
  std::string cur;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      if (!cur.empty() && mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) return errorf("cannot create folder '%s'", cur.c_str());
    }
    if (i < dir.size()) cur += dir[i];
  }
  return Status();
}

std::string rng_to_string(const std::mt19937_64& rng) {
  std::ostringstream s;
  s << rng;
  return s.str();
}

// The generator's phase rows for a batch of curves and target styles, as
// inference makes them: the style's cadence at the curve's speed, times a
// take-to-take factor exp(spread * n), from a random starting phase, with
// steps no longer than style_max_step.
void train_fake_phase(const RunState& st, const torch::Tensor& style, torch::Tensor* feat, std::mt19937_64& rng) {
  const int64_t B = feat->size(0), T = feat->size(2);
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud;
  auto acc = feat->accessor<float, 3>();
  std::vector<double> speed(T), phase;
  std::vector<float> pf(static_cast<size_t>(T) * kPhaseFeatures);
  GaitPlan plan;
  plan.exponent = st.gait_exponent;
  plan.max_step = style_max_step(st.gait);
  for (int64_t b = 0; b < B; ++b) {
    plan.gait = st.gait[style[b].item<int64_t>()];
    plan.gait.cadence *= std::exp(plan.gait.spread * std::clamp(nd(rng), -2.0, 2.0));
    for (int64_t t = 0; t < T; ++t) speed[t] = acc[b][0][t] / 10 * st.fps;
    plan.phase0 = ud(rng);
    gait_plan_phase(plan, speed.data(), static_cast<int>(T), st.fps, &phase);
    gait_phase_features(phase.data(), static_cast<int>(T), pf.data());
    for (int64_t t = 0; t < T; ++t)
      for (int q = 0; q < kPhaseFeatures; ++q) acc[b][kPathFeatures + q][t] = pf[static_cast<size_t>(t) * kPhaseFeatures + q];
  }
}

// One GAN iteration: a discriminator step, then a generator step.
Losses train_step(RunState& st, torch::optim::Adam& opt_g, torch::optim::Adam& opt_d, Dist& dist, const Batch& real, const Batch& cond,
                  const torch::Tensor& style_fake, const torch::Tensor& z, const TrainConfig& tc, const torch::Tensor& lengths) {
  Losses l;
    {
      torch::Tensor fake;
      {
        torch::NoGradGuard ng;
        fake = st.g->forward(cond.feat, st.g->mapping->forward(style_fake, z));
      }
      auto [r_logit, r_cls] = st.d->forward(torch::cat({real.pose, real.feat}, 1));
      auto [f_logit, f_cls] = st.d->forward(torch::cat({fake, cond.feat}, 1));
      auto ld_real = bce(r_logit, tc.real_target), ld_fake = bce(f_logit, tc.fake_target);
      auto ld_style = F::cross_entropy(r_cls, real.style);
      auto ld = ld_real + ld_fake + tc.w_d_style * ld_style;
      opt_d.zero_grad();
      ld.backward();
      dist.average_gradients(st.d->parameters());
      opt_d.step();
      l.d_total = ld.item<double>();
      l.d_real = ld_real.item<double>();
      l.d_fake = ld_fake.item<double>();
      l.d_style = ld_style.item<double>();
      l.d_acc = (r_cls.argmax(1) == real.style).to(torch::kFloat).mean().item<double>();
    }
    // Generator step.
    {
      auto fake = st.g->forward(cond.feat, st.g->mapping->forward(style_fake, z));
      auto [f_logit, f_cls] = st.d->forward(torch::cat({fake, cond.feat}, 1));
      auto lg_adv = bce(f_logit, 1.0);
      auto lg_style = F::cross_entropy(f_cls, style_fake);
      auto [lg_curve, lg_bone] = shape_losses(fake, st.pos_mean, st.pos_std, st.skeleton, lengths, tc.curve_pool);
      auto lg = tc.w_adv * lg_adv + tc.w_style * lg_style + tc.w_curve * lg_curve + tc.w_bone * lg_bone;
      if (tc.w_foot > 0) {
        auto lf = foot_loss(fake, cond.feat, st.pos_mean, st.pos_std, st.skeleton, st.fps, style_fake, st.stance, tc.w_tiptoe, tc.w_hover);
        lg = lg + tc.w_foot * lf;
        l.g_foot = lf.item<double>();
      }
      if (tc.w_div > 0 && z.size(0) >= 2) {
        const int64_t h = z.size(0) / 2;
        auto z2 = torch::randn_like(z.slice(0, 0, h));
        auto fake2 = st.g->forward(cond.feat.slice(0, 0, h), st.g->mapping->forward(style_fake.slice(0, 0, h), z2));
        auto ratio = (fake.slice(0, 0, h) - fake2).abs().mean() / (z.slice(0, 0, h) - z2).abs().mean();
        lg = lg - tc.w_div * torch::clamp_max(ratio, tc.div_cap);
      }
      opt_g.zero_grad();
      lg.backward();
      dist.average_gradients(st.g->parameters());
      opt_g.step();
      l.g_total = lg.item<double>();
      l.g_adv = lg_adv.item<double>();
      l.g_style = lg_style.item<double>();
      l.g_curve = lg_curve.item<double>();
      l.g_bone = lg_bone.item<double>();
      l.g_acc = (f_cls.argmax(1) == style_fake).to(torch::kFloat).mean().item<double>();
    }
  return l;
}

struct Trainer {
  RunState st;
  torch::optim::Adam* opt_g = nullptr;
  torch::optim::Adam* opt_d = nullptr;
  std::mt19937_64 rng;
  double seconds = 0;  // training time before this process
  torch::Tensor lengths;
};

Status checkpoint_save(const std::string& run_dir, Trainer& t) {
  try {
    torch::serialize::OutputArchive ar, ag, ad, aog, aod;
    t.st.g->save(ag);
    t.st.d->save(ad);
    t.opt_g->save(aog);
    t.opt_d->save(aod);
    ar.write("G", ag);
    ar.write("D", ad);
    ar.write("opt_g", aog);
    ar.write("opt_d", aod);
    ar.write("iter", torch::tensor(static_cast<int64_t>(t.st.iter)));
    ar.write("seconds", torch::tensor(t.seconds));
    ar.write("pos_mean", t.st.pos_mean);
    ar.write("pos_std", t.st.pos_std);
    ar.write("rng", c10::IValue(rng_to_string(t.rng)));
    ar.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state());
    // Serialised in memory, so a full disk is an error of one write (the
    // temporary file removed, the old checkpoint kept), not an exception
    // thrown from LibTorch's file writer.
    std::ostringstream body;
    ar.save_to(body);
    const std::string b = body.str();
    char head[96];
    std::snprintf(head, sizeof head, "%s%zu %016llx\n", kCheckpointMagic, b.size(), static_cast<unsigned long long>(checksum64(b.data(), b.size())));
    Status st = file_write_atomic(run_dir + "/checkpoint.pt", head + b);
    if (!st) return errorf("writing the checkpoint of iteration %lld failed (%s); the previous checkpoint is intact", t.st.iter, st.message().c_str());
  } catch (const std::exception& e) {
    return errorf("writing the checkpoint failed: %s", e.what());
  }
  return Status();
}

// The LibTorch archive of run_dir/checkpoint.pt after checking its length and checksum.
Status checkpoint_bytes(const std::string& run_dir, std::string* body) {
  const std::string path = run_dir + "/checkpoint.pt";
  std::string bytes;
  MG_TRY(file_read(path, &bytes, kMaxDatasetBytes));
  const size_t nl = bytes.find('\n');
  const size_t m = sizeof kCheckpointMagic - 1;
  if (bytes.compare(0, 4, "PK\x03\x04") == 0) {  // written before checksums: readable, unverified
    std::fprintf(stderr, "warning: %s has no checksum (an older mg wrote it); it is read unverified\n", path.c_str());
    *body = std::move(bytes);
    return Status();
  }
  unsigned long long size = 0, sum = 0;
  char extra = 0;
  if (bytes.compare(0, m, kCheckpointMagic) != 0 || nl == std::string::npos || nl > 80 ||
      std::sscanf(bytes.substr(m, nl - m).c_str(), "%llu %llx%c", &size, &sum, &extra) != 2)
    return errorf("%s is not an mg checkpoint (its first line is not '%s<bytes> <checksum>')", path.c_str(), kCheckpointMagic);
  if (bytes.size() - nl - 1 != size)
    return errorf("%s is damaged: it holds %zu bytes after its first line, which says %llu (truncated?)", path.c_str(), bytes.size() - nl - 1, size);
  if (checksum64(bytes.data() + nl + 1, size) != sum)
    return errorf("%s is damaged: its checksum does not match (a changed or corrupted file); resume from a copy or start again", path.c_str());
  *body = bytes.substr(nl + 1);
  return Status();
}

Status meta_write(const std::string& run_dir, const Dataset& d, const RunState& st) {
  json dirs = json::array();
  for (const Vec3& v : d.skeleton.rest_dir) dirs.push_back({v.x, v.y, v.z});
  json m = {{"joints", d.skeleton.names}, {"parents", d.skeleton.parents}, {"bone_lengths", d.skeleton.bone_length},
            {"rest_dirs", dirs},          {"styles", d.styles},           {"fps", d.fps}};
  if (!st.gait.empty()) m["gait"] = json::parse(model_gait_format(st.gait, st.gait_exponent));
  if (!st.style_sources.empty()) m["style_sources"] = st.style_sources;
  return file_write_atomic(run_dir + "/meta.json", m.dump(1) + "\n");
}

Status meta_read(const std::string& run_dir, RunState* s) {
  std::string text;
  MG_TRY(file_read(run_dir + "/meta.json", &text, kMaxConfigBytes));
  json m = json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object()) return Status::error(run_dir + "/meta.json is not JSON");
  try {
    s->skeleton = Skeleton();
    s->skeleton.names = m.at("joints").get<std::vector<std::string>>();
    s->skeleton.parents = m.at("parents").get<std::vector<int>>();
    s->skeleton.bone_length = m.at("bone_lengths").get<std::vector<double>>();
    for (const json& v : m.at("rest_dirs")) s->skeleton.rest_dir.push_back({v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>()});
    s->styles = m.at("styles").get<std::vector<std::string>>();
    s->fps = m.at("fps").get<double>();
    s->gait.clear();
    if (m.contains("gait")) {
      Status st = model_gait_parse(m.at("gait").dump(), static_cast<int>(s->styles.size()), &s->gait, &s->gait_exponent);
      if (!st) return errorf("%s/meta.json: %s", run_dir.c_str(), st.message().c_str());
    }
    s->style_sources.clear();
    if (m.contains("style_sources")) {
      s->style_sources = m.at("style_sources").get<std::vector<std::string>>();
      if (s->style_sources.size() != s->styles.size()) return errorf("%s/meta.json: 'style_sources' does not match the styles", run_dir.c_str());
    }
  } catch (const std::exception& e) {
    return errorf("%s/meta.json: %s", run_dir.c_str(), e.what());
  }
  return Status();
}

Status models_make(RunState* s) {
  ModelConfig& mc = s->cfg.model;
  mc.num_joints = s->skeleton.size();
  mc.num_styles = static_cast<int>(s->styles.size());
  torch::manual_seed(s->cfg.train.seed);
  s->g = GenNet(mc);
  s->d = Discriminator(s->cfg.train.disc, mc.out_channels() + mc.input_rows(), mc.num_styles);
  return Status();
}

Status checkpoint_load(const std::string& run_dir, Trainer* t, bool with_opt) {
  std::string body;
  MG_TRY(checkpoint_bytes(run_dir, &body));
  try {
    torch::serialize::InputArchive ar, ag, ad;
    std::istringstream in_body(body);
    ar.load_from(in_body);
    ar.read("G", ag);
    ar.read("D", ad);
    t->st.g->load(ag);
    t->st.d->load(ad);
    torch::Tensor it, secs;
    ar.read("iter", it);
    ar.read("seconds", secs);
    t->st.iter = it.item<int64_t>();
    t->seconds = secs.item<double>();
    ar.read("pos_mean", t->st.pos_mean);
    ar.read("pos_std", t->st.pos_std);
    if (with_opt) {
      torch::serialize::InputArchive aog, aod;
      ar.read("opt_g", aog);
      ar.read("opt_d", aod);
      t->opt_g->load(aog);
      t->opt_d->load(aod);
      c10::IValue rs;
      ar.read("rng", rs);
      std::istringstream in(rs.toStringRef());
      in >> t->rng;
      torch::Tensor trng;
      ar.read("torch_rng", trng);
      at::Generator gen = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(gen.mutex());
      gen.set_state(trng);
    }
  } catch (const std::exception& e) {
    return errorf("cannot read %s/checkpoint.pt: %s", run_dir.c_str(), e.what());
  }
  return Status();
}

}  // namespace

Status train_bench_step_impl(const std::string& config_text, const Skeleton& skeleton, int batch, int reps, int num_styles, double* ms);

Status train_bench_step(const std::string& config_text, const Skeleton& skeleton, int batch, int reps, int num_styles, double* ms) {
  if (batch < 1 || batch > kMaxBatch) return errorf("--batch %d is outside [1, %d]", batch, kMaxBatch);
  if (reps < 1 || reps > 10000) return errorf("--reps %d is outside [1, 10000]", reps);
  try {
    return train_bench_step_impl(config_text, skeleton, batch, reps, num_styles, ms);
  } catch (const std::exception& e) {
    return errorf("the training step failed: %s", e.what());
  }
}

Status train_bench_step_impl(const std::string& config_text, const Skeleton& skeleton, int batch, int reps, int num_styles, double* ms) {
  Trainer t;
  MG_TRY(run_config_parse(config_text, &t.st.cfg));
  Skeleton& sk = t.st.skeleton;
  sk = skeleton;
  for (int j = 1; j < sk.size(); ++j) sk.bone_length[j] = 0.2;  // random data: any positive lengths
  for (int s = 0; s < num_styles; ++s) t.st.styles.push_back("s" + std::to_string(s));
  MG_TRY(models_make(&t.st));
  const ModelConfig& mc = t.st.cfg.model;
  const TrainConfig& tc = t.st.cfg.train;
  train_set_threads(tc.threads);
  t.st.pos_mean = torch::zeros({mc.out_channels()});
  t.st.pos_std = torch::ones({mc.out_channels()});
  torch::optim::Adam opt_g(t.st.g->parameters(), torch::optim::AdamOptions(tc.lr_g).betas({tc.beta1, tc.beta2}));
  torch::optim::Adam opt_d(t.st.d->parameters(), torch::optim::AdamOptions(tc.lr_d).betas({tc.beta1, tc.beta2}));
  Dist dist;
  auto lengths = torch::tensor(sk.bone_length).to(torch::kFloat);
  const int T = mc.window;
  Batch real{torch::randn({batch, mc.out_channels(), T}), torch::randn({batch, mc.input_rows(), T}), torch::randint(num_styles, {batch}, torch::kLong)};
  Batch cond{torch::randn({batch, mc.out_channels(), T}), torch::randn({batch, mc.input_rows(), T}), real.style};
  auto style_fake = torch::randint(num_styles, {batch}, torch::kLong);
  auto z = torch::randn({batch, mc.z_dim});
  std::vector<double> times;
  for (int i = 0; i < reps + 2; ++i) {
    auto a = std::chrono::steady_clock::now();
    train_step(t.st, opt_g, opt_d, dist, real, cond, style_fake, z, tc, lengths);
    double dt = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
    if (i >= 2) times.push_back(dt);
  }
  std::sort(times.begin(), times.end());
  *ms = times[times.size() / 2];
  return Status();
}

Status run_load(const std::string& run_dir, RunState* out) {
  std::string text;
  MG_TRY(file_read(run_dir + "/config.json", &text, kMaxConfigBytes));
  Trainer t;
  MG_TRY(run_config_parse(text, &t.st.cfg));
  MG_TRY(meta_read(run_dir, &t.st));
  MG_TRY(models_make(&t.st));
  MG_TRY(checkpoint_load(run_dir, &t, false));
  t.st.g->eval();
  t.st.d->eval();
  *out = t.st;
  return Status();
}

Status train_run_impl(const TrainOptions& o);

Status train_run(const TrainOptions& o) {
  try {
    return train_run_impl(o);
  } catch (const c10::Error& e) {
    return errorf("training failed: %s", e.what_without_backtrace());
  } catch (const std::exception& e) {
    return errorf("training failed: %s", e.what());
  }
}

Status train_run_impl(const TrainOptions& o) {
  Trainer t;
  std::string text;
  const int world = o.dist.world_size, rank = o.dist.rank;
  if (rank == 0) MG_TRY(mkdir_p(o.run_dir));
  const bool from = !o.from.empty();
  if (from) {
    // A second stage: the source run's state under the new training settings.
    std::string src_text;
    MG_TRY(file_read(o.from + "/config.json", &src_text, kMaxConfigBytes));
    MG_TRY(file_read(o.config_path, &text, kMaxConfigBytes));
    RunConfig src, dst;
    MG_TRY(run_config_parse(src_text, &src));
    MG_TRY(run_config_parse(text, &dst));
    if (model_config_to_json(src.model) != model_config_to_json(dst.model))
      return errorf("--from %s: its model section differs from %s's; a second stage keeps the model", o.from.c_str(), o.config_path.c_str());
    if (dst.train.disc.widths != src.train.disc.widths)
      return errorf("--from %s: its discriminator widths differ from %s's", o.from.c_str(), o.config_path.c_str());
  } else if (o.resume) {
    MG_TRY(file_read(o.run_dir + "/config.json", &text, kMaxConfigBytes));
  } else {
    MG_TRY(file_read(o.config_path, &text, kMaxConfigBytes));
  }
  MG_TRY(run_config_parse(text, &t.st.cfg));
  TrainConfig& tc = t.st.cfg.train;
  if (o.iters >= 0) tc.iters = o.iters;
  if (o.batch > 0) tc.batch = o.batch;
  if (tc.batch < 1 || tc.batch > kMaxBatch) return errorf("batch %d is outside [1, %d]", tc.batch, kMaxBatch);
  if (o.threads > 0) tc.threads = o.threads;
  train_set_threads(tc.threads);
  if (tc.batch % world != 0) return errorf("batch %d does not split over %d processes", tc.batch, world);
  // The run folder's config holds what the command line changed, so that
  // --resume (on any rank, at any world size) goes on with the same batch,
  // threads and target iteration without repeating the options.
  if (!o.resume && (o.iters >= 0 || o.batch > 0 || o.threads > 0)) {
    json j = json::parse(text, nullptr, false);
    if (j.is_object()) {
      if (!j.contains("train") || !j["train"].is_object()) j["train"] = json::object();
      if (o.iters >= 0) j["train"]["iters"] = tc.iters;
      if (o.batch > 0) j["train"]["batch"] = tc.batch;
      if (o.threads > 0) j["train"]["threads"] = tc.threads;
      text = j.dump(2) + "\n";
    }
  }
  Dist dist;
  MG_TRY(dist.init(o.dist));
  const bool writer = rank == 0;
  if (world > 1 && writer && !o.quiet)
    std::fprintf(stderr, "train: world size %d, rank %d, master %s:%d (%s)\n", world, rank, o.dist.master_addr.c_str(), o.dist.master_port,
                 o.dist.source.c_str());
  const int local = tc.batch / world;
  auto slice = [&](const torch::Tensor& x) { return x.slice(0, rank * local, (rank + 1) * local); };

  std::string bytes;
  MG_TRY(file_read_safetensors(o.data_path, &bytes, kMaxDatasetBytes));
  Dataset data;
  Status ds = dataset_parse(bytes, &data);
  if (!ds) return Status::error(o.data_path + ": " + ds.message());
  t.st.skeleton = data.skeleton;
  t.st.styles = data.styles;
  t.st.fps = data.fps;
  if (std::fabs(data.fps - t.st.cfg.model.fps) > 1e-6)
    return errorf("the dataset is at %g fps but the model config expects %g", data.fps, t.st.cfg.model.fps);
  MG_TRY(models_make(&t.st));
  const ModelConfig& mc = t.st.cfg.model;
  const int window = mc.window;

  TrainData td = train_data_build(data, tc, window, false);
  if (td.entries.empty()) return errorf("no training clip is at least %d frames long", window);
  {  // every take at its captured rate, shorter than a window or not (a 2 s take still has a gait)
    TrainConfig captured = tc;
    captured.speed_factors = {1.0};
    TrainData takes = train_data_build(data, captured, 2 * mc.time_multiple(), false);
    train_gait_stats(takes, static_cast<int>(data.styles.size()), data.fps, &t.st.gait, &t.st.gait_exponent);
    const int S = static_cast<int>(data.styles.size());
    std::vector<float> table;  // training takes only
    if (mc.phase) {
      table = train_stance_table(takes, data.skeleton, data.fps, S);
      train_stance_set(table, &t.st.gait);
    }
    train_data_add_test(data, captured, 2 * mc.time_multiple(), &takes);
    train_take_spreads(takes, data.skeleton, data.fps, train_top_factor(tc), &t.st.gait);
    if (tc.foot_stance) {
      if (!mc.phase) return Status::error("train 'foot_stance' needs a model with a gait phase ('phase': true)");
      t.st.stance = torch::tensor(table).view({S, 2, kStanceBins});
      if (!o.quiet && writer)
        for (int s = 0; s < S; ++s)
          for (int k = 0; k < 2; ++k) {
            std::fprintf(stderr, "train: planted %s %s:", data.styles[s].c_str(), k ? "right" : "left");
            for (int b = 0; b < kStanceBins; ++b) std::fprintf(stderr, " %2.0f", 100 * table[(s * 2 + k) * kStanceBins + b]);
            std::fprintf(stderr, "\n");
          }
    }
  }
  t.st.style_sources = dataset_style_sources(data);
  if (!o.quiet && writer && mc.phase) {
    std::fprintf(stderr, "train: gait: cadence ~ speed^%.2f;", t.st.gait_exponent);
    for (size_t s = 0; s < data.styles.size(); ++s)
      std::fprintf(stderr, " %s %.2f m/s %.2f steps/s (sd %.2f)%s", data.styles[s].c_str(), t.st.gait[s].speed, t.st.gait[s].cadence,
                   t.st.gait[s].spread, s + 1 < data.styles.size() ? "," : "\n");
  }

  torch::optim::Adam opt_g(t.st.g->parameters(), torch::optim::AdamOptions(tc.lr_g).betas({tc.beta1, tc.beta2}));
  torch::optim::Adam opt_d(t.st.d->parameters(), torch::optim::AdamOptions(tc.lr_d).betas({tc.beta1, tc.beta2}));
  t.opt_g = &opt_g;
  t.opt_d = &opt_d;
  t.rng.seed(tc.seed);

  if (o.resume || from) {
    MG_TRY(checkpoint_load(from ? o.from : o.run_dir, &t, true));
    if (from && writer) {  // the new run folder: the new config, the data's metadata and the source's log so far
      std::string log;
      MG_TRY(file_read(o.from + "/log.csv", &log, kMaxLogBytes));
      MG_TRY(file_write_atomic(o.run_dir + "/config.json", text));
      MG_TRY(meta_write(o.run_dir, data, t.st));
      MG_TRY(file_write_atomic(o.run_dir + "/log.csv", log));
    }
  } else {
    // Normalisation statistics of path-frame poses over training windows (speed factor 1 and others alike).
    std::vector<float> mean, stdv;
    train_pose_stats(td, &mean, &stdv);
    t.st.pos_mean = torch::tensor(mean);
    t.st.pos_std = torch::tensor(stdv);
    if (writer) {
      MG_TRY(file_write_atomic(o.run_dir + "/config.json", text));
      MG_TRY(meta_write(o.run_dir, data, t.st));
      MG_TRY(file_write_atomic(o.run_dir + "/log.csv", std::string(kLogHeader) + "\n"));
    }
  }
  t.lengths = torch::tensor(t.st.skeleton.bone_length).to(torch::kFloat);

  // Keep the log consistent with the checkpoint: drop rows written after it.
  if (writer) {
    std::string log;
    if (file_read(o.run_dir + "/log.csv", &log, kMaxLogBytes).ok()) {
      std::istringstream in(log);
      std::string line, kept;
      while (std::getline(in, line)) {
        if (kept.empty() || std::atoll(line.c_str()) <= t.st.iter) kept += line + "\n";
      }
      MG_TRY(file_write_atomic(o.run_dir + "/log.csv", kept.empty() ? std::string(kLogHeader) + "\n" : kept));
    }
  }

  Sampler sampler(td, window, mc.input_rows(), t.st.pos_mean, t.st.pos_std);
  long long d_params = 0;
  for (const torch::Tensor& p : t.st.d->parameters()) d_params += p.numel();
  if (!o.quiet && writer) {
    std::fprintf(stderr,
                 "train: %s: G %lld parameters, %.1f MMAC per 10 s clip (%d frames), %.1f MMAC per %d-frame window; "
                 "D %lld parameters; %zu windows sources, %d of %zu styles; batch %d; threads %d\n",
                 mc.name.c_str(), static_cast<long long>(model_parameters(mc)), model_macs(mc, static_cast<int>(std::ceil(mc.fps * 10 / mc.time_multiple())) * mc.time_multiple()) / 1e6,
                 static_cast<int>(mc.fps * 10), model_macs(mc, window) / 1e6, window,
                 d_params,
                 td.entries.size(), sampler.styles_available(), data.styles.size(), tc.batch, tc.threads);
    if (world > 1) std::fprintf(stderr, "train: data parallel over %d processes, %d windows each\n", world, local);
  }

  // A fresh run (or a new stage) has a checkpoint from its start, so even an
  // immediate interruption leaves something to resume and export.
  if (writer && !o.resume) MG_TRY(checkpoint_save(o.run_dir, t));

  g_signal = 0;
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  // A signal is honoured between iterations; one that still runs
  // kSignalGraceSeconds later (a huge batch) is abandoned, since the
  // checkpoint on disk is whole. Not while a checkpoint is being written.
  struct Watchdog {
    std::atomic<bool> done{false}, saving{false};
    std::atomic<long long> saved_iter{0};
    std::thread thread;
    ~Watchdog() {  // also on an exception out of the loop
      done = true;
      if (thread.joinable()) thread.join();
    }
  } dog;
  dog.saved_iter = t.st.iter;
  dog.thread = std::thread([&dog] {
    double waited = 0;
    while (!dog.done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      waited = g_signal && !dog.saving ? waited + 0.1 : 0;
      if (waited > kSignalGraceSeconds) {
        std::fprintf(stderr, "\ntrain: the iteration did not finish within %.0f s of the signal; stopped without saving; the checkpoint of iteration %lld is intact\n",
                     kSignalGraceSeconds, dog.saved_iter.load());
        std::_Exit(128 + g_signal);
      }
    }
  });
  Progress bar("train", tc.iters);
  const long long start_iter = t.st.iter;
  auto last_ckpt = std::chrono::steady_clock::now();
  std::string log_buf;
  Losses acc;
  int acc_n = 0;
  Status result;
  t.st.g->train();
  t.st.d->train();
  while (t.st.iter < tc.iters) {
    // Every rank draws the whole batch (same RNG streams) and keeps its slice.
    const int B = tc.batch;
    Batch real = sampler.real(B, t.rng);
    Batch cond = sampler.any(B, t.rng);
    auto style_fake = torch::randint(static_cast<int64_t>(data.styles.size()), {B}, torch::kLong);
    if (mc.phase) train_fake_phase(t.st, style_fake, &cond.feat, t.rng);
    auto z = torch::randn({B, mc.z_dim});
    if (world > 1) {
      real = {slice(real.pose), slice(real.feat), slice(real.style)};
      cond = {slice(cond.pose), slice(cond.feat), slice(cond.style)};
      style_fake = slice(style_fake);
      z = slice(z);
    }

    Losses l;
    try {
      l = train_step(t.st, opt_g, opt_d, dist, real, cond, style_fake, z, tc, t.lengths);
    } catch (const std::exception& e) {
      if (world == 1) throw;
      result = errorf("rank %d: iteration %lld: a peer stopped or did not answer within %g s (%s)%s", rank, t.st.iter + 1, o.dist.timeout_s,
                      first_line(e.what()).c_str(), writer ? "; the last checkpoint is kept" : "");
      break;
    }
    if (!std::isfinite(l.g_total) || !std::isfinite(l.d_total)) {
      result = errorf("losses became non-finite at iteration %lld (G %g, D %g); the last checkpoint is kept", t.st.iter + 1, l.g_total, l.d_total);
      break;
    }
    ++t.st.iter;
    double* a = &acc.d_total;
    const double* b = &l.d_total;
    for (size_t k = 0; k < sizeof(Losses) / sizeof(double); ++k) a[k] += b[k];
    ++acc_n;
    double secs = t.seconds + bar.elapsed_s();
    if (t.st.iter % tc.log_every == 0 || t.st.iter == tc.iters) {
      for (size_t k = 0; k < sizeof(Losses) / sizeof(double); ++k) a[k] /= acc_n;
      log_buf += losses_csv(t.st.iter, secs, acc);
      char note[200];
      double its = (t.st.iter - start_iter) / std::max(bar.elapsed_s(), 1e-9);
      std::snprintf(note, sizeof note, "%.2f it/s D %.3f G %.3f adv %.3f sty %.3f curve %.2fcm bone %.2f%%", its, acc.d_total,
                    acc.g_total, acc.g_adv, acc.g_style, acc.g_curve, acc.g_bone);
      if (!o.quiet && writer) bar.update(t.st.iter, note);
      acc = Losses();
      acc_n = 0;
    }
    bool time_ckpt = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_ckpt).count() > tc.checkpoint_minutes * 60;
    bool iter_ckpt = tc.checkpoint_every > 0 && t.st.iter % tc.checkpoint_every == 0;
    if (!writer) {
      if (g_signal) break;
    } else if (time_ckpt || iter_ckpt || g_signal || t.st.iter == tc.iters) {
      t.seconds = secs;
      std::string log;
      MG_TRY(file_read(o.run_dir + "/log.csv", &log, kMaxLogBytes));
      dog.saving = true;
      Status ss = file_write_atomic(o.run_dir + "/log.csv", log + log_buf);
      log_buf.clear();
      if (ss) ss = checkpoint_save(o.run_dir, t);
      if (ss) dog.saved_iter = t.st.iter;
      dog.saving = false;
      if (!ss) {
        result = ss;
        break;
      }
      t.seconds -= bar.elapsed_s();  // seconds is "before this process" plus elapsed
      last_ckpt = std::chrono::steady_clock::now();
      if (g_signal) break;
    }
  }
  dog.done = true;
  if (dog.thread.joinable()) dog.thread.join();
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  if (!o.quiet) std::fprintf(stderr, "\n");
  if (!result) return result;
  if (g_signal) {
    std::fprintf(stderr, "train: stopped by signal at iteration %lld; checkpoint saved. Continue with --resume.\n", t.st.iter);
    return Status();
  }
  std::string log;
  if (writer && file_read(o.run_dir + "/log.csv", &log, kMaxLogBytes).ok()) {
    std::string svg;
    if (plot_losses_svg(log, &svg).ok()) MG_TRY(file_write_atomic(o.run_dir + "/loss.svg", svg));
  }
  if (!o.quiet && writer) std::fprintf(stderr, "train: done, %lld iterations, %s of training\n", t.st.iter, format_duration(t.seconds + bar.elapsed_s()).c_str());
  if (!o.quiet && writer && world > 1 && t.st.iter > start_iter)
    std::fprintf(stderr, "train: all-reduce: %.2f MB of gradients per iteration, %.2f ms per iteration (mean over %lld)\n",
                 dist.allreduce_bytes() / 1e6 / (t.st.iter - start_iter), dist.allreduce_ms() / (t.st.iter - start_iter), t.st.iter - start_iter);
  return Status();
}

}  // namespace mg
