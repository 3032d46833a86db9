// walk_take.cpp: a take's lean and arm swing (walk_take_variation in walk.h).
#include <algorithm>
#include <cmath>

#include "walk.h"
#include "walk_legs.h"

namespace mg {

namespace {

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

}  // namespace mg
