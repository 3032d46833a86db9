#include "walk.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <string>

#include "number_text.h"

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

namespace {

Vec3 unitv(Vec3 v) {
  double n = norm(v);
  return n > 1e-12 ? v * (1.0 / n) : Vec3{0, 1, 0};
}

// Moves the ankle to `target` keeping hip fixed and bone lengths; the knee
// stays in the plane of hip, target and its old position (or `pole`). A
// knee within kKneeSure of the hip-target line says little of which way it
// bends: there the foot's forward direction (toe - ankle, level; `toe`
// when given) is blended in, so a near-straight leg bent by a lift bends
// forward (clumsy's knee swung 13 cm sideways and back in one frame at a
// landing the lock raised 9 cm; the heel fix, guarded against such jumps,
// left many heels through the floor). With the toe given at every IK that
// knows it (leg_move, raise_toe, heels_above_floor, steep_toes), within 3
// cm: mg eval, default model, heels above the floor 230 -> 374 of 448
// walks, swing height 443 -> 447, hover 271 -> 270, the rest unchanged;
// wide: heels 301 -> 397 of 672, scuff 655 -> 659, spike-free 664 -> 665,
// strides 582 -> 580, swing height 622 -> 621, hover 355 -> 354, tiptoe
// 618 -> 617, float 575 -> 574 (sexy, 4 s of data), drawn-path accuracy
// 66.2 -> 66.0 %; the toe in leg_move alone: heels 246 and 331. Within 5
// cm (kept): heels 378 and 421, wide swing height 620, the rest as at 3;
// within 8: heels 376 and 433, but default swing height 445.
constexpr double kKneeSure = 0.05;
void two_bone_ik(Vec3 hip, Vec3* knee, Vec3* ankle, Vec3 target, const Vec3* pole_at = nullptr, const Vec3* toe = nullptr) {
  double l1 = norm(*knee - hip), l2 = norm(*ankle - *knee);
  Vec3 d = target - hip;
  double dist = std::clamp(norm(d), std::fabs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  Vec3 u = unitv(d);
  double a = (l1 * l1 - l2 * l2 + dist * dist) / (2 * dist);
  double r = std::sqrt(std::max(l1 * l1 - a * a, 0.0));
  const Vec3 k = pole_at ? *pole_at : *knee;
  Vec3 pole = (k - hip) - u * dot(k - hip, u);
  if (toe && norm(pole) < kKneeSure) {
    Vec3 f = *toe - *ankle;
    f.y = 0;
    f = f - u * dot(f, u);
    if (norm(f) > 1e-9) pole = pole + unitv(f) * (kKneeSure - norm(pole));
  }
  if (norm(pole) < 1e-9) pole = Vec3{0, 0, 1} - u * u.z;
  pole = unitv(pole);
  *knee = hip + u * a + pole * r;
  *ankle = hip + u * dist;
}

// Moves one leg's ankle (and the toe with it) by d, keeping the hip fixed
// and the bone lengths.
void leg_move(const GaitJoints& gj, int side, Vec3* P, Vec3 d) {
  const Vec3 old_ankle = P[gj.ankle[side]];
  two_bone_ik(P[gj.hip[side]], &P[gj.knee[side]], &P[gj.ankle[side]], old_ankle + d, nullptr, &P[gj.toe[side]]);
  P[gj.toe[side]] = P[gj.toe[side]] + (P[gj.ankle[side]] - old_ankle);
}

// Raises side's ankle by up to dy (not above the toe by more than the foot's
// length) by turning the foot about its toe, the knee by two-bone IK.
void heel_up(const GaitJoints& gj, int side, Vec3* P, double dy) {
  const int ankle = gj.ankle[side], toe = gj.toe[side];
  const Vec3 t = P[toe], an = P[ankle], flat = Vec3{an.x - t.x, 0, an.z - t.z};
  const double len = norm(an - t), h = norm(flat), y = std::min(an.y + dy, t.y + len) - t.y;
  if (h < 1e-9 || !(dy > 0)) return;
  two_bone_ik(P[gj.hip[side]], &P[gj.knee[side]], &P[ankle], t + flat * (std::sqrt(std::max(0.0, len * len - y * y)) / h) + Vec3{0, y, 0}, nullptr, &t);
  P[toe] = P[ankle] + unitv(t - P[ankle]) * len;
}

// A toe rising faster than kStanceRise (m/s) is not locked at phases
// where its style's real takes have that foot planted in less than
// kStanceGate of their frames, now and kStanceLead cycles later (GaitStyle::
// stance): the lock held such lifting toes in place, a foot raised straight
// up. mg eval, default model retrained with the stance foot loss, against
// no gate: toe hover 241 -> 270 of 448, strides 430 -> 433, scuff 446 ->
// 447, tiptoe 222 -> 221, the rest equal. Gating every toe, rising or not:
// hover 309 and tiptoe 263, but contact speed 448 -> 441 (the network's
// late feet slide unlocked: active's corners at 1.8 m/s 15.5 cm/s); a rise
// of 0.05 / 0.15 / 0.3 / 0.6 m/s: contact 444 / 444 / 447 / 448, hover 312
// / 310 / 296 / 252.
constexpr double kStanceGate = 0.25, kStanceLead = 0.1, kStanceRise = 0.45;

// m/s: a locked toe slower than kToeStillSpeed is pulled onto the floor,
// one faster than this (lifting off) keeps its height.
constexpr double kLiftSpeed = 0.5;
// A planted toe's height is bounded to this share of lock_residual (the
// real takes' still toes: median height 0-5 mm).
constexpr double kHeightResidual = 0.1;
// A planted toe is the support while the other foot is off the floor, and
// is held onto it then, whether still or not, except in its contact's last
// kSupportTail frames (where it starts to lift). Fast walks of slow styles
// slid their stance toe at 0.15-0.5 m/s, 1-3 cm up while the other foot
// swung: mg eval, default model, toe float bar 431 -> 443 of 448 (held
// to the end of each contact: 445, but the contact-speed bar 447 -> 442:
// the toes pulled down as they lift move into the floor band; a tail of
// 1 frame: 444 and 445), contact speed 447 -> 446 (active and happy at
// 1.8 m/s on the circle: 15.0 and 15.5 cm/s, happy's real takes 15.4;
// angry's miss at 1.9 m/s went), the rest unchanged.
constexpr int kSupportTail = 2;

// A walk always has a foot down: where neither toe is planted for more than
// kMaxFlight generated frames, the slower toe (over that run) is planted in
// the run's frames where it is below kSupportReach and slower than
// contact_speed, and the lock then holds it on the floor as the support.
// The network hovered a foot for whole steps in styles whose takes never
// leave the floor (wide model, 30 fps frames with both toes above 3 cm:
// marching 25-36 % in runs of up to 23 frames, its takes 2.7 %, at most 2
// frames at 15 fps; depressed 7-40 %, its takes 0). The lower toe over the
// run picked the swinging foot where it started and ended low; the slower
// one is the support. mg eval, wide model: flight (bar 17) 591 -> 623 of
// 672 walks (marching's misses 23 -> 4: at 1.4-1.8 m/s it jogs, toes past
// contact_speed), toe float 613 -> 632, toes still 666 -> 668, contact
// speed 646 -> 650, the >= 20 s styles' issue bars 416 -> 418 of 420, but
// heels 431 -> 426 (marching 9 -> 17 walks, most by under 5 mm; without
// heel_up 414, ankles to -3 cm); default model: no walk changed.
constexpr int kMaxFlight = 2;
constexpr double kSupportReach = 0.15;  // m
void support_flights(const GaitJoints& gj, const Vec3* P, int T, int J, const std::vector<double>* speed, double contact_speed,
                     std::vector<uint8_t>* planted, std::vector<uint8_t>* filled) {
  filled[0].assign(T, 0);
  filled[1].assign(T, 0);
  auto y = [&](int f, int side) { return P[static_cast<size_t>(f) * J + gj.toe[side]].y; };
  for (int a = 0; a < T;) {
    if (planted[0][a] || planted[1][a]) { ++a; continue; }
    int b = a;
    while (b < T && !planted[0][b] && !planted[1][b]) ++b;
    if (b - a > kMaxFlight) {
      double v[2] = {0, 0};
      for (int f = a; f < b; ++f) v[0] += speed[0][f], v[1] += speed[1][f];
      const int k = v[1] < v[0];
      for (int f = a; f < b; ++f) planted[k][f] = filled[k][f] = y(f, k) < kSupportReach && speed[k][f] < contact_speed;
    }
    a = b;
  }
}

// The toe at offset o from ankle a turned about it (its heading kept) to
// height oy above the ankle, the bone's length kept (o not vertical).
Vec3 pitched_toe(Vec3 a, Vec3 o, double oy) {
  const double len = norm(o), k = std::sqrt(std::max(0.0, len * len - oy * oy)) / std::hypot(o.x, o.z);
  return a + Vec3{o.x * k, oy, o.z * k};
}

// Raises side's toe to height y (if lower) by pitching its foot about the
// ankle (toe bone length kept), or by lifting the leg where that moves the
// knee and ankle less than half as far as the pitch would move the toe. A
// straight knee (stance) moves sqrt(2 L dy) when lifted, centimetres for
// millimetres; a toe pointing down (a fast swing) moves as much when
// pitched. Returns whether it moved.
bool raise_toe(const GaitJoints& gj, int side, Vec3* P, double y) {
  const Vec3 a = P[gj.ankle[side]], o = P[gj.toe[side]] - a;
  const double len = norm(o), h = std::hypot(o.x, o.z);
  if (a.y + o.y >= y || h < 1e-12) return false;
  const Vec3 pitched = pitched_toe(a, o, std::min(y - a.y, len));
  const double dy = y - (a.y + o.y);
  Vec3 knee = P[gj.knee[side]], ankle = a;
  two_bone_ik(P[gj.hip[side]], &knee, &ankle, a + Vec3{0, dy, 0}, nullptr, &P[gj.toe[side]]);
  const double lift_move = std::max(norm(knee - P[gj.knee[side]]), norm(ankle - a));
  if (lift_move < 0.5 * norm(pitched - P[gj.toe[side]]) && ankle.y + o.y >= y - 1e-9) leg_move(gj, side, P, Vec3{0, dy, 0});
  else P[gj.toe[side]] = pitched;
  return true;
}

// Lowers side's toe to height y (if higher) by turning its foot down about
// the ankle, to at most kLowerPitch degrees (toe bone length kept).
constexpr double kLowerPitch = 70;
void lower_toe(const GaitJoints& gj, int side, Vec3* P, double y) {
  const Vec3 a = P[gj.ankle[side]], o = P[gj.toe[side]] - a;
  const double len = norm(o), h = std::hypot(o.x, o.z);
  const double oy = std::max(y - a.y, -len * std::sin(kLowerPitch * kPi / 180));
  if (oy < o.y && h >= 1e-12) P[gj.toe[side]] = pitched_toe(a, o, oy);
}

// Toes never below the floor after resampling: the rigid solve gives each
// bone back the length a spline through fast-turning bones cut, and so
// lowers the toes (millimetres in stance, up to 2-3 cm in a fast swing).
// Each toe below the floor is raised onto it (raise_toe: lifting always
// gave 25 knees past 100 m/s^2 in the 448 walks of mg eval, pitching always
// 4 walks with a toe past 100 m/s^2; lifting whenever it moves less: 2
// others, and 3 more in the wide model's 672). Returns whether it moved any.
bool feet_above_floor(const GaitJoints& gj, Vec3* positions, int frames, int J) {
  bool moved = false;
  for (int f = 0; f < frames; ++f)
    for (int side = 0; side < 2; ++side) moved |= raise_toe(gj, side, positions + static_cast<size_t>(f) * J, 0.0);
  return moved;
}

// Walking always has a foot down: where the network holds both toes above
// the floor (fast walks of slow styles floated 1-2 cm), the whole body is
// lowered by g <= the lower toe's height: that height eroded over
// +-kGroundFrames, then averaged over as many (each average is of values no
// larger than the height at its centre, so no toe goes below the floor, and
// g is smooth). A rigid move: bone lengths stay.
constexpr int kGroundFrames = 2;
void ground_body(const GaitJoints& gj, Vec3* positions, int frames, int J) {
  const int r = kGroundFrames;
  std::vector<double> low(frames), eroded(frames);
  for (int f = 0; f < frames; ++f) {
    const Vec3* P = positions + static_cast<size_t>(f) * J;
    low[f] = std::max(0.0, std::min(P[gj.toe[0]].y, P[gj.toe[1]].y));
  }
  for (int f = 0; f < frames; ++f) {
    double m = low[f];
    for (int k = std::max(0, f - r); k <= std::min(frames - 1, f + r); ++k) m = std::min(m, low[k]);
    eroded[f] = m;
  }
  for (int f = 0; f < frames; ++f) {
    double sum = 0, wsum = 0;
    for (int k = std::max(0, f - r); k <= std::min(frames - 1, f + r); ++k) {
      const double wk = r + 1 - std::abs(k - f);  // triangular
      sum += wk * eroded[k];
      wsum += wk;
    }
    Vec3* P = positions + static_cast<size_t>(f) * J;
    for (int j = 0; j < J; ++j) P[j].y -= sum / wsum;
  }
}

// A swing between two contacts whose toe accelerates past kSwingAccel
// (m/s^2 at the generated rate; real takes' 15 fps p99 over all joints:
// 14-51) is re-timed: the foot keeps its path but moves along it by a
// quintic in the swing's time share u that keeps the network's speed at
// both ends, with no acceleration there (the minimum-jerk profile 10 u^3 -
// 15 u^4 + 6 u^5 of Flash and Hogan, J. Neurosci. 5:1688, 1985, plus the
// quintic Hermite terms of the end speeds). The network's fast swings
// snapped forward at their end (normal at 1.8 m/s: the toe 8 cm up slowing
// from 6.4 to 3.0 m/s in a 30 fps frame, 102-109 m/s^2), and the locks'
// blends, pulling a short swing's first frames back to the last anchor and
// its last ones on to the next, sharpened others (angry on the corners:
// peak toe speed 6.2 -> 8.5 m/s). So this runs after the locks. The knee
// follows by two-bone IK with the re-timed pose's knee as its pole; a
// swing whose leg (knee, ankle or toe) would accelerate no less than
// before is left as it was. mg eval, spike-free walks: default 445 -> 448
// of 448 (re-timed before the locks: 447), wide 650 -> 659 of 672; strides
// 362 -> 364; wide: knee at any speed 643 -> 644, contact speed 633 ->
// 632; the rest unchanged. Later, with seeds that differ like takes
// (default model, threshold 60 -> 40): strides 410 -> 418, walks passing
// every bar in the styles with >= 20 s of data 243 -> 249 of 280, drawn-
// path style accuracy 89.1 -> 88.4 %, the rest unchanged.
constexpr double kSwingAccel = 40, kLiftAccel = 80;
// m/s^2: a lock's blend-in that accelerates the leg past this is eased (see walk_foot_cleanup).
constexpr double kLandAccel = 40;

// The largest acceleration (m/s^2) of `joints` inside frames a..b.
double peak_accel(const Vec3* positions, int J, double fps, int a, int b, std::initializer_list<int> joints) {
  auto P = [&](int f, int j) { return positions[static_cast<size_t>(f) * J + j]; };
  double peak = 0;
  for (int f = a + 1; f < b; ++f)
    for (int j : joints) peak = std::max(peak, norm(P(f + 1, j) - P(f, j) * 2 + P(f - 1, j)) * fps * fps);
  return peak;
}
// The swing of `side` from its last contact frame a to its next first b.
void retime_swing(const GaitJoints& gj, int side, Vec3* positions, int J, double fps, int a, int b) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int n = b - a, knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  if (n < 3) return;
  if (peak_accel(positions, J, fps, a, b, {toe}) <= kSwingAccel) return;
  std::vector<double> len(n + 1, 0);
  std::vector<Vec3> kn(n + 1), an(n + 1), to(n + 1);
  for (int k = 0; k <= n; ++k) kn[k] = P(a + k, knee), an[k] = P(a + k, ankle), to[k] = P(a + k, toe);
  for (int k = 1; k <= n; ++k) len[k] = len[k - 1] + norm(an[k] - an[k - 1]);
  if (len[n] < 1e-6) return;
  const double before = peak_accel(positions, J, fps, a, b, {knee, ankle, toe}), bone = norm(to[0] - an[0]);
  const double v0 = (len[1] - len[0]) / len[n] * n, v1 = (len[n] - len[n - 1]) / len[n] * n;  // progress per unit u at the ends
  double prev = 0;
  for (int k = 1; k < n; ++k) {
    const double u = double(k) / n, u3 = u * u * u, u4 = u3 * u, u5 = u4 * u;
    const double q = std::clamp(10 * u3 - 15 * u4 + 6 * u5 + v0 * (u - 6 * u3 + 8 * u4 - 3 * u5) + v1 * (-4 * u3 + 7 * u4 - 3 * u5), prev, 1.0);
    prev = q;
    // The network's pose where its ankle had covered q of the path.
    int i = 0;
    while (i + 1 < n && len[i + 1] < q * len[n]) ++i;
    const double seg = len[i + 1] - len[i], x = seg > 1e-12 ? std::clamp((q * len[n] - len[i]) / seg, 0.0, 1.0) : 0.0;
    const Vec3 na = an[i] + (an[i + 1] - an[i]) * x, off = (to[i] + (to[i + 1] - to[i]) * x) - na;
    Vec3* Pf = &P(a + k, 0);
    const Vec3 pole = kn[i] + (kn[i + 1] - kn[i]) * x;
    two_bone_ik(Pf[gj.hip[side]], &Pf[knee], &Pf[ankle], na, &pole);
    Pf[toe] = Pf[ankle] + off * (bone / std::max(norm(off), 1e-9));
  }
  if (peak_accel(positions, J, fps, a, b, {knee, ankle, toe}) < before) return;
  for (int k = 1; k < n; ++k) P(a + k, knee) = kn[k], P(a + k, ankle) = an[k], P(a + k, toe) = to[k];
}

// The velocity (m/s) of joint j at frame f of T: the central difference
// (one-sided at the ends).
Vec3 joint_velocity(const Vec3* positions, int J, int j, int T, int f, double fps) {
  const int a = std::max(f - 1, 0), b = std::min(f + 1, T - 1);
  return (positions[static_cast<size_t>(b) * J + j] - positions[static_cast<size_t>(a) * J + j]) * (fps / std::max(b - a, 1));
}

// One leg's knee, ankle and toe over frames [a, b), kept to be put back.
class LegFrames {
 public:
  LegFrames(const GaitJoints& gj, int side, Vec3* positions, int J) : joints_{gj.knee[side], gj.ankle[side], gj.toe[side]}, p_(positions), J_(J) {}
  void save(int a, int b) {
    a_ = a, b_ = b;
    saved_.clear();
    for (int f = a; f < b; ++f)
      for (int j : joints_) saved_.push_back(p_[static_cast<size_t>(f) * J_ + j]);
  }
  void restore() const { restore(a_, b_); }
  // Frames [a, b) of the saved ones only.
  void restore(int a, int b) const {
    for (int f = std::max(a, a_); f < std::min(b, b_); ++f)
      for (int k = 0; k < 3; ++k) p_[static_cast<size_t>(f) * J_ + joints_[k]] = saved_[3 * static_cast<size_t>(f - a_) + k];
  }

 private:
  int joints_[3];
  Vec3* p_;
  int J_, a_ = 0, b_ = 0;
  std::vector<Vec3> saved_;
};

// v (one value per frame at fps) averaged over a triangle of +-r frames, r
// = fps / 15 (one generated frame).
std::vector<double> triangle_smooth(const std::vector<double>& v, double fps) {
  const int T = static_cast<int>(v.size()), r = std::max(1, static_cast<int>(std::lround(fps / 15)));
  std::vector<double> out(T, 0.0);
  for (int f = 0; f < T; ++f) {
    double sum = 0, wsum = 0;
    for (int k = std::max(f - r, 0); k <= std::min(f + r, T - 1); ++k) sum += (r + 1 - std::abs(k - f)) * v[k], wsum += r + 1 - std::abs(k - f);
    out[f] = sum / wsum;
  }
  return out;
}

// need dilated over +-r frames (max), then triangle-averaged over as many:
// never below need, and smooth.
std::vector<double> dilate_smooth(const std::vector<double>& need, double fps) {
  const int T = static_cast<int>(need.size()), r = std::max(1, static_cast<int>(std::lround(fps / 15)));
  std::vector<double> wide(T, 0.0);
  for (int f = 0; f < T; ++f)
    for (int k = std::max(f - r, 0); k <= std::min(f + r, T - 1); ++k) wide[f] = std::max(wide[f], need[k]);
  return triangle_smooth(wide, fps);
}

// Calls f(a, b) for each run [a, b) of frames where v is above zero.
template <class F>
void for_each_run(const std::vector<double>& v, F f) {
  const int T = static_cast<int>(v.size());
  for (int a = 0; a < T;) {
    if (v[a] <= 1e-9) { ++a; continue; }
    int b = a;
    while (b < T && v[b] > 1e-9) ++b;
    f(a, b);
    a = b;
  }
}

// Swings as high as the style's: the network's swings stayed lower than its
// style's real ones (of the toe frames faster than kSwingFast, under 3 cm:
// active 19 %, real 3; feminine 26, real 7; youthful 25, real 8; default
// model, drawn walks at natural speed), a foot skimming the floor. The
// raise of a foot is its style's real swing height (GaitStyle::swing_height)
// less its own (GaitMeasures::swing_height over its frames outside
// contacts), within 0 .. the larger of kMaxSwingRaise and kMaxSwingRaiseShare
// x its target; 0 with fewer than kMinSwingFrames
// such frames. swing_clearance adds it to every fast toe, faded in from
// kScuffSpeed to kSwingFast and out below kLiftSpeed, so lift-off and
// landing keep their heights; at the generated rate and again after
// resampling (the spline and the re-timing left the swing 1 cm under
// the target at 30 fps). mg eval, default model: swing height within the
// style's real takes 206 -> 443 of 448 walks, toes under 3 cm 1 % (active),
// 4 % (feminine), 7 % (youthful); knee range 446 -> 447, strides 433 ->
// 432, scuff 447 -> 446, hover 263 -> 262, style accuracy 94.1 -> 94.4 %;
// wide: swing height 305 -> 610 of 672, contact speed 634 -> 639, knee
// range 657 -> 662, strides 580 -> 584, hover 363 -> 354, tiptoe 613 ->
// 617, accuracy 67.3 -> 66.2 %. Dilated like the clearance: hover 263 ->
// 223 (lifting toes next to a contact); measured before the locks: the
// cleanup lowered the swings after it; a cap of 3 cm: marching (real
// 24.5 cm) 15 walks fewer. The cap is a third of the target where that is
// more (of both models' styles, only marching's high knees and
// michael-jackson's swings at 1.4-1.8 m/s, 11-13 cm): wide, swing height
// 614 -> 622, knee range 661 -> 666 (marching's seed 3 at 91-94 degrees,
// 0.7 x real 94.9: raised 5 of its 6 cm short), strides 581 -> 582, the
// rest unchanged; default model unchanged. 8 cm for every style: 2 more
// walks over the 30/15 fps acceleration ratio (catwalk and michael-jackson
// at 1.8 m/s, whose swing target grows with speed).
constexpr double kMaxSwingRaise = 0.05, kMaxSwingRaiseShare = 1.0 / 3;
constexpr int kMinSwingFrames = 8;
double swing_raise(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, const Vec3* positions, int T, int J, double fps, double target) {
  if (!(target > 0)) return 0;
  const int toe = gj.toe[side];
  std::vector<double> h;
  for (int f = 0; f < T; ++f) {
    const Vec3 v = joint_velocity(positions, J, toe, T, f, fps);
    if (!contact[f] && std::hypot(v.x, v.z) > kSwingFast) h.push_back(positions[static_cast<size_t>(f) * J + toe].y);
  }
  if (static_cast<int>(h.size()) < kMinSwingFrames) return 0;
  std::nth_element(h.begin(), h.begin() + h.size() / 4, h.end());
  return std::clamp(target - h[h.size() / 4], 0.0, std::max(kMaxSwingRaise, kMaxSwingRaiseShare * target));
}

// A swinging toe keeps off the floor: in the Bandai-Namco takes a toe
// moving faster than 1 m/s is at least 1.0-1.5 cm up in 95 % of frames (0.2-
// 0.9 cm in 99 %; lower than kScuffHeight in 0.4 %), while the network's
// fast walks dragged it along the floor (default model, drawn walks at 30
// fps: 4.2 % of such frames, toes at 0 cm moving at up to 8 m/s; wide
// model 6.4 %). Outside its contacts a toe moving at v is lifted to at least
// `clear` times smoothstep((v - kLiftSpeed) / kLiftSpeed), the lift dilated
// over +-r frames (r = fps / 15) and then averaged over a triangle as wide
// (so no lower than needed, and smooth). It runs before the swings are
// re-timed (after them: one walk with a toe past 100 m/s^2 at 30 fps).
// kSwingClearance at the generated rate, half of it again after
// resampling: mg eval, toe scuff at 30 fps 4.2 -> 0.002 % (wide: 6.4 ->
// 0.02 %), walks within their style's real scuff 207 -> 446 of 448; the
// full clearance after resampling too: one walk with a spike. A style
// whose real swings stay higher (GaitStyle::swing_clear, the 5th percentile
// of its takes' fast toes: 0.4-3.4 cm in the Bandai-Namco styles) is held
// to that instead: the network's active, feminine, giant, masculine,
// musical, proud and youthful skimmed the floor (of their toe frames faster
// than 2 m/s, 30-39 % under 3 cm; real 3-28 %). mg eval, default model:
// scuff 446 -> 447 and tiptoe 445 -> 446 of 448 walks, drawn-path style
// accuracy 93.4 -> 94.1 %, the rest unchanged. (kSwingClearance: walk.h.)
// Then each fast toe is raised by `raise` (see swing_raise) the same way.
bool swing_clearance(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, Vec3* positions, int T, int J, double fps, double clear,
                     double raise) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  auto smooth = [](double x) { x = std::clamp(x, 0.0, 1.0); return x * x * (3 - 2 * x); };
  std::vector<double> need(T, 0.0), up(T, 0.0), lifting(T, 0.0);
  for (int f = 0; f < T; ++f) {
    if (contact[f]) continue;
    const Vec3 v = joint_velocity(positions, J, toe, T, f, fps);
    const double speed = std::hypot(v.x, v.z);
    lifting[f] = smooth((speed - kLiftSpeed) / kLiftSpeed);
    need[f] = std::max(0.0, clear * lifting[f] - P(f, toe).y);
    up[f] = raise * smooth((speed - kScuffSpeed) / (kSwingFast - kScuffSpeed));
  }
  const std::vector<double> clearance = dilate_smooth(need, fps);
  // Each run of lifted frames by raise_toe (a knee near straight, as at the
  // end of a swing, keeps its extension: lifting the leg always cost the
  // wide model 7 walks of knee range), or by lifting the leg where the pitch
  // would accelerate the leg past kSwingAccel, faster than before and than
  // the lift does (pitching always: angry at 1.9 m/s on the corners, a toe
  // at 135 m/s^2 at 30 fps). A run whose calmer way still accelerates the
  // leg past kLiftAccel (a margin under the 100 m/s^2 of a spike frame),
  // and faster than before, is lifted a quarter less
  // each time, or not at all: the wide model's active (clearance 2.7 cm)
  // had a toe at 104 m/s^2 at 30 fps where the export's half clearance
  // pitched a swing that dipped to 1.3 cm. mg eval: the default model
  // unchanged; the wide model with its stance and clearance metadata,
  // spike-free walks 662 -> 664 of 672, strides 577 -> 580, scuff 658 -> 654.
  bool moved = false;
  LegFrames saved(gj, side, positions, J);
  auto lift_runs = [&](const std::vector<double>& lift) {
    for_each_run(lift, [&](int a, int b) {
      const int lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1);  // the frames whose acceleration the lift moves: a - 1 .. b
      const double before = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
      saved.save(a, b);
      auto pitch = [&](double scale) {
        for (int f = a; f < b; ++f) raise_toe(gj, side, &P(f, 0), P(f, toe).y + scale * lift[f]);
      };
      auto calmer = [&](double scale) {  // the calmer of the two ways; the peak it leaves
        pitch(scale);
        const double pitched = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
        if (pitched <= kSwingAccel || pitched <= before) return pitched;
        saved.restore();
        for (int f = a; f < b; ++f) leg_move(gj, side, &P(f, 0), Vec3{0, scale * lift[f], 0});
        const double lifted = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
        if (lifted < pitched) return lifted;
        saved.restore(), pitch(scale);
        return pitched;
      };
      for (double scale = 1; calmer(scale) > std::max(kLiftAccel, before); scale -= 0.25) {
        saved.restore();
        if (scale <= 0.25) return;
      }
      moved = true;
    });
  };
  std::vector<double> y0(T);
  for (int f = 0; f < T; ++f) y0[f] = P(f, toe).y;
  lift_runs(clearance);
  if (raise > 0) {  // then the raise (swing_raise), on its own: what the clearance lifted counts
    up = triangle_smooth(up, fps);
    for (int f = 0; f < T; ++f) up[f] = std::max(0.0, y0[f] + up[f] * lifting[f] - P(f, toe).y);
    lift_runs(up);
  }
  return moved;
}

// Heels above the floor: the Bandai-Namco takes' ankles are never lower than
// 6.9 cm (7.5 with the foot flat; as much through the export's spline),
// while the exported walks' dipped 1.4 cm lower (the median over mg eval's
// walks of their 1st percentile): at a landing the foot turned heel-down
// past flat for a frame or two, the heel through the floor, where the rigid
// solve after the spline gave the fast-turning shin back its length. On the
// export's frames (only: see below), an ankle lower than its style's
// (GaitStyle::ankle_floor, its takes' 1st percentile) above a toe slower
// than kHeelToeSpeed is raised to it by turning the foot about the toe (the ankle onto the sphere
// about it, nearest its place; the knee by IK); a run of such frames whose
// leg would then accelerate past kLiftAccel, and more than before, is left
// as it was. mg eval, default model: ankle height within the style's real
// takes 2 -> 172 of 448 walks (the median shortfall 1.4 -> 0.3 cm), the
// rest unchanged; wide: 170 -> 259 of 672 (1.7 -> 0.8 cm), knee range 662
// -> 659 (0.5-0.9 degrees off three walks), the rest unchanged. On the
// walk's own generated frames too (before the spline): strides 432 -> 440
// but wide scuff 654 -> 642; turning about the toe at fast toes too: scuff
// 447 -> 445; the lift smoothed over neighbouring frames or
// no guard: spikes (the dip is one frame at the landing's impact, where a
// straight knee moves sqrt(2 L dy) for dy). Over a faster toe (a swing: the
// foot passes the floor flat and low, masculine's ankle at 6 cm with the
// toe 1.5 cm up at 4.4 m/s) the leg is lifted by the shortfall instead,
// guarded the same way: bar 16 172 -> 221 of 448 walks, swing height 443 ->
// 444, the rest unchanged; wide 259 -> 300 of 672, the rest unchanged
// (the lift dilated and smoothed: 214; faded in from 2 m/s: 178). Most
// runs it leaves are late swings with the knee near straight, where a 1.5
// cm lift moves the knee 6 cm and the leg past 100 m/s^2. A run the whole
// lift would accelerate too much gets 3/4, 1/2 or 1/4 of it (as
// swing_clearance): bar 16 221 -> 226, scuff 446 -> 447, the mean
// shortfall 0.48 -> 0.32 cm (p90 1.62 -> 1.07); wide 300 -> 301.
constexpr double kHeelToeSpeed = 1.0;
bool heels_above_floor(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps, double floor) {
  if (!(floor > 0)) return false;
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  std::vector<double> need(T, 0.0), swing(T, 0.0);
  for (int f = 0; f < T; ++f) {
    const Vec3 v = joint_velocity(positions, J, toe, T, f, fps);
    (std::hypot(v.x, v.z) < kHeelToeSpeed ? need : swing)[f] = std::max(0.0, floor - P(f, ankle).y);
  }
  bool moved = false;
  LegFrames saved(gj, side, positions, J);
  // Moves frames [a, b) by the whole amount, or a quarter less each time it
  // would accelerate the leg too much, or not at all.
  auto guarded = [&](int a, int b, auto move) {
    const int lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1);
    const double before = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
    saved.save(a, b);
    for (double scale = 1; scale > 0.1; scale -= 0.25) {
      for (int f = a; f < b; ++f) move(f, scale);
      if (peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe}) <= std::max(kLiftAccel, before)) {
        moved = true;
        return;
      }
      saved.restore();
    }
  };
  for_each_run(need, [&](int a, int b) {
    guarded(a, b, [&](int f, double scale) { heel_up(gj, side, &P(f, 0), scale * need[f]); });
  });
  for_each_run(swing, [&](int a, int b) { guarded(a, b, [&](int f, double scale) { leg_move(gj, side, &P(f, 0), Vec3{0, scale * swing[f], 0}); }); });
  return moved;
}

// A toe leaves and meets the floor moving: in the Bandai-Namco takes (15
// fps) a toe 2-6 cm up has risen at most 0.65-1.81 times as far as it has
// travelled along the floor since it was last on it (p99 per style) and
// is at most 1.3-2.4 times its travel to where it next lands, while the
// cleanup's toes rose and fell in place (the lock holds a lifting toe's
// ground position: p99 9-23 and 2-34, a foot lifted straight up, then
// swung). Each toe is held to kToeRise times its travel since it was last
// below kToeFloor and kToeLand times its travel to the next such frame (the
// real takes' p99s, the median over styles; the amount dilated and
// triangle-averaged over +-fps/15 frames, so smooth, and faded out as the
// toe speeds from kLiftSpeed to kScuffSpeed, so a swing is not lowered onto
// the floor), by turning the foot about the toe (heel up, as at toe-off),
// never past kMaxFootPitch (gait.h: beyond it the foot stands on tiptoe,
// which real takes hardly do). mg eval, default model: toe hover (gait.h)
// within the style's real takes' 70 -> 174 of 448 walks, tiptoe 70 -> 56,
// toe float 442 -> 448, the rest unchanged (style accuracy 86.9 -> 87.2
// %). Without the pitch bound: hover 319, but the foot left the floor at
// 59-79 degrees (median per style; the lock's 51-74, the network's own
// 42-66, real takes 43-60), standing on tiptoe; rise and land 2.5 and 3 (unbounded): hover 259; no
// speed fade: contact speed 447, scuff 446 (active at 1.8 m/s on the
// circle); pitching the foot about the ankle instead of the toe (the toe
// swings back under it): contact speed 424, scuff 399.
constexpr double kToeFloor = 0.005, kToeRise = 1.1, kToeLand = 2.0;
void steep_toes(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int toe = gj.toe[side], ankle = gj.ankle[side];
  std::vector<double> travel(T, 0.0), down(T, 0.0);
  for (int f = 1; f < T; ++f) {
    const Vec3 d = P(f, toe) - P(f - 1, toe);
    travel[f] = travel[f - 1] + std::hypot(d.x, d.z);
  }
  std::vector<int> next(T, -1);
  for (int f = T - 1, n = -1; f >= 0; --f) next[f] = n = P(f, toe).y < kToeFloor ? f : n;
  for (int f = 0, last = -1; f < T; ++f) {
    const double y = P(f, toe).y;
    if (y < kToeFloor) { last = f; continue; }
    double cap = 1e9;
    if (last >= 0) cap = std::min(cap, kToeRise * (travel[f] - travel[last]));
    if (next[f] >= 0) cap = std::min(cap, kToeLand * (travel[next[f]] - travel[f]));
    down[f] = std::max(0.0, y - std::max(cap, kToeFloor));
  }
  const std::vector<double> lower = dilate_smooth(down, fps);
  for (int f = 0; f < T; ++f) {
    const int a0 = std::max(f - 1, 0), a1 = std::min(f + 1, T - 1);
    const double v = (travel[a1] - travel[a0]) * fps / std::max(a1 - a0, 1);
    const double x = std::clamp((v - kLiftSpeed) / (kScuffSpeed - kLiftSpeed), 0.0, 1.0);
    const double dy = std::min(lower[f] * (1 - x * x * (3 - 2 * x)), P(f, toe).y);
    if (dy <= 1e-9) continue;
    // The toe lowered in place, the ankle onto the sphere about it nearest
    // where it was (the foot turning about the toe), the knee by IK; where
    // the leg cannot reach, the toe stays the bone's length from the ankle.
    // No steeper than kMaxFootPitch: the lowering halved until the foot is
    // (up to 5 times; else the frame is left as it was).
    const Vec3 a = P(f, ankle), k0 = P(f, gj.knee[side]), t0 = P(f, toe);
    const double len = norm(t0 - a);
    for (int it = 0; it < 6; ++it) {
      const Vec3 t = t0 - Vec3{0, dy * std::ldexp(1.0, -it), 0};
      P(f, gj.knee[side]) = k0, P(f, ankle) = a;
      two_bone_ik(P(f, gj.hip[side]), &P(f, gj.knee[side]), &P(f, ankle), t + unitv(a - t) * len, nullptr, &t);
      P(f, toe) = P(f, ankle) + unitv(t - P(f, ankle)) * len;
      if (foot_pitch(P(f, ankle), P(f, toe)) <= kMaxFootPitch) break;
      if (it == 5) P(f, gj.knee[side]) = k0, P(f, ankle) = a, P(f, toe) = t0;
    }
  }
}

// No foot on tiptoe: where a toe within kTiptoeHeight of the floor has its
// foot pitched past kFlatPitch (under gait.h's kMaxFootPitch), the foot
// turns about the ankle to kFlatPitch (fading out as the toe rises from 1
// to 2 kTiptoeHeight): the toe leaves the floor a little earlier, forward
// and up. The network stood on tiptoe in 0.1-1 % of its toe frames
// (default model, drawn walks at 30 fps), real takes of most styles never.
// A run of turned frames whose toe would then accelerate past kFlatAccel
// (m/s^2; real takes' p99 over all joints 14-51), and more than before, is
// left as it was (a fast swing skimming the floor: angry on the corners).
// It runs at the generated rate and again on the export's spline.
// mg eval, default model: tiptoe bar 221 -> 445 of 448 walks, toe hover 270
// -> 263, scuff 447 -> 446, walks passing every bar in the styles with >= 20
// s of data 67 -> 168 of 280, the bars unchanged; wide: tiptoe 221
// -> 604 of 672, hover 320 -> 306, contact speed 635 -> 632, strides 577 ->
// 583. The turn dilated and smoothed over +-fps/15 frames: default contact
// speed 448 -> 446 (active, the toe moved forward over more frames); no
// accel guard: a spike (angry); about the toe (ankle lowered by IK): 45
// walks with a spike.
constexpr double kFlatPitch = 70, kFlatAccel = 60;
bool flat_tiptoes(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int toe = gj.toe[side], ankle = gj.ankle[side];
  auto pitch = [&](int f) { return foot_pitch(P(f, ankle), P(f, toe)); };
  std::vector<double> turn(T, 0.0);  // degrees
  for (int f = 0; f < T; ++f) {
    const double x = std::clamp(2 - P(f, toe).y / kTiptoeHeight, 0.0, 1.0);
    turn[f] = std::max(0.0, pitch(f) - kFlatPitch) * x * x * (3 - 2 * x);
  }
  bool moved = false;
  std::vector<Vec3> saved;
  for_each_run(turn, [&](int a, int b) {
    const int lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1);
    const double before = peak_accel(positions, J, fps, lo, hi, {toe});
    saved.clear();
    for (int f = a; f < b; ++f) {
      saved.push_back(P(f, toe));
      const Vec3 d = P(f, toe) - P(f, ankle);
      const double h = std::hypot(d.x, d.z), r = (pitch(f) - turn[f]) * kPi / 180;
      if (h > 1e-9) P(f, toe) = P(f, ankle) + Vec3{d.x / h * std::cos(r), -std::sin(r), d.z / h * std::cos(r)} * norm(d);
    }
    const double after = peak_accel(positions, J, fps, lo, hi, {toe});
    if (after > kFlatAccel && after > before)
      for (int f = a; f < b; ++f) P(f, toe) = saved[f - a];
    else
      moved = true;
  });
  return moved;
}

// One side's ("Left", "Right") arm chain: upper arm, forearm, hand (-1 where absent).
struct ArmJoints {
  int arm, fore, hand;
  bool ok() const { return arm >= 0 && fore >= 0 && hand >= 0; }
};
ArmJoints arm_joints(const Skeleton& s, const std::string& side) { return {s.find(side + "Arm"), s.find(side + "ForeArm"), s.find(side + "Hand")}; }

// A knee that pops to the other side of its hip-ankle line for a frame
// (past kKneePop m/s^2 at the generated rate, bent back where the frames
// either side bend it forward): an IK of the cleanup took its bend plane
// from a knee millimetres off that line. It is turned about the line to
// its neighbours' side, hip, ankle and bone lengths kept. Wide model:
// marching and clumsy knees bent 11-14 cm back for one frame, 103-123
// m/s^2 at 30 fps.
constexpr double kKneePop = 60;
void unflip_knees(const GaitJoints& gj, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  for (int side = 0; side < 2; ++side) {
    const int hip = gj.hip[side], knee = gj.knee[side], ankle = gj.ankle[side];
    auto bend = [&](int f) {  // the knee's offset from its hip-ankle line
      const Vec3 u = unitv(P(f, ankle) - P(f, hip)), k = P(f, knee) - P(f, hip);
      return k - u * dot(k, u);
    };
    for (int f = 1; f + 1 < T; ++f) {
      if (peak_accel(positions, J, fps, f - 1, f + 1, {knee}) <= kKneePop) continue;
      const Vec3 around = bend(f - 1) + bend(f + 1);
      if (dot(bend(f), around) >= 0) continue;
      const Vec3 pole = P(f, hip) + around, target = P(f, ankle);
      two_bone_ik(P(f, hip), &P(f, knee), &P(f, ankle), target, &pole);
    }
  }
}

// An arm that flicks (a hand past kArmAccel m/s^2 at the generated rate;
// the Bandai-Namco takes' hands: p99.9 52, one frame of 114 000 at 63.5) is
// eased there: the elbow's and hand's offsets from the shoulder averaged
// over [1 2 1] at the flick and a frame either side, up to kArmPasses times,
// the bone lengths put back after each pass. Where the take drifted more
// (style_track), hands flicked past 100 m/s^2 at 30 fps: default model at
// drift 0.85, 4 walks (active, musical), none once eased; wide model at 1.0,
// spike-free walks 657 -> 664 of 672.
constexpr double kArmAccel = 60;
constexpr int kArmPasses = 3;
void ease_arms(const Skeleton& s, Vec3* positions, int T, int J, double fps) {
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  for (const char* side : {"Left", "Right"}) {
    const ArmJoints aj = arm_joints(s, side);
    if (!aj.ok() || T < 3) continue;
    const int arm = aj.arm, fore = aj.fore, hand = aj.hand;
    for (int pass = 0; pass < kArmPasses; ++pass) {
      std::vector<uint8_t> ease(T, 0);
      bool any = false;
      for (int f = 1; f + 1 < T; ++f)
        if (norm(P(f + 1, hand) - P(f, hand) * 2 + P(f - 1, hand)) * fps * fps > kArmAccel) ease[f - 1] = ease[f] = ease[f + 1] = 1, any = true;
      if (!any) break;
      std::vector<Vec3> e(T), h(T);
      for (int f = 0; f < T; ++f) e[f] = P(f, fore) - P(f, arm), h[f] = P(f, hand) - P(f, arm);
      for (int f = 1; f + 1 < T; ++f) {
        if (!ease[f]) continue;
        const Vec3 ef = (e[f - 1] + e[f] * 2.0 + e[f + 1]) * 0.25, hf = (h[f - 1] + h[f] * 2.0 + h[f + 1]) * 0.25;
        const double l1 = norm(e[f]), l2 = norm(h[f] - e[f]);
        const Vec3 elbow = P(f, arm) + unitv(ef) * l1;
        P(f, hand) = elbow + unitv(P(f, arm) + hf - elbow) * l2;
        P(f, fore) = elbow;
      }
    }
  }
}

// The joints at and below top (parents precede children).
std::vector<uint8_t> subtree_of(const Skeleton& s, int top) {
  std::vector<uint8_t> in(s.size(), 0);
  in[top] = 1;
  for (int j = top + 1; j < s.size(); ++j) in[j] = s.parents[j] >= 0 && in[s.parents[j]];
  return in;
}

// Turns v in the up-forward plane, +y toward +z by a radians.
Vec3 tilt(Vec3 v, double a) {
  const double c = std::cos(a), sn = std::sin(a);
  return Vec3{v.x, v.y * c - v.z * sn, v.y * sn + v.z * c};
}

// A hand's forward offset from the hips per frame, on path-frame poses.
std::vector<double> hand_ahead(int hand, int T, int J, const Vec3* L) {
  std::vector<double> z(T);
  for (int f = 0; f < T; ++f) z[f] = L[static_cast<size_t>(f) * J + hand].z - L[static_cast<size_t>(f) * J].z;
  return z;
}

// Arm swing as gait_measure reads it, on path-frame poses: p95 - p5 of the
// hands' forward offset from the hips, the mean of both arms (m).
double arm_swing_range(const Skeleton& s, int T, const Vec3* L) {
  double sum = 0;
  int n = 0;
  for (const char* side : {"Left", "Right"}) {
    const int hand = arm_joints(s, side).hand;
    if (hand < 0) continue;
    const std::vector<double> z = hand_ahead(hand, T, s.size(), L);
    sum += percentile(z, 0.95) - percentile(z, 0.05);
    ++n;
  }
  return n ? sum / n : 0;
}

// The 99th percentile over frames of both hands' acceleration (m/s^2) on
// path-frame poses.
double hands_accel(const Skeleton& s, int T, double fps, const Vec3* L) {
  const int J = s.size();
  std::vector<double> a;
  for (const char* side : {"Left", "Right"}) {
    const int hand = arm_joints(s, side).hand;
    if (hand < 0) continue;
    for (int f = 1; f + 1 < T; ++f) {
      const size_t i = static_cast<size_t>(f) * J + hand;
      a.push_back(norm(L[i + J] - L[i] * 2.0 + L[i - J]) * fps * fps);
    }
  }
  return percentile(a, 0.99);
}

// Each arm (the forearm and hand) turned about its shoulder so that the
// hand's forward offset from the hips moves gain times as far from its mean
// over kTakeSwingSeconds: the least turn that moves the hand forward by dz,
// r the hand's offset from the shoulder and f forward, is about the axis
// r x f by dz |r x f| / (|r x f|^2 + kArmSoft^2): about the side axis for a
// hanging arm, about the vertical for one held out sideways, and small where
// the arm points forward or back and no turn moves the hand forward. A
// rigid turn: bone lengths stay.
constexpr double kTakeSwingSeconds = 8.0;
constexpr double kArmSoft = 0.15;  // m
constexpr double kArmEase = 4;     // generated frames
void scale_arm_swing(const Skeleton& s, double gain, double fps, int T, Vec3* L) {
  const int J = s.size();
  const int half = std::max(1, static_cast<int>(std::lround(kTakeSwingSeconds * fps / 2)));
  for (const char* side : {"Left", "Right"}) {
    const ArmJoints aj = arm_joints(s, side);
    if (!aj.ok()) continue;
    const int arm = aj.arm, hand = aj.hand;
    const std::vector<double> z = hand_ahead(hand, T, J, L);
    std::vector<double> sum(T + 1, 0.0);
    for (int f = 0; f < T; ++f) sum[f + 1] = sum[f] + z[f];
    std::vector<Vec3> turn(T);  // rotation vectors
    for (int f = 0; f < T; ++f) {
      const int a = std::max(0, f - half), b = std::min(T, f + half + 1);
      const double dz = (gain - 1) * (z[f] - (sum[b] - sum[a]) / (b - a));
      const Vec3 r = L[static_cast<size_t>(f) * J + hand] - L[static_cast<size_t>(f) * J + arm];
      const Vec3 axis{r.y, -r.x, 0};  // r x forward
      turn[f] = axis * (dz / (dot(axis, axis) + kArmSoft * kArmSoft));
    }
    const std::vector<uint8_t> in = subtree_of(s, aj.fore);
    for (int f = 0; f < T; ++f) {
      Vec3* P = L + static_cast<size_t>(f) * J;
      // Averaged over [1 2 1]: the turn's own wiggle (its gain follows the
      // hand's place) would jerk the hand.
      // And eased in and out over the walk's first and last kArmEase frames:
      // the export holds its ends still in acceleration, and a hand turned
      // far back there jerked (angry at 1.9 m/s: 106 m/s^2 at 30 fps).
      const double e = std::min(1.0, std::min(f, T - 1 - f) / kArmEase), ease = e * e * (3 - 2 * e);
      const Vec3 t = (turn[std::max(f - 1, 0)] + turn[f] * 2.0 + turn[std::min(f + 1, T - 1)]) * (ease / 4);
      const double angle = norm(t);
      if (angle < 1e-12) continue;
      const Quat q = quat_axis_angle(t * (1 / angle), angle);
      for (int j = 0; j < J; ++j)
        if (in[j]) P[j] = P[arm] + rotate(q, P[j] - P[arm]);
    }
  }
}

// Bends each swing's knee further by gain (gait_knee_gain): (gain - 1) times
// its flexion above the line joining the flexion at the swing's ends (the
// frames either side of it, in contact), the shank and foot turned about
// the knee in the leg's plane, so the thigh, the contacts and the bones'
// lengths are kept and the swing's own timing shapes the bend; only while
// the other foot is down (planted, its toe under kFlightHeight; smoothed
// over a generated frame), so the earlier lift leaves no frame without a
// foot on the floor. A swing whose leg would then accelerate past
// kLiftAccel, and faster than before, gets 3/4, 1/2 or 1/4 of it, or none
// (as swing_clearance). mg eval, wide model: knee bar 670 -> 672 of 672
// (sad at 1.8 m/s 56.0 / 53.2 -> 64.9 / 60.5 degrees, bar 56.6), contact
// speed 650 -> 651, heels 445 -> 446; default model: bars unchanged (sad
// at 1.8 m/s 52.6 -> 60.1). Bending while the other toe is up too: default
// flight bar 443 -> 442.
void bend_swing_knees(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, const std::vector<uint8_t>& other, Vec3* positions, int T, int J,
                      double fps, double gain) {
  if (!(gain > 1)) return;
  auto P = [&](int f, int j) -> Vec3& { return positions[static_cast<size_t>(f) * J + j]; };
  const int hip = gj.hip[side], knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  std::vector<double> down(T);
  for (int f = 0; f < T; ++f) down[f] = other[f] && P(f, gj.toe[1 - side]).y < kFlightHeight;
  down = triangle_smooth(down, fps);
  auto flex = [&](int f) {
    const Vec3 a = P(f, knee) - P(f, hip), b = P(f, ankle) - P(f, knee);
    return std::acos(std::clamp(dot(a, b) / std::max(norm(a) * norm(b), 1e-12), -1.0, 1.0));
  };
  LegFrames saved(gj, side, positions, J);
  std::vector<double> bend(T, 0.0);
  for (int a = 0; a < T;) {
    if (contact[a]) {
      ++a;
      continue;
    }
    int b = a;
    while (b < T && !contact[b]) ++b;
    const int e0 = std::max(a - 1, 0), e1 = std::min(b, T - 1), lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1);
    const double f0 = flex(e0), f1 = flex(e1);
    for (int f = a; f < b; ++f) bend[f] = (gain - 1) * down[f] * std::max(0.0, flex(f) - (f0 + (f1 - f0) * (f - e0) / std::max(e1 - e0, 1)));
    const double before = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
    saved.save(a, b);
    for (double scale = 1; scale > 0; scale -= 0.25) {
      for (int f = a; f < b; ++f) {
        const Vec3 n = cross(P(f, knee) - P(f, hip), P(f, ankle) - P(f, knee));
        if (bend[f] <= 0 || norm(n) < 1e-9) continue;
        const Quat q = quat_axis_angle(unitv(n), scale * bend[f]);
        P(f, ankle) = P(f, knee) + rotate(q, P(f, ankle) - P(f, knee));
        P(f, toe) = P(f, knee) + rotate(q, P(f, toe) - P(f, knee));
      }
      if (peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe}) <= std::max(kLiftAccel, before)) break;
      saved.restore();
    }
    a = b;
  }
}

}  // namespace

double walk_take_variation(const Skeleton& s, const TakeVariation& take, double fps, int T, Vec3* L) {
  const int J = s.size();
  const int spine = s.find("Spine");
  if (take.lean != 0 && spine > 0) {
    const std::vector<uint8_t> in = subtree_of(s, spine);
    const double a = take.lean * kPi / 180;
    for (int f = 0; f < T; ++f) {
      Vec3* P = L + static_cast<size_t>(f) * J;
      const Vec3 pivot = P[0];
      for (int j = 0; j < J; ++j)
        if (in[j]) P[j] = pivot + tilt(P[j] - pivot, a);
    }
  }
  if (take.swing_gain == 1 || T < 2) return 0;
  // The hands' swing about the hips is the arms' about the shoulders plus
  // the trunk's: the arms' gain that moves the first by swing_gain, from
  // one secant step on the measured range.
  const double a0 = arm_swing_range(s, T, L), want = take.swing_gain * a0;
  std::vector<Vec3> trial(L, L + static_cast<size_t>(T) * J);
  scale_arm_swing(s, take.swing_gain, fps, T, trial.data());
  const double a1 = arm_swing_range(s, T, trial.data());
  // The step's factor on the arms' change kept to [1, kArmBoost], their gain
  // to [kMinArmGain, kMaxArmGain]: a range that barely moves or moves the
  // wrong way says the arms do not make it.
  constexpr double kArmBoost = 2.5, kMinArmGain = 0.2, kMaxArmGain = 3.0;
  double boost = (a1 - a0) * (want - a0) > 0 ? std::clamp((want - a0) / (a1 - a0), 1.0, kArmBoost) : 1.0;
  // A wider swing's boost is halved (up to three times) while the hands'
  // acceleration p99 would grow by more than 1.25 x the swing: a swing x
  // times as wide at the same cadence accelerates x times as much, and
  // boosting the arms' own part to make it jerked them (default happy seed
  // 4, x 1.5: 33 -> 68 m/s^2 at 15 fps, now 56). mg eval: default bar 18
  // 422 -> 423 of 448, drawn-path accuracy 93.8 -> 94.7 %, the rest
  // unchanged; without the 1.25, wide musical's seeds' arm swing spread
  // 21.15 -> 19.79 cm, under half its takes' (20.33).
  const double acc0 = take.swing_gain > 1 ? hands_accel(s, T, fps, L) : 0;  // the take-free walk's hands
  const double most = take.swing_gain > 1 && boost > 1 ? 1.25 * acc0 * take.swing_gain : INFINITY;
  auto arm_gain = [&] { return std::clamp(1 + (take.swing_gain - 1) * boost, kMinArmGain, kMaxArmGain); };
  for (int k = 0; arm_gain() != take.swing_gain; ++k) {  // else trial holds the walk at that gain already
    trial.assign(L, L + static_cast<size_t>(T) * J);
    scale_arm_swing(s, arm_gain(), fps, T, trial.data());
    if (k == 3 || boost <= 1 || hands_accel(s, T, fps, trial.data()) <= most) break;
    boost = 1 + (boost - 1) / 2;
  }
  // Nor do a wider take's hands move faster than any real take does (the
  // model's largest GaitStyle::accel_top, in TakeVariation::hands_accel) or
  // than the take-free walk's where that is faster: the gain's excess is
  // halved, up to four times. At angry's 1.9 m/s the take-free hands reach
  // 47 m/s^2 (p99 at 15 fps), seed 4's (x 1.28) 58, the Bandai-Namco takes'
  // fastest joints 45. mg eval, default model (with the eased landings):
  // walks whose 30 fps acceleration p99 is above 51 m/s^2 (issue 11's real
  // range, 14-51) 7 -> 0 of 448 (angry seeds 2 and 4), bar 18 429 -> 432,
  // seeds spreading like takes 16 of 16 still, the rest unchanged; wide
  // (fastest take 67.6): no walk changed. Capped at each style's own
  // fastest take instead: proud's and sad's seeds no longer spread their
  // arm swing like their takes (default 14 of 16 styles, wide 17 of 19).
  bool held = false;
  if (take.swing_gain > 1 && take.hands_accel > 0) {
    const double most_real = std::max(acc0, take.hands_accel);
    double gain = arm_gain();
    for (int k = 0; k < 4 && hands_accel(s, T, fps, trial.data()) > most_real; ++k) {
      gain = 1 + (gain - 1) / 2;
      trial.assign(L, L + static_cast<size_t>(T) * J);
      scale_arm_swing(s, gain, fps, T, trial.data());
      held = true;
    }
  }
  std::copy(trial.begin(), trial.end(), L);
  return held && a0 > 0 ? arm_swing_range(s, T, L) / a0 : 0;
}

void walk_foot_cleanup(const Skeleton& s, const WalkOptions& opt, Walk* w) {
  const int T = w->frames, J = w->joints;
  w->contact.assign(static_cast<size_t>(T) * 2, 0);
  GaitJoints gj = gait_joints(s);
  if (!gj.ok || T < 3) return;
  auto P = [&](int f, int j) -> Vec3& { return w->positions[static_cast<size_t>(f) * J + j]; };
  if (opt.foot_cleanup) ground_body(gj, w->positions.data(), T, J);
  // Planted: the toe near the floor and not swinging (a swinging toe that
  // skims the floor moves at 2 m/s and more; a planted one that slides, far
  // slower), and not a toe lifting off out of phase (kStanceRise).
  std::vector<uint8_t> planted[2];
  std::vector<double> speeds[2];             // m/s, horizontal
  std::vector<std::pair<int, int>> segs[2];  // contacts, [begin, end)
  for (int side = 0; side < 2; ++side) {
    const int toe = gj.toe[side];
    std::vector<uint8_t>& c = planted[side];
    std::vector<double>& speed = speeds[side];
    c.assign(T, 0);
    speed.assign(T, 0);
    for (int f = 0; f < T; ++f) {
      const Vec3 v = joint_velocity(w->positions.data(), J, toe, T, f, w->fps);
      speed[f] = std::hypot(v.x, v.z);
      const bool when = w->phase.size() != static_cast<size_t>(T) || v.y <= kStanceRise ||
                        std::max(gait_planted(opt.gait.gait.stance, side, w->phase[f]), gait_planted(opt.gait.gait.stance, side, w->phase[f] + kStanceLead)) >= kStanceGate;
      c[f] = P(f, toe).y < opt.contact_height && speed[f] < opt.contact_speed && when;
    }
  }
  auto mend = [&](std::vector<uint8_t>& c) {  // fill one-frame gaps, drop one-frame contacts
    for (int f = 1; f + 1 < T; ++f)
      if (!c[f] && c[f - 1] && c[f + 1]) c[f] = 1;
    for (int f = 1; f + 1 < T; ++f)
      if (c[f] && !c[f - 1] && !c[f + 1]) c[f] = 0;
  };
  for (std::vector<uint8_t>& c : planted) mend(c);
  std::vector<uint8_t> filled[2];
  if (opt.foot_cleanup) {
    support_flights(gj, w->positions.data(), T, J, speeds, opt.contact_speed, planted, filled);
    for (std::vector<uint8_t>& c : planted) mend(c);
  }
  for (int side = 0; side < 2; ++side) {
    const std::vector<uint8_t>& c = planted[side];
    for (int f = 0; f < T;) {
      if (!c[f]) { ++f; continue; }
      int e = f;
      while (e < T && c[e]) ++e;
      segs[side].push_back({f, e});
      f = e;
    }
    for (const auto& sg : segs[side])
      for (int k = sg.first; k < sg.second; ++k) w->contact[static_cast<size_t>(k) * 2 + side] = 1;
  }
  if (!opt.foot_cleanup) return;
  w->cleaned = true;
  w->swing_clear = std::max(kSwingClearance, opt.gait.gait.swing_clear);
  w->swing_height = opt.gait.gait.swing_height;
  double knee_gain = 1;
  if (T > 1 && w->path.size() == static_cast<size_t>(T)) {  // the style's swing height and knee bend at the walk's median speed
    std::vector<double> v(T - 1);
    for (int f = 0; f + 1 < T; ++f) v[f] = std::hypot(w->path[f + 1].x - w->path[f].x, w->path[f + 1].z - w->path[f].z) * w->fps;
    const double speed = percentile(std::move(v), 0.5);
    w->swing_height = gait_swing_height(opt.gait.gait, speed);  // raised by the export
    knee_gain = gait_knee_gain(opt.gait.gait, speed);
  }
  w->ankle_floor = opt.gait.gait.ankle_floor;
  for (int side = 0; side < 2; ++side) {
    const int toe = gj.toe[side];
    const std::vector<double>& speed = speeds[side];
    const std::vector<uint8_t>& other = planted[1 - side];
    const std::vector<std::pair<int, int>>& seg = segs[side];
    // Each contact locks the toe (on the floor) at its mean ground position,
    // blended in and out with a smoothstep over at most blend_frames, and
    // never past half the gap to the next contact, so locks never overlap
    // and the correction has no jump. Out over at most a third of it: the
    // blend pulls the lifting toe back toward its anchor, and over half of
    // a fast walk's short swing it held the knee straighter (sad at 1.8 m/s:
    // the knees' 95th percentile 54.0 / 62.5 degrees before the lock, 49.9 /
    // 57.2 after); where that jerks the leg past kLiftAccel, half. mg eval,
    // default model: knee bar 447 -> 448 of 448 walks (sad at 1.8 m/s on
    // the circle 48.7 -> 52.7 degrees, bar 48.8), hover 274 -> 294, heels
    // 377 -> 383, swing height 447 -> 445, walks in the 10 styles with >=
    // 20 s passing every bar 151 -> 161 of 280; wide: knee 666 -> 670,
    // hover 379 -> 412, toes still 667 -> 666, contact speed 648 -> 646
    // (depressed and sexy, 2-4 s of data), float 615 -> 613, the >= 20 s
    // styles' issue bars 410 -> 413 of 420, every bar 109 -> 140. A third
    // without the fallback: 4 michael-jackson walks spiked (a moonwalk's
    // sliding toe let go fast); a third of the gap in too: default contact
    // speed 448 -> 447, wide 648 -> 645 (old at 1.4 m/s on the circle 11.5
    // -> 21.3 cm/s).
    std::vector<Vec3> shift(T);
    std::vector<double> weight(T, 0.0), held(T, 0.0), flat(T, 0.0);
    std::vector<Vec3> landing(T);           // the eased landings' horizontal corrections
    std::vector<int> land_from(seg.size());  // each lock's first blend-in frame
    std::vector<uint8_t> eased(T, 0);
    auto lock = [&](size_t i, bool short_out) {
      const int f = seg[i].first, e = seg[i].second;
      // A support the flight fill planted: a hovering foot is often turned
      // heel-down, so brought down its heel goes through the floor; its
      // ankle is raised to the style's lowest (as heels_above_floor).
      const bool fill = std::any_of(filled[side].begin() + f, filled[side].begin() + e, [](uint8_t x) { return x != 0; });
      const int gap_before = i > 0 ? f - seg[i - 1].second : T, gap_after = i + 1 < seg.size() ? seg[i + 1].first - e : T;
      const int rin = std::min(opt.blend_frames, gap_before / 2), rout = std::min(opt.blend_frames, short_out ? gap_after / 3 : gap_after / 2);
      Vec3 anchor;
      for (int k = f; k < e; ++k) anchor = anchor + P(k, toe);
      anchor = anchor * (1.0 / (e - f));
      for (int k = std::max(0, f - rin); k < std::min(T, e + rout); ++k) {
        double x = k < f ? 1.0 - double(f - k) / (rin + 1) : k >= e ? 1.0 - double(k - e + 1) / (rout + 1) : 1.0;
        weight[k] = x * x * (3 - 2 * x);
        flat[k] = fill ? weight[k] : 0.0;
        // The toe keeps the network's own small motion about the anchor (a
        // foot rolls and pivots: real toes move 1-15 cm/s while down), softly
        // bounded to lock_residual: o' = o r / sqrt(r^2 + |o|^2). Its height
        // above the floor the same way, to kHeightResidual of it, where it
        // is still (the network holds planted toes up to the contact height),
        // fading out as it speeds up to lift off: pulling a lifting toe down
        // straightens the knee that swings it. But while the other foot is
        // off the floor this toe is the support and is held down whatever
        // its speed, up to its contact's last kSupportTail frames (walking
        // always has a foot down: see kSupportTail).
        Vec3 o = P(k, toe) - anchor;
        o.y = 0;
        auto keep = [](double len, double r) { return r > 0 ? r / std::sqrt(r * r + len * len) : 0.0; };
        shift[k] = o * (keep(norm(o), opt.lock_residual) - 1);
        const double h = std::max(0.0, P(k, toe).y);
        const bool support = !other[k] && k >= f && k < e - kSupportTail;
        const double still = support ? 1.0 : 1.0 - std::clamp((speed[k] - kToeStillSpeed) / (kLiftSpeed - kToeStillSpeed), 0.0, 1.0);
        shift[k].y = h * (keep(h, kHeightResidual * opt.lock_residual) - 1) * still * still * (3 - 2 * still);
      }
      // The eased landing (below): the correction C and its change per
      // frame V at the contact's first frame, reached from none along the
      // blend-in frames by a cubic Hermite.
      const Vec3 C{shift[f].x, 0, shift[f].z}, V = f + 1 < e ? Vec3{shift[f + 1].x - shift[f].x, 0, shift[f + 1].z - shift[f].z} : Vec3{};
      land_from[i] = std::max(0, f - rin);
      for (int k = land_from[i]; k < f; ++k) {
        const double x = double(k - (f - rin - 1)) / (rin + 1);
        landing[k] = C * (x * x * (3 - 2 * x)) + V * (x * x * (x - 1) * (rin + 1));
      }
    };
    for (size_t i = 0; i < seg.size(); ++i) {
      lock(i, true);
      for (int k = seg[i].first; k < seg[i].second - kSupportTail; ++k) held[k] = !other[k];
    }
    // Where a support toe is still above its lock's height with the knee
    // straight (the network stretches a fast walk's stance leg past its
    // bones' length: not-confident at 1.8 m/s, hip to ankle 83.7 cm against
    // 80.1, so the rigid leg held its toe 3-7 cm up, its heel on the floor),
    // the foot turns down about the ankle to that height (lower_toe), the
    // leg then moved by the toe's horizontal change so the toe stays where
    // the lock put it (twice: the move can lift it again). Faded in and
    // out over a generated frame (triangle_smooth) around the support
    // frames. mg eval, wide model: toe float bar 574 -> 615 of 672 walks,
    // toe hover 354 -> 379, toes still 661 -> 667, heels 421 -> 426, the 15
    // styles with >= 20 s: the bars 402 -> 410 of 420 walks, every
    // bar 98 -> 109; default model: hover 270 -> 274, heels 378 -> 377, sad
    // at 1.8 m/s on the circle's knee range 48.86 -> 48.66 degrees (bar
    // 48.85). Turned at every lock frame: float 620 but contact speed 648
    // -> 643 and knee 666 -> 661; without the leg move: float 610, contact
    // speed 647; the whole body lowered to the lower toe instead (no
    // erosion in ground_body): float 613 but knee 666 -> 640, swing height
    // 620 -> 588.
    held = triangle_smooth(held, w->fps);
    auto apply = [&](int f) {
      Vec3 d = shift[f] * weight[f];
      if (eased[f]) d.x = landing[f].x, d.z = landing[f].z;
      const double y = P(f, toe).y;
      d.y = std::max(y + d.y, 0.0) - y;  // and never below the floor
      if (norm(d) >= 1e-9) leg_move(gj, side, &P(f, 0), d);
      for (int it = 0; it < 2 && held[f] > 0; ++it) {
        const Vec3 t0 = P(f, toe);
        lower_toe(gj, side, &P(f, 0), t0.y - held[f] * (t0.y - y - d.y));
        Vec3 back = t0 - P(f, toe);
        back.y = 0;
        if (norm(back) < 1e-6) break;
        leg_move(gj, side, &P(f, 0), back);
      }
      if (flat[f] > 0) heel_up(gj, side, &P(f, 0), flat[f] * (w->ankle_floor - P(f, gj.ankle[side]).y));
    };
    LegFrames before(gj, side, w->positions.data(), J);
    before.save(0, T);
    for (int f = 0; f < T; ++f) apply(f);
    for (size_t i = 0; i < seg.size(); ++i) {  // a blend-out that jerks the leg takes the longer one
      const int e = seg[i].second, gap_after = i + 1 < seg.size() ? seg[i + 1].first - e : T;
      const int b = std::min(T, e + std::min(opt.blend_frames, gap_after / 2));
      if (peak_accel(w->positions.data(), J, w->fps, std::max(e - 2, 0), std::min(b + 1, T - 1), {gj.knee[side], gj.ankle[side], toe}) <= kLiftAccel) continue;
      before.restore(e, b);
      lock(i, false);
      for (int f = e; f < b; ++f) apply(f);
    }
    // A blend-in pulls the still swinging toe onto its anchor before the
    // contact, and a leg reaching for it snaps straight (angry at 1.9 m/s:
    // knees at 40-47 m/s^2 at 15 fps mid-swing, the network's 10-15, and
    // the toe lifted 2-3 cm where the IK fell short). A blend-in that
    // accelerates the leg past kLandAccel eases the toe's horizontal
    // correction in along the swing's own approach instead (the Hermite in
    // lock), kept where that is calmer, under kLiftAccel, and the toe meets
    // the contact no faster than it did or than kLiftSpeed. mg eval,
    // default model: walks whose 30 fps acceleration p99 is above 51 m/s^2
    // 9 -> 7 of 448 (median p99 30.3 -> 30.0), bar 18 423 -> 429, heels 384
    // -> 396, hover 294 -> 297, but strides 429 -> 428, scuff 447 -> 446,
    // swing height 445 -> 444; wide: heels 426 -> 445, strides 574 -> 578,
    // hover 410 -> 412, float 632 -> 631, swing height 623 -> 622. Meeting
    // the contact at any speed: 6 walks above 51 but contact speed 448 ->
    // 444 and scuff 447 -> 443 (fast walks' toes slid in); at no more than
    // before: hardly a landing eased (9 walks). The blend-in moved by the
    // contact's first offset alone (no Hermite, no guard): contact speed
    // 395, spike-free 417 (toes reached the floor sliding).
    for (size_t i = 0; i < seg.size(); ++i) {
      const int f = seg[i].first, a = land_from[i], lo = std::max(a - 2, 0), hi = std::min(f + 1, T - 1);
      if (a >= f) continue;
      auto peak = [&] { return peak_accel(w->positions.data(), J, w->fps, lo, hi, {gj.knee[side], gj.ankle[side], toe}); };
      auto arrival = [&] {  // the toe's speed at the contact's first frame
        const Vec3 d = P(std::min(f + 1, T - 1), toe) - P(std::max(f - 1, 0), toe);
        return std::hypot(d.x, d.z) * w->fps / 2;
      };
      const double pulled = peak();
      if (pulled <= kLandAccel) continue;
      const double arrived = std::max(arrival(), kLiftSpeed);
      LegFrames kept(gj, side, w->positions.data(), J);
      kept.save(a, f);
      before.restore(a, f);
      for (int k = a; k < f; ++k) eased[k] = 1, apply(k);
      const double calmer = peak();
      if (calmer < pulled && calmer <= kLiftAccel && arrival() <= arrived) continue;
      kept.restore();
      for (int k = a; k < f; ++k) eased[k] = 0;
    }
    bend_swing_knees(gj, side, planted[side], planted[1 - side], w->positions.data(), T, J, w->fps, knee_gain);
    steep_toes(gj, side, w->positions.data(), T, J, w->fps);
    flat_tiptoes(gj, side, w->positions.data(), T, J, w->fps);
    const double raise = swing_raise(gj, side, planted[side], w->positions.data(), T, J, w->fps, opt.gait.gait.swing_height);
    swing_clearance(gj, side, planted[side], w->positions.data(), T, J, w->fps, w->swing_clear, raise);  // planted: the contacts' frames
    for (size_t i = 0; i + 1 < seg.size(); ++i) retime_swing(gj, side, w->positions.data(), J, w->fps, seg[i].second - 1, seg[i + 1].first);
  }
  unflip_knees(gj, w->positions.data(), T, J, w->fps);
  ease_arms(s, w->positions.data(), T, J, w->fps);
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
