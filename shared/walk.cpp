#include "walk.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "number_text.h"
#include "walk_legs.h"

namespace mg {

Status Walker::init(const Model& model, Backend backend, int window, int threads) {
  const int m = model.config.time_multiple();
  if (window < 2 * m) window = 2 * m;
  window = (window + m - 1) / m * m;
  MG_TRY(gen_.init(model, window, backend, threads));
  model_ = &model;
  window_ = window;
  feat_.assign(static_cast<size_t>(model.config.input_rows()) * window, 0.f);
  win_.assign(static_cast<size_t>(model.config.style_dim) * window, 0.f);
  win_fine_.assign(win_.size(), 0.f);
  layers_.assign(gen_.adain_layers(), LayerStyle{});
  return Status();
}

Status Walker::generate(const CurveSamples& curve, const float* w, const WalkOptions& opt, Walk* out) {
  if (!model_) return Status::error("the walker is not initialised");
  const Model& m = *model_;
  const ModelConfig& c = m.config;
  const int T = curve.num_frames(), C = c.out_channels(), J = c.num_joints, mul = c.time_multiple();
  if (T < 2) return Status::error("the path gives fewer than two frames");
  const size_t D = static_cast<size_t>(c.style_dim);
  const bool track = !opt.w_track.empty();
  if (track && opt.w_track.size() != D * T)
    return errorf("the style track holds %zu floats; the path's %d frames need %zu", opt.w_track.size(), T, D * T);
  const int A = gen_.adain_layers();
  const bool mixed = !opt.fine_layers.empty(), fine_track = mixed && !opt.fine_track.empty();
  if (mixed && opt.fine_layers.size() != static_cast<size_t>(A))
    return errorf("the layer mix names %zu layers; the model has %d AdaIN layers", opt.fine_layers.size(), A);
  if (mixed && opt.fine_w.size() != D) return errorf("the fine layers' style holds %zu floats; the model's w has %zu", opt.fine_w.size(), D);
  if (!(std::fabs(opt.take.lean) <= 45) || !(opt.take.swing_gain >= 0 && opt.take.swing_gain <= 10))
    return errorf("the take's lean (%g degrees) or arm swing gain (%g) is out of range (+-45, 0-10)", opt.take.lean, opt.take.swing_gain);
  if (fine_track && opt.fine_track.size() != D * T)
    return errorf("the fine layers' style track holds %zu floats; the path's %d frames need %zu", opt.fine_track.size(), T, D * T);
  std::vector<double> heading;
  path_headings(curve.position.data(), T, &heading);
  std::vector<float> path_feat(static_cast<size_t>(T) * kPathFeatures);
  path_features(curve.position.data(), heading.data(), T, path_feat.data());
  // The path is extended by kLead frames at both ends (its first and last
  // motion held), so the walk's own first and last frames are not the edges
  // of a window: the network was trained on windows cut from inside clips.
  const int kLead = kWalkLead, TE = T + 2 * kLead, R = c.input_rows();
  std::vector<float> feat(static_cast<size_t>(TE) * R);
  for (int t = 0; t < TE; ++t) {
    const int src = std::clamp(t - kLead, 0, T - 1);
    std::copy_n(&path_feat[static_cast<size_t>(src) * kPathFeatures], kPathFeatures, &feat[static_cast<size_t>(t) * R]);
  }
  Walk wk;
  if (c.phase) {  // the gait phase over the extended path, at the cadence of each frame's speed
    std::vector<double> speed(TE), phase;
    for (int t = 0; t < TE; ++t) speed[t] = path_feat[static_cast<size_t>(std::clamp(t - kLead, 0, T - 1)) * kPathFeatures] / 10 * c.fps;
    gait_plan_phase(opt.gait, speed.data(), TE, c.fps, &phase);
    std::vector<float> pf(static_cast<size_t>(TE) * kPhaseFeatures);
    gait_phase_features(phase.data(), TE, pf.data());
    wk.phase.assign(phase.begin() + kLead, phase.begin() + kLead + T);
    for (int t = 0; t < TE; ++t) std::copy_n(&pf[static_cast<size_t>(t) * kPhaseFeatures], kPhaseFeatures, &feat[static_cast<size_t>(t) * R + kPathFeatures]);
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
      for (int q = 0; q < R; ++q) feat_[static_cast<size_t>(q) * padded + t] = feat[static_cast<size_t>(src) * R + q];
      const size_t at = static_cast<size_t>(std::clamp(src - kLead, 0, T - 1)) * D;
      if (track) std::copy_n(&opt.w_track[at], D, &win_[static_cast<size_t>(t) * D]);
      if (fine_track) std::copy_n(&opt.fine_track[at], D, &win_fine_[static_cast<size_t>(t) * D]);
    }
    for (int i = 0; i < A; ++i)
      layers_[i] = mixed && opt.fine_layers[i] ? LayerStyle{opt.fine_w.data(), fine_track ? win_fine_.data() : nullptr}
                                               : LayerStyle{w, track ? win_.data() : nullptr};
    MG_TRY(gen_.forward(feat_.data(), padded, layers_.data()));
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
      // A finite weight file can still overflow (weights of 1e38): say so, not write nan.
      if (!std::isfinite(l.x) || !std::isfinite(l.y) || !std::isfinite(l.z) || norm(l) > 1e3)
        return errorf("the network's output is not a pose (joint %d %g m from the root at frame %d): a damaged weight file?", j, norm(l), f);
      wk.raw[static_cast<size_t>(f) * J + j] = l;
    }
  wk.swing_held = walk_take_variation(m.skeleton, opt.take, c.fps, T, wk.raw.data());
  for (int f = 0; f < T; ++f)
    for (int j = 0; j < J; ++j) {
      Vec3& p = wk.raw[static_cast<size_t>(f) * J + j];
      p = path_to_world(p, curve.position[f], heading[f]);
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

namespace {

// The walk's joints at out_fps along a uniform cubic B-spline, C2: its
// acceleration is continuous, linear between frames, so a higher rate adds
// no kink. With the frames y as its control points it passes within
// (y[i-1] - 2 y[i] + y[i+1]) / 6 of them and trims 15-20 % of the knee range
// at 30 fps; the control points are instead c = y + beta (y - B y), B y =
// (y[i-1] + 4 y[i] + y[i+1]) / 6 (half a twicing step, as path_smooth
// twices), which halves that miss. The full step (beta 1) kept the knee
// range but 3.5x as many walks had a swinging toe past 100 m/s^2 at 30 fps
// (the exact interpolant, more still); measured on the shipped model over
// 400 straight walks. Phantom frames by point reflection keep the ends.
std::vector<Vec3> spline_positions(const Walk& w, double out_fps, int frames) {
  const int n = w.frames, J = w.joints;
  auto at = [&](int f, int j) {
    if (f < 0) return w.at(0, j) * 2.0 - w.at(std::min(-f, n - 1), j);
    if (f >= n) return w.at(n - 1, j) * 2.0 - w.at(std::max(2 * (n - 1) - f, 0), j);
    return w.at(f, j);
  };
  constexpr double beta = 0.5;
  auto cp = [&](int f, int j) { return at(f, j) * (1 + beta) - (at(f - 1, j) + at(f, j) * 4.0 + at(f + 1, j)) * (beta / 6); };
  std::vector<Vec3> pos(static_cast<size_t>(frames) * J);
  for (int f = 0; f < frames; ++f) {
    const double src = f * w.fps / out_fps;
    const int a = std::min(static_cast<int>(src), n - 1);
    const double t = src - a, t2 = t * t, t3 = t2 * t, u = 1 - t;
    const double b0 = u * u * u / 6, b1 = (3 * t3 - 6 * t2 + 4) / 6, b2 = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6, b3 = t3 / 6;
    for (int j = 0; j < J; ++j) pos[static_cast<size_t>(f) * J + j] = cp(a - 1, j) * b0 + cp(a, j) * b1 + cp(a + 1, j) * b2 + cp(a + 2, j) * b3;
  }
  return pos;
}

}  // namespace

Status walk_resample(const Walk& w, const Skeleton& s, double out_fps, WalkFrames* out) {
  const int J = w.joints;
  if (!(out_fps >= kMinOutputFps && out_fps <= kMaxOutputFps))
    return errorf("output frame rate %g is outside [%g, %g] fps", out_fps, kMinOutputFps, kMaxOutputFps);
  WalkFrames r;
  r.fps = out_fps;
  r.frames = w.frames <= 1 ? w.frames : static_cast<int>(std::floor((w.frames - 1) * out_fps / w.fps + 1e-9)) + 1;
  const size_t n_out = static_cast<size_t>(r.frames) * J;
  r.positions.resize(n_out);
  r.globals.resize(n_out);
  r.roots.resize(r.frames);
  r.rest = w.rest;
  if (w.contact.size() == static_cast<size_t>(w.frames) * 2) {
    r.contact.resize(static_cast<size_t>(r.frames) * 2);
    for (int f = 0; f < r.frames; ++f) {
      const int a = std::min(static_cast<int>(std::lround(f * w.fps / out_fps)), w.frames - 1);
      r.contact[2 * f] = w.contact[2 * a], r.contact[2 * f + 1] = w.contact[2 * a + 1];
    }
  }
  auto rigid = [&](const std::vector<Vec3>& p) {
    skeleton_solve(s, w.rest, p.data(), r.globals.data(), r.frames);
    for (int f = 0; f < r.frames; ++f)
      skeleton_fk(s, w.rest, p[static_cast<size_t>(f) * J], &r.globals[static_cast<size_t>(f) * J], &r.positions[static_cast<size_t>(f) * J]);
  };
  const bool same_rate = out_fps == w.fps;
  const int n = w.frames;
  if (same_rate || n < 2) {
    r.positions = w.positions;
    r.globals = w.globals;
  } else {
    rigid(spline_positions(w, out_fps, r.frames));
  }
  const GaitJoints gj = gait_joints(s);
  if (n >= 2 && (!same_rate || w.cleaned) && gj.ok) {  // the frames as they are: an uncleaned walk at its own rate
    // The spline lowers fast swings between generated frames: a cleaned
    // walk's swings get half their clearance again, outside the frames
    // next to a contact, and the export's other fixes (at the generated
    // rate too: a 15 fps BVH's heels went 1-2 cm through the floor).
    bool moved = false;
    if (w.cleaned && w.contact.size() == static_cast<size_t>(n) * 2)
      for (int side = 0; side < 2; ++side) {
        std::vector<uint8_t> c(r.frames);
        for (int f = 0; f < r.frames; ++f) {
          const double src = f * w.fps / out_fps;
          const int a = std::min(static_cast<int>(src), n - 1), b = std::min(a + 1, n - 1);
          c[f] = w.contact[static_cast<size_t>(a) * 2 + side] || w.contact[static_cast<size_t>(b) * 2 + side];
        }
        const double raise = swing_raise(gj, side, c, r.positions.data(), r.frames, J, out_fps, w.swing_height);
        moved |= swing_clearance(gj, side, c, r.positions.data(), r.frames, J, out_fps, w.swing_clear / 2, raise);
        moved |= flat_tiptoes(gj, side, r.positions.data(), r.frames, J, out_fps);
        moved |= heels_above_floor(gj, side, r.positions.data(), r.frames, J, out_fps, w.ankle_floor);
      }
    moved |= feet_above_floor(gj, r.positions.data(), r.frames, J);
    if (moved) rigid(r.positions);
  }
  for (int f = 0; f < r.frames; ++f) r.roots[f] = r.positions[static_cast<size_t>(f) * J];
  *out = std::move(r);
  return Status();
}

Status walk_to_bvh(const Walk& w, const Skeleton& s, double out_fps, Bvh* out) {
  WalkFrames r;
  MG_TRY(walk_resample(w, s, out_fps, &r));
  *out = walk_frames_to_bvh(r, s);
  return Status();
}

Bvh walk_frames_to_bvh(const WalkFrames& r, const Skeleton& s) {
  return skeleton_to_bvh(s, r.rest, r.roots.data(), r.globals.data(), r.frames, r.fps);
}

std::string walk_to_json(const WalkFrames& w, const Skeleton& s) {
  std::string o = "{\"fps\":" + std::to_string(w.fps) + ",\"frames\":" + std::to_string(w.frames) + ",\"joints\":[";
  for (int j = 0; j < s.size(); ++j) o += (j ? ",\"" : "\"") + s.names[j] + "\"";
  o += "],\"parents\":[";
  for (int j = 0; j < s.size(); ++j) o += (j ? "," : "") + std::to_string(s.parents[j]);
  o += "],\"positions\":[";
  o.reserve(o.size() + w.positions.size() * 24 + w.contact.size() * 2 + 64);
  for (size_t i = 0; i < w.positions.size(); ++i) {  // "%.4f" each
    if (i) o += ',';
    number_append_fixed(o, w.positions[i].x, 4);
    o += ',';
    number_append_fixed(o, w.positions[i].y, 4);
    o += ',';
    number_append_fixed(o, w.positions[i].z, 4);
  }
  o += "],\"contact\":[";
  for (size_t i = 0; i < w.contact.size(); ++i) o += (i ? "," : "") + std::to_string(w.contact[i]);
  o += "]}\n";
  return o;
}

}  // namespace mg
