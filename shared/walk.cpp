#include "walk.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace mg {

Status Walker::init(const Model& model, Backend backend, int window, int threads) {
  const int m = model.config.time_multiple();
  if (window < 2 * m) window = 2 * m;
  window = (window + m - 1) / m * m;
  MG_TRY(gen_.init(model, window, backend, threads));
  model_ = &model;
  window_ = window;
  feat_.assign(static_cast<size_t>(3) * window, 0.f);
  return Status();
}

namespace {

int find_joint(const Skeleton& s, const char* name) { return s.find(name); }

Vec3 unitv(Vec3 v) {
  double n = norm(v);
  return n > 1e-12 ? v * (1.0 / n) : Vec3{0, 1, 0};
}

// Moves the ankle to `target` keeping hip fixed and bone lengths; the knee
// stays in the plane of hip, target and its old position.
void two_bone_ik(Vec3 hip, Vec3* knee, Vec3* ankle, Vec3 target) {
  double l1 = norm(*knee - hip), l2 = norm(*ankle - *knee);
  Vec3 d = target - hip;
  double dist = std::clamp(norm(d), std::fabs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  Vec3 u = unitv(d);
  double a = (l1 * l1 - l2 * l2 + dist * dist) / (2 * dist);
  double r = std::sqrt(std::max(l1 * l1 - a * a, 0.0));
  Vec3 pole = (*knee - hip) - u * dot(*knee - hip, u);
  if (norm(pole) < 1e-9) pole = Vec3{0, 0, 1} - u * u.z;
  pole = unitv(pole);
  *knee = hip + u * a + pole * r;
  *ankle = hip + u * dist;
}

}  // namespace

void walk_foot_cleanup(const Skeleton& s, const WalkOptions& opt, Walk* w) {
  const int T = w->frames, J = w->joints;
  w->contact.assign(static_cast<size_t>(T) * 2, 0);
  const char* names[2][4] = {{"LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToe"}, {"RightUpLeg", "RightLeg", "RightFoot", "RightToe"}};
  for (int side = 0; side < 2; ++side) {
    int hip = find_joint(s, names[side][0]), knee = find_joint(s, names[side][1]), ank = find_joint(s, names[side][2]),
        toe = find_joint(s, names[side][3]);
    if (hip < 0 || knee < 0 || ank < 0 || toe < 0 || T < 3) continue;
    auto P = [&](int f, int j) -> Vec3& { return w->positions[static_cast<size_t>(f) * J + j]; };
    std::vector<uint8_t> c(T, 0);
    for (int f = 0; f < T; ++f) {
      int a = std::max(f - 1, 0), b = std::min(f + 1, T - 1);
      Vec3 v = (P(b, toe) - P(a, toe)) * (w->fps / std::max(b - a, 1));
      c[f] = P(f, toe).y < opt.contact_height && std::hypot(v.x, v.z) < opt.contact_speed;
    }
    for (int f = 1; f + 1 < T; ++f)  // fill one-frame gaps, drop one-frame contacts
      if (!c[f] && c[f - 1] && c[f + 1]) c[f] = 1;
    for (int f = 1; f + 1 < T; ++f)
      if (c[f] && !c[f - 1] && !c[f + 1]) c[f] = 0;
    if (!opt.foot_cleanup) {
      for (int f = 0; f < T; ++f) w->contact[static_cast<size_t>(f) * 2 + side] = c[f];
      continue;
    }
    // Per contact segment: an anchor for the toe, blended in and out.
    std::vector<double> weight(T, 0.0);
    std::vector<Vec3> shift(T);
    for (int f = 0; f < T;) {
      if (!c[f]) { ++f; continue; }
      int e = f;
      while (e < T && c[e]) ++e;
      Vec3 anchor;
      for (int k = f; k < e; ++k) anchor = anchor + P(k, toe);
      anchor = anchor * (1.0 / (e - f));
      for (int k = std::max(0, f - opt.blend_frames); k < std::min(T, e + opt.blend_frames); ++k) {
        double wt = k < f ? 1.0 - double(f - k) / (opt.blend_frames + 1) : k >= e ? 1.0 - double(k - e + 1) / (opt.blend_frames + 1) : 1.0;
        if (wt > weight[k]) {
          weight[k] = wt;
          Vec3 d = anchor - P(k, toe);
          shift[k] = {d.x, 0, d.z};
        }
      }
      for (int k = f; k < e; ++k) w->contact[static_cast<size_t>(k) * 2 + side] = 1;
      f = e;
    }
    for (int f = 0; f < T; ++f) {
      if (weight[f] <= 0) continue;
      Vec3 old_ankle = P(f, ank);
      Vec3 target = old_ankle + shift[f] * weight[f];
      two_bone_ik(P(f, hip), &P(f, knee), &P(f, ank), target);
      P(f, toe) = P(f, toe) + (P(f, ank) - old_ankle);
    }
  }
}

Status Walker::generate(const CurveSamples& curve, const float* w, const WalkOptions& opt, Walk* out) {
  if (!model_) return Status::error("the walker is not initialised");
  const Model& m = *model_;
  const ModelConfig& c = m.config;
  const int T = curve.num_frames(), C = c.out_channels(), J = c.num_joints, mul = c.time_multiple();
  if (T < 2) return Status::error("the path gives fewer than two frames");
  std::vector<double> heading;
  path_headings(curve.position.data(), T, &heading);
  std::vector<float> path_feat(static_cast<size_t>(T) * kPathFeatures);
  path_features(curve.position.data(), heading.data(), T, path_feat.data());
  // The path is extended by kLead frames at both ends (its first and last
  // motion held), so the walk's own first and last frames are not the edges
  // of a window: the network was trained on windows cut from inside clips.
  const int kLead = kWalkLead, TE = T + 2 * kLead;
  std::vector<float> feat(static_cast<size_t>(TE) * kPathFeatures);
  for (int t = 0; t < TE; ++t) {
    const int src = std::clamp(t - kLead, 0, T - 1);
    std::copy_n(&path_feat[static_cast<size_t>(src) * kPathFeatures], kPathFeatures, &feat[static_cast<size_t>(t) * kPathFeatures]);
  }

  // Windows: one if the path fits, else overlapping ones blended linearly.
  std::vector<float> acc(static_cast<size_t>(TE) * C, 0.f), wsum(TE, 0.f);
  const int win = window_, overlap = std::max(mul, win / 8 / mul * mul);
  std::vector<std::pair<int, int>> spans;  // start, frames (valid)
  if (TE <= win) {
    spans.push_back({0, TE});
  } else {
    for (int s = 0;; s += win - overlap) {
      if (s + win >= TE) {
        spans.push_back({TE - win, win});
        break;
      }
      spans.push_back({s, win});
    }
  }
  for (size_t k = 0; k < spans.size(); ++k) {
    const int s0 = spans[k].first, n = spans[k].second;
    const int padded = std::max(2 * mul, (n + mul - 1) / mul * mul);
    for (int t = 0; t < padded; ++t) {
      int src = s0 + std::min(t, n - 1);  // repeat the last frame to fill the window
      for (int q = 0; q < kPathFeatures; ++q) feat_[static_cast<size_t>(q) * padded + t] = feat[static_cast<size_t>(src) * kPathFeatures + q];
    }
    MG_TRY(gen_.forward(feat_.data(), padded, w));
    const float* y = gen_.output();
    for (int t = 0; t < n; ++t) {
      float wt = 1.f;
      if (spans.size() > 1) {
        if (k > 0 && t < overlap) wt = (t + 0.5f) / overlap;
        if (k + 1 < spans.size() && t >= n - overlap) wt = std::min(wt, (n - t - 0.5f) / overlap);
      }
      const int f = s0 + t;
      wsum[f] += wt;
      for (int ch = 0; ch < C; ++ch) acc[static_cast<size_t>(f) * C + ch] += wt * y[static_cast<size_t>(ch) * padded + t];
    }
  }

  Walk wk;
  wk.frames = T;
  wk.joints = J;
  wk.fps = c.fps;
  wk.path = curve.position;
  wk.raw.resize(static_cast<size_t>(T) * J);
  for (int f = 0; f < T; ++f)
    for (int j = 0; j < J; ++j) {
      Vec3 l;
      double* lv[3] = {&l.x, &l.y, &l.z};
      for (int k = 0; k < 3; ++k) {
        int ch = 3 * j + k;
        *lv[k] = acc[static_cast<size_t>(f + kLead) * C + ch] / wsum[f + kLead] * m.pos_std[ch] + m.pos_mean[ch];
      }
      wk.raw[static_cast<size_t>(f) * J + j] = path_to_world(l, curve.position[f], heading[f]);
    }
  // Rigid skeleton: rest pose = the model's mean pose.
  std::vector<Vec3> mean_pose(J);
  for (int j = 0; j < J; ++j) mean_pose[j] = {m.pos_mean[3 * j], m.pos_mean[3 * j + 1], m.pos_mean[3 * j + 2]};
  skeleton_rest_offsets(m.skeleton, mean_pose.data(), &wk.rest);
  wk.globals.resize(static_cast<size_t>(T) * J);
  wk.positions.resize(static_cast<size_t>(T) * J);
  skeleton_solve(m.skeleton, wk.rest, wk.raw.data(), wk.globals.data(), T);
  for (int f = 0; f < T; ++f) {
    skeleton_fk(m.skeleton, wk.rest, wk.raw[static_cast<size_t>(f) * J], &wk.globals[static_cast<size_t>(f) * J],
                &wk.positions[static_cast<size_t>(f) * J]);
  }
  walk_foot_cleanup(m.skeleton, opt, &wk);
  if (opt.foot_cleanup)
    skeleton_solve(m.skeleton, wk.rest, wk.positions.data(), wk.globals.data(), T);
  *out = std::move(wk);
  return Status();
}

Bvh walk_to_bvh(const Walk& w, const Skeleton& s, double out_fps) {
  const int J = w.joints;
  if (!(out_fps > 0)) out_fps = w.fps;
  int frames = w.frames <= 1 ? w.frames : static_cast<int>(std::floor((w.frames - 1) * out_fps / w.fps + 1e-9)) + 1;
  std::vector<Vec3> roots(frames);
  std::vector<Quat> g(static_cast<size_t>(frames) * J);
  for (int f = 0; f < frames; ++f) {
    double src = f * w.fps / out_fps;
    int a = std::min(static_cast<int>(src), w.frames - 1), b = std::min(a + 1, w.frames - 1);
    double t = src - a;
    roots[f] = w.at(a, 0) * (1 - t) + w.at(b, 0) * t;
    for (int j = 0; j < J; ++j)
      g[static_cast<size_t>(f) * J + j] = quat_slerp(w.globals[static_cast<size_t>(a) * J + j], w.globals[static_cast<size_t>(b) * J + j], t);
  }
  return skeleton_to_bvh(s, w.rest, roots.data(), g.data(), frames, out_fps);
}

std::string walk_to_json(const Walk& w, const Skeleton& s) {
  std::string o = "{\"fps\":" + std::to_string(w.fps) + ",\"frames\":" + std::to_string(w.frames) + ",\"joints\":[";
  for (int j = 0; j < s.size(); ++j) o += (j ? ",\"" : "\"") + s.names[j] + "\"";
  o += "],\"parents\":[";
  for (int j = 0; j < s.size(); ++j) o += (j ? "," : "") + std::to_string(s.parents[j]);
  o += "],\"positions\":[";
  char buf[64];
  for (size_t i = 0; i < w.positions.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4f,%.4f,%.4f", i ? "," : "", w.positions[i].x, w.positions[i].y, w.positions[i].z);
    o += buf;
  }
  o += "],\"contact\":[";
  for (size_t i = 0; i < w.contact.size(); ++i) o += (i ? "," : "") + std::to_string(w.contact[i]);
  o += "]}\n";
  return o;
}

}  // namespace mg
