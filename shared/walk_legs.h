// walk_legs.h: the leg and foot geometry the walk's stages share (internal
// to the core): two-bone IK and foot turns on one pose, the acceleration
// guard the fixes are kept by, and the per-leg fixes that the foot cleanup
// (walk_cleanup.cpp) runs at the generated rate and the export (walk.cpp,
// walk_resample) again on its frames. Positions are frames x J, metres, y up.
#pragma once

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "gait.h"
#include "math3.h"
#include "skeleton.h"

namespace mg {

// m/s: a locked toe slower than kToeStillSpeed is pulled onto the floor,
// one faster than this (lifting off) keeps its height.
constexpr double kLiftSpeed = 0.5;
// m/s^2 at the generated rate: a swing whose toe accelerates past
// kSwingAccel is re-timed (walk_cleanup.cpp, retime_swing, which says what
// that measured), a lift that would pitch the leg past it lifts it instead,
// and no fix may leave a leg past kLiftAccel and faster than before (a
// margin under the 100 m/s^2 of a spike frame).
constexpr double kSwingAccel = 40, kLiftAccel = 80;

Vec3 unitv(Vec3 v);  // v / |v|; +y for a null vector
// Two-bone IK: the ankle to `target`, the hip fixed, bone lengths kept (walk_legs.cpp).
void two_bone_ik(Vec3 hip, Vec3* knee, Vec3* ankle, Vec3 target, const Vec3* pole_at = nullptr, const Vec3* toe = nullptr);
// One pose P (J joints) of a leg: the ankle and toe moved by d; the ankle
// raised by dy about the toe; the toe lowered to height y about the ankle.
void leg_move(const GaitJoints& gj, int side, Vec3* P, Vec3 d);
void heel_up(const GaitJoints& gj, int side, Vec3* P, double dy);
void lower_toe(const GaitJoints& gj, int side, Vec3* P, double y);
// Over frames x J positions: toes lifted out of the floor (true if any moved).
bool feet_above_floor(const GaitJoints& gj, Vec3* positions, int frames, int J);
// The largest acceleration (m/s^2) of `joints` in frames [a, b].
double peak_accel(const Vec3* positions, int J, double fps, int a, int b, std::initializer_list<int> joints);
// Joint j's velocity (m/s) at frame f of T (central difference).
Vec3 joint_velocity(const Vec3* positions, int J, int j, int T, int f, double fps);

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

// Moves frames [a, b) of one leg by move(f, scale) at scale 1, 3/4, 1/2 and
// 1/4 in turn (`saved` puts the frames back between tries), keeping the
// first that leaves its knee, ankle and toe no faster than kLiftAccel or
// than before; none fits: the frames as they were. True if one was kept.
template <class Move>
bool guarded_move(const GaitJoints& gj, int side, const Vec3* positions, int T, int J, double fps, LegFrames& saved, int a, int b, Move move) {
  const int lo = std::max(a - 2, 0), hi = std::min(b + 1, T - 1), knee = gj.knee[side], ankle = gj.ankle[side], toe = gj.toe[side];
  const double before = peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe});
  saved.save(a, b);
  for (double scale = 1; scale > 0.1; scale -= 0.25) {
    for (int f = a; f < b; ++f) move(f, scale);
    if (peak_accel(positions, J, fps, lo, hi, {knee, ankle, toe}) <= std::max(kLiftAccel, before)) return true;
    saved.restore();
  }
  return false;
}

// v averaged over a triangle of +-fps / 15 frames.
std::vector<double> triangle_smooth(const std::vector<double>& v, double fps);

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

// The per-leg fixes the cleanup runs at the generated rate and the export
// again on its frames (walk_legs.cpp says what each measured):
double swing_raise(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, const Vec3* positions, int T, int J, double fps, double target);
bool swing_clearance(const GaitJoints& gj, int side, const std::vector<uint8_t>& contact, Vec3* positions, int T, int J, double fps, double clear,
                     double raise);
bool heels_above_floor(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps, double floor);
void steep_toes(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps);
bool flat_tiptoes(const GaitJoints& gj, int side, Vec3* positions, int T, int J, double fps);

// One side's ("Left", "Right") arm chain: upper arm, forearm, hand (-1 where absent).
struct ArmJoints {
  int arm, fore, hand;
  bool ok() const { return arm >= 0 && fore >= 0 && hand >= 0; }
};
inline ArmJoints arm_joints(const Skeleton& s, const std::string& side) { return {s.find(side + "Arm"), s.find(side + "ForeArm"), s.find(side + "Hand")}; }

}  // namespace mg
