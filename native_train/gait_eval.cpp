#include "gait_eval.h"

#include <algorithm>
#include <cmath>

#include "curve.h"
#include "style.h"

namespace mg {

std::vector<DrawnPath> drawn_paths() {
  std::vector<DrawnPath> p;
  p.push_back({"line", {0, 0, 0, 12}});
  DrawnPath circle{"circle", {}};
  for (int i = 0; i <= 16; ++i) circle.xz.insert(circle.xz.end(), {2.5 * std::sin(i * kPi / 8), 2.5 - 2.5 * std::cos(i * kPi / 8)});
  p.push_back(circle);
  DrawnPath s{"s-curve", {}};
  for (int i = 0; i <= 12; ++i) s.xz.insert(s.xz.end(), {1.5 * std::sin(i * kPi / 6), i * 1.0});
  p.push_back(s);
  p.push_back({"corners", {0, 0, 0, 4, 4, 4, 4, 8, 0, 8}});
  return p;
}

double trajectory_error(const Vec3* pos, int J, const Vec3* path, int T, double fps) {
  const int r = static_cast<int>(fps);
  double sum = 0;
  for (int f = 0; f < T; ++f) {
    Vec3 h = pos[static_cast<size_t>(f) * J];
    double best = 1e9;
    for (int g = std::max(0, f - r); g < std::min(T, f + r + 1); ++g) best = std::min(best, std::hypot(h.x - path[g].x, h.z - path[g].z));
    sum += best;
  }
  return sum / std::max(1, T);
}

Status drawn_walk(const Model& m, Walker& walker, const DrawnPath& p, const StyleSpec& style, double speed, uint32_t seed,
                  DrawnWalk* out) {
  DrawnWalk d;
  WalkOptions wo;
  const bool known = style_gait(m, style, seed, 1.0f, &wo.gait);
  d.natural = speed <= 0;
  d.speed = style_walk_speed(speed, known, wo.gait);
  CurveOptions co;
  co.speed = d.speed;
  co.fps = m.config.fps;
  CurveSamples c;
  MG_TRY(curve_resample(p.xz.data(), p.xz.size() / 2, co, &c));
  std::vector<float> w;
  style_walk(walker.generator(), m, style, seed, 1.0f, c.num_frames(), &w, &wo);
  MG_TRY(walker.generate(c, w.data(), wo, &d.walk));
  const Walk& wk = d.walk;
  const int lag = m.config.time_multiple();
  d.g15 = gait_measure(m.skeleton, wk.positions.data(), wk.frames, wk.fps, lag);
  WalkFrames f30;
  MG_TRY(walk_resample(wk, m.skeleton, 30, &f30));
  d.g30 = gait_measure(m.skeleton, f30.positions.data(), f30.frames, f30.fps, static_cast<int>(std::lround(lag * 30 / wk.fps)));
  d.trajectory_error = trajectory_error(wk.positions.data(), wk.joints, wk.path.data(), wk.frames, wk.fps);
  *out = std::move(d);
  return Status();
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  if (v.size() % 2) return v[h];
  return (v[h] + *std::max_element(v.begin(), v.begin() + h)) / 2;
}

double within_style_slope(const StyleGroups& groups, double lo, double hi, double fallback) {
  double sxy = 0, sxx = 0;
  for (const auto& g : groups) {
    double mx = 0, my = 0;
    for (const auto& p : g) mx += p.first / g.size(), my += p.second / g.size();
    for (const auto& p : g) sxy += (p.first - mx) * (p.second - my), sxx += (p.first - mx) * (p.first - mx);
  }
  return sxx > 1e-3 ? std::clamp(sxy / sxx, lo, hi) : fallback;
}

std::vector<double> within_style_sd(const StyleGroups& groups, double slope) {
  std::vector<double> out;
  for (const auto& g : groups) {
    if (g.size() < 2) {
      out.push_back(NAN);
      continue;
    }
    double mx = 0, my = 0, ss = 0;
    for (const auto& p : g) mx += p.first / g.size(), my += p.second / g.size();
    for (const auto& p : g) {
      const double r = (p.second - my) - slope * (p.first - mx);
      ss += r * r;
    }
    out.push_back(std::sqrt(ss / (g.size() - 1)));
  }
  return out;
}

}  // namespace mg
