#include "gait.h"

#include <algorithm>
#include <cmath>

#include "curve.h"
#include "noise.h"

namespace mg {

GaitJoints gait_joints(const Skeleton& s) {
  GaitJoints g;
  const char* side[2] = {"Left", "Right"};
  for (int k = 0; k < 2; ++k) {
    std::string p = side[k];
    g.hip[k] = s.find(p + "UpLeg");
    g.knee[k] = s.find(p + "Leg");
    g.ankle[k] = s.find(p + "Foot");
    g.toe[k] = s.find(p + "Toe");
    g.hand[k] = s.find(p + "Hand");
  }
  g.neck = s.find("Neck");
  g.ok = true;
  for (int k = 0; k < 2; ++k)
    if (g.hip[k] < 0 || g.knee[k] < 0 || g.ankle[k] < 0 || g.toe[k] < 0) g.ok = false;
  return g;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * (v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

namespace {

Vec3 forward_of(double heading) { return {std::sin(heading), 0, std::cos(heading)}; }

}  // namespace

void gait_lead(const GaitJoints& gj, const Vec3* p, int J, const double* heading, int T, std::vector<double>* lead) {
  lead->assign(static_cast<size_t>(std::max(T, 0)), 0.0);
  if (!gj.ok) return;
  for (int t = 0; t < T; ++t) {
    const Vec3* f = p + static_cast<size_t>(t) * J;
    (*lead)[t] = dot(f[gj.ankle[0]] - f[gj.ankle[1]], forward_of(heading[t]));
  }
}

int gait_phase(const double* lead, int T, double fallback_rate, std::vector<double>* phase, std::vector<int>* events) {
  phase->assign(static_cast<size_t>(std::max(T, 0)), 0.0);
  if (T <= 0) return 0;
  std::vector<double> s(T);
  for (int t = 0; t < T; ++t) s[t] = (lead[std::max(t - 1, 0)] + 2 * lead[t] + lead[std::min(t + 1, T - 1)]) / 4;
  // Extremes: +1 for a left-ahead maximum, -1 for a right-ahead minimum.
  const double amp = 0.01;
  std::vector<std::pair<int, int>> ev;  // frame, sign
  for (int t = 1; t + 1 < T; ++t) {
    int sign = 0;
    if (s[t] >= s[t - 1] && s[t] > s[t + 1] && s[t] > amp) sign = 1;
    if (s[t] <= s[t - 1] && s[t] < s[t + 1] && s[t] < -amp) sign = -1;
    if (!sign) continue;
    if (!ev.empty() && ev.back().second == sign) {  // same kind twice: keep the more extreme
      if (std::fabs(s[t]) > std::fabs(s[ev.back().first])) ev.back().first = t;
      continue;
    }
    ev.push_back({t, sign});
  }
  const int n = static_cast<int>(ev.size());
  if (events) {
    events->clear();
    for (const auto& e : ev) events->push_back(e.first);
  }
  if (n < 2) {
    const double base = n == 1 ? (ev[0].second > 0 ? 0.0 : 0.5) - ev[0].first * fallback_rate : 0.0;
    for (int t = 0; t < T; ++t) (*phase)[t] = base + t * fallback_rate;
    return n;
  }
  std::vector<double> val(n);
  val[0] = ev[0].second > 0 ? 0.0 : 0.5;
  for (int k = 1; k < n; ++k) val[k] = val[k - 1] + 0.5;
  int k = 0;
  for (int t = 0; t < T; ++t) {
    while (k + 2 < n && ev[k + 1].first <= t) ++k;
    const double t0 = ev[k].first, t1 = ev[k + 1].first;
    (*phase)[t] = val[k] + (t - t0) / (t1 - t0) * (val[k + 1] - val[k]);
  }
  return n;
}

void gait_phase_features(const double* phase, int T, float* out) {
  for (int t = 0; t < T; ++t) {
    const double a = 2 * kPi * phase[t];
    const double rate = T < 2 ? 0.0 : t + 1 < T ? phase[t + 1] - phase[t] : phase[t] - phase[t - 1];
    out[t * kPhaseFeatures + 0] = static_cast<float>(std::sin(a));
    out[t * kPhaseFeatures + 1] = static_cast<float>(std::cos(a));
    out[t * kPhaseFeatures + 2] = static_cast<float>(rate * 10);
  }
}

int gait_stance_bin(double phase) { return std::clamp(static_cast<int>((phase - std::floor(phase)) * kStanceBins), 0, kStanceBins - 1); }

double gait_planted(const std::vector<float>& stance, int side, double phase) {
  if (stance.size() != 2 * kStanceBins || !std::isfinite(phase)) return 1.0;
  return stance[static_cast<size_t>(side) * kStanceBins + gait_stance_bin(phase)];
}

double gait_cadence(const GaitStyle& g, double exponent, double v) {
  const double ref = std::max(g.speed, 0.05);
  return g.cadence * std::pow(std::clamp(v, 0.05, 5.0) / ref, exponent);
}

double gait_swing_height(const GaitStyle& g, double v) {
  const double ratio = std::clamp(v, 0.05, 5.0) / std::max(g.speed, 0.05);
  return ratio > 1 ? g.swing_height * std::pow(ratio, kSwingHeightExponent) : g.swing_height;
}

double gait_knee_gain(const GaitStyle& g, double v) {
  if (!(g.speed_top > 0) || !(g.knee_exponent > 0) || !(v > g.speed_top)) return 1;
  return std::min(std::pow(std::min(v, 5.0) / g.speed_top, g.knee_exponent), kMaxKneeGain);
}

double gait_plan_cadence(const GaitPlan& p, double v) {
  const double c = gait_cadence(p.gait, p.exponent, v);
  return p.max_step > 0 ? std::max(c, std::clamp(v, 0.05, 5.0) / p.max_step) : c;
}

void gait_plan_phase(const GaitPlan& p, const double* speed, int T, double fps, std::vector<double>* phase) {
  phase->assign(static_cast<size_t>(std::max(T, 0)), p.phase0);
  for (int t = 1; t < T; ++t) (*phase)[t] = (*phase)[t - 1] + gait_plan_cadence(p, speed[t - 1]) / 2 / fps;
  if (!(p.step_sd > 0) || T < 2) return;
  // Steps of the plain plan, with room for the faster ones (n is clamped to +-3).
  const double sd = std::min(p.step_sd, 0.2);
  const int steps = static_cast<int>(std::ceil(((*phase)[T - 1] - p.phase0) * 2 * std::exp(3 * sd))) + 3;
  std::vector<float> n(static_cast<size_t>(steps));
  normal_noise(p.step_seed, steps, n.data());
  for (float& x : n) x = std::clamp(x, -3.f, 3.f);
  for (int t = 1; t < T; ++t) {
    const double s = ((*phase)[t - 1] - p.phase0) * 2;  // steps so far
    const int k = std::clamp(static_cast<int>(s), 0, steps - 2);
    const double f = std::clamp(s - k, 0.0, 1.0), e = f * f * (3 - 2 * f);
    const double rate = gait_plan_cadence(p, speed[t - 1]) / 2 / fps * std::exp(sd * (n[k] + (n[k + 1] - n[k]) * e));
    (*phase)[t] = (*phase)[t - 1] + rate;
  }
}

void gait_plan_phase(const GaitStyle& g, double exponent, const double* speed, int T, double fps, double phase0, std::vector<double>* phase,
                     double step_sd, uint32_t step_seed) {
  GaitPlan p;
  p.gait = g;
  p.exponent = exponent;
  p.phase0 = phase0;
  p.step_sd = step_sd;
  p.step_seed = step_seed;
  gait_plan_phase(p, speed, T, fps, phase);
}

double foot_pitch(Vec3 ankle, Vec3 toe) {
  const Vec3 d = toe - ankle;
  return std::atan2(-d.y, std::hypot(d.x, d.z)) * 180 / kPi;
}

void gait_swing_heights(const Skeleton& sk, const Vec3* p, int T, double fps, std::vector<double>* heights, double min_speed) {
  const int J = sk.size();
  GaitJoints gj = gait_joints(sk);
  if (T < 2 || !gj.ok) return;
  for (int k = 0; k < 2; ++k)
    for (int t = 0; t < T; ++t) {
      const int a0 = std::max(t - 1, 0), a1 = std::min(t + 1, T - 1), toe = gj.toe[k];
      const Vec3 v = (p[static_cast<size_t>(a1) * J + toe] - p[static_cast<size_t>(a0) * J + toe]) * (fps / (a1 - a0));
      if (std::hypot(v.x, v.z) > min_speed) heights->push_back(p[static_cast<size_t>(t) * J + toe].y);
    }
}

void gait_ankle_heights(const Skeleton& sk, const Vec3* p, int T, std::vector<double>* heights) {
  const int J = sk.size();
  GaitJoints gj = gait_joints(sk);
  if (!gj.ok) return;
  for (int k = 0; k < 2; ++k)
    for (int t = 0; t < T; ++t) heights->push_back(p[static_cast<size_t>(t) * J + gj.ankle[k]].y);
}

GaitMeasures gait_measure(const Skeleton& sk, const Vec3* p, int T, double fps, int lag) {
  GaitMeasures m;
  const int J = sk.size();
  GaitJoints gj = gait_joints(sk);
  if (T < 3 || !gj.ok) return m;
  auto P = [&](int t, int j) { return p[static_cast<size_t>(t) * J + j]; };
  std::vector<Vec3> root(T), path;
  for (int t = 0; t < T; ++t) root[t] = {P(t, gj.root).x, 0, P(t, gj.root).z};
  path_smooth(root.data(), T, 0.4 * fps, &path);
  std::vector<double> heading;
  path_headings(path.data(), T, &heading);
  // The root's displacement over 1 s windows: the speed a user would draw the
  // path at, without the hips' sway (about one stride per second).
  const int k = std::max(1, std::min(T - 1, static_cast<int>(std::lround(fps))));
  double disp = 0;
  for (int t = 0; t + k < T; ++t) disp += std::hypot(root[t + k].x - root[t].x, root[t + k].z - root[t].z);
  m.speed = disp / (T - k) / (k / fps);

  std::vector<double> lead, phase;
  std::vector<int> ev;
  gait_lead(gj, p, J, heading.data(), T, &lead);
  m.steps = gait_phase(lead.data(), T, 0, &phase, &ev);
  if (m.steps >= 2) m.cadence = (m.steps - 1) / ((ev.back() - ev.front()) / fps);  // one step between extremes
  if (m.steps >= 6) {
    std::vector<double> at;
    for (int f : ev) {
      double x = f;
      if (f > 0 && f + 1 < T) {
        const double a = lead[f - 1], b = lead[f], c = lead[f + 1], den = a - 2 * b + c;
        if (std::fabs(den) > 1e-12) x += std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
      }
      at.push_back(x);
    }
    double mean = 0, q = 0;
    const size_t n = at.size() - 1;
    for (size_t i = 0; i < n; ++i) mean += (at[i + 1] - at[i]) / n;
    for (size_t i = 0; i < n; ++i) q += (at[i + 1] - at[i] - mean) * (at[i + 1] - at[i] - mean);
    m.step_cv = std::sqrt(q / (n - 1)) / mean;
  }

  double knee = 0, still = 0, swing = 0, cspeed = 0;
  std::vector<double> lowest(T);
  for (int t = 0; t < T; ++t) lowest[t] = std::min(P(t, gj.toe[0]).y, P(t, gj.toe[1]).y);
  int contact_frames = 0, hover_frames = 0, tiptoe_frames = 0;
  for (int k = 0; k < 2; ++k) {
    std::vector<double> flex(T), fore(T), cs;
    int still_n = 0;
    for (int t = 0; t < T; ++t) {
      Vec3 a = P(t, gj.knee[k]) - P(t, gj.hip[k]), b = P(t, gj.ankle[k]) - P(t, gj.knee[k]);
      double c = dot(a, b) / std::max(norm(a) * norm(b), 1e-12);
      flex[t] = std::acos(std::clamp(c, -1.0, 1.0)) * 180 / kPi;
      if (gj.hand[k] >= 0) fore[t] = dot(P(t, gj.hand[k]) - P(t, gj.root), forward_of(heading[t]));
      const int a0 = std::max(t - 1, 0), a1 = std::min(t + 1, T - 1);
      Vec3 v = (P(a1, gj.toe[k]) - P(a0, gj.toe[k])) * (fps / (a1 - a0));
      if (norm(v) < kToeStillSpeed) ++still_n;
      const double y = P(t, gj.toe[k]).y;
      hover_frames += y > kHoverLow && y < kHoverHigh && std::hypot(v.x, v.z) < kHoverSpeed;
      tiptoe_frames += y < kTiptoeHeight && foot_pitch(P(t, gj.ankle[k]), P(t, gj.toe[k])) > kMaxFootPitch;
      if (P(t, gj.toe[k]).y < 0.03) {
        cs.push_back(std::hypot(v.x, v.z) * 100);
        ++contact_frames;
      }
    }
    knee += (percentile(flex, 0.95) - percentile(flex, 0.05)) / 2;
    if (gj.hand[k] >= 0) swing += (percentile(fore, 0.95) - percentile(fore, 0.05)) * 100 / 2;
    still += double(still_n) / T / 2;
    cspeed = std::max(cspeed, cs.empty() ? 0.0 : percentile(cs, 0.5));
  }
  m.knee_range = knee;
  m.toe_still = still;
  m.arm_swing = swing;
  m.contact_speed = cspeed;
  m.contact_share = double(contact_frames) / (2.0 * T);
  std::vector<double> fast;  // the heights of toes faster than kScuffSpeed
  gait_swing_heights(sk, p, T, fps, &fast);
  m.scuff = fast.empty() ? 0.0 : 100.0 * std::count_if(fast.begin(), fast.end(), [](double y) { return y < kScuffHeight; }) / fast.size();
  std::vector<double> mid;
  gait_swing_heights(sk, p, T, fps, &mid, kSwingFast);
  m.swing_height = mid.empty() ? NAN : 100 * percentile(mid, 0.25);
  std::vector<double> ankles;
  gait_ankle_heights(sk, p, T, &ankles);
  m.ankle_low = 100 * percentile(ankles, 0.01);
  m.hover = 100.0 * hover_frames / (2.0 * T);
  m.tiptoe = 100.0 * tiptoe_frames / (2.0 * T);
  double pen = 0;
  int flight = 0;
  std::vector<double> above(T);
  for (int t = 0; t < T; ++t) {
    pen += std::max(0.0, -lowest[t]);
    above[t] = std::max(0.0, lowest[t]);
    flight += lowest[t] > kFlightHeight;
  }
  m.flight = 100.0 * flight / T;
  m.penetration = pen / T * 100;
  m.float_height = percentile(above, 0.5) * 100;

  std::vector<double> acc;
  acc.reserve(static_cast<size_t>(T) * J);
  for (int t = 1; t + 1 < T; ++t) {
    bool spike = false;
    for (int j = 0; j < J; ++j) {
      double a = norm(P(t + 1, j) - P(t, j) * 2 + P(t - 1, j)) * fps * fps;
      acc.push_back(a);
      spike |= a > 100;
    }
    m.spike_frames += spike;
  }
  m.accel_p99 = percentile(acc, 0.99);

  // Poses root-relative in each frame's own heading, so a turn is not a change of pose.
  std::vector<Vec3> local(static_cast<size_t>(T) * J);
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < J; ++j) local[static_cast<size_t>(t) * J + j] = path_to_local(P(t, j) - root[t], Vec3{}, heading[t]);
  auto repetition = [&](int lag) {
    std::vector<double> d;
    for (int t = 0; t + lag < T; ++t) {
      double worst = 0;
      for (int j = 0; j < J; ++j) worst = std::max(worst, norm(local[static_cast<size_t>(t) * J + j] - local[static_cast<size_t>(t + lag) * J + j]));
      d.push_back(worst * 100);
    }
    return percentile(d, 0.5);
  };
  if (lag > 0 && lag < T) m.repetition = repetition(lag);
  m.closest_repetition = NAN;
  for (int l = std::max(1, static_cast<int>(std::lround(kRepeatMinSeconds * fps))); l <= std::lround(kRepeatMaxSeconds * fps) && l < T; ++l) {
    const double r = repetition(l);
    if (!(r >= m.closest_repetition)) {
      m.closest_repetition = r;
      m.closest_lag = l / fps;
    }
  }
  double lean = 0;
  if (gj.neck >= 0) {
    for (int t = 0; t < T; ++t) {
      Vec3 u = P(t, gj.neck) - P(t, gj.root);
      lean += std::atan2(dot(u, forward_of(heading[t])), u.y) * 180 / kPi;
    }
    m.lean = lean / T;
  }
  return m;
}

}  // namespace mg
