// walk.h: a path and a style vector in, a walking skeleton out.
//
//   mg::Walker walker;
//   mg::Status st = walker.init(model);                       // plans the generator's buffers
//   mg::CurveSamples c;  mg::curve_resample(xz, n, opts, &c);  // the drawn path
//   mg::Walk walk;
//   st = walker.generate(c, w, mg::WalkOptions(), &walk);      // w: see style.h
//   mg::Bvh b;  mg::walk_to_bvh(walk, model.skeleton, 30, &b);  std::string bvh = mg::bvh_write(b);
//
// Steps: path features -> generator (in overlapping windows when the path is
// longer than one window, blended linearly) -> the take's lean and arm swing
// (TakeVariation) -> path-frame poses back to the world -> rotations solved
// on the model's rigid skeleton (exact bone lengths) -> foot-contact cleanup (planted feet locked with two-bone IK,
// blended in and out) -> final positions and rotations.
#pragma once

#include <string>
#include <vector>

#include "bvh.h"
#include "curve.h"
#include "gait.h"
#include "generator.h"
#include "model_file.h"
#include "skeleton.h"
#include "status.h"

namespace mg {

// How one take differs from another of its style in what the network
// hardly varies over seeds: the trunk's forward lean (degrees, added about
// the hips) and the arm swing (its fore-aft swing about its running mean
// angle, scaled). style_take draws them from the model's take spreads;
// generate refuses a lean beyond +-45 degrees or a gain outside 0-10.
struct TakeVariation {
  double lean = 0;        // degrees forward (negative: back)
  double swing_gain = 1;  // arm swing times this
  double hands_accel = 0;  // m/s^2: a wider swing's hands no faster than this or the take-free walk's (0: unbounded)
};

struct WalkOptions {
  bool foot_cleanup = true;
  double contact_height = 0.05;  // m: a toe lower than this ...
  double contact_speed = 1.0;    // m/s: ... and not swinging (slower than this) is planted
  int blend_frames = 3;          // lock blends in and out over this many frames
  // m: a locked toe keeps its own motion about the anchor, softly bounded to
  // this (0: still). 5 mm made planted toes move faster than real ones (the
  // line at natural speed: contact toe speed 1.4x the real style's, geometric
  // mean over styles; 3 mm: 1.04x, 2 mm: 0.88x); mg eval, contact speed
  // within 15 cm/s 445 -> 447 of 448 walks at 3 mm, toe float 442 -> 443.
  double lock_residual = 0.003;
  // Models with a phase input (ModelConfig::phase): the gait phase advances
  // at this plan's cadence over the path's speed (style_gait gives a mix's).
  GaitPlan gait;
  TakeVariation take;
  // A w per path frame ([frames][style_dim], style_track): the take drifts
  // along the walk. Empty: generate's w throughout.
  std::vector<float> w_track;
  // Layer mixing (style.h, StyleSpec): AdaIN layer i (in
  // Generator::adain_layers() order) takes fine_w, or fine_track per frame
  // when it is set (as w_track), where fine_layers[i] is 1, in place of
  // generate's w and w_track. Empty: one style throughout.
  std::vector<uint8_t> fine_layers;
  std::vector<float> fine_w, fine_track;
};

// m: the least height the cleanup keeps a swinging toe at (walk_legs.cpp, swing_clearance).
constexpr double kSwingClearance = 0.01;

struct Walk {
  int frames = 0;
  int joints = 0;
  double fps = 15;
  std::vector<Vec3> raw;        // frames x J: the network's positions in the world (the take's lean and arm swing applied)
  std::vector<Vec3> positions;  // frames x J: rigid skeleton, after cleanup
  std::vector<Quat> globals;    // frames x J: world rotations of the rigid skeleton
  std::vector<Vec3> path;       // frames: the path point of each frame
  std::vector<uint8_t> contact; // frames x 2: left, right foot planted
  std::vector<double> phase;    // frames: the gait phase (cycles) the network was driven with (empty: no phase input)
  bool cleaned = false;         // the foot cleanup ran (walk_resample then keeps fast swings off the floor too)
  double swing_clear = kSwingClearance;  // m: with cleaned, how high the cleanup kept fast swinging toes
  double swing_height = 0;      // m: with cleaned, the swing height the export raises swings to (gait_swing_height at the walk's speed; 0: none)
  double ankle_floor = 0;       // m: with cleaned, the least ankle height the cleanup kept under slow toes (GaitStyle::ankle_floor; 0: none)
  double swing_held = 0;        // a take's wider arm swing held to TakeVariation::hands_accel: the hands' range as walked over the take-free walk's (0: not held)
  double knee_gain = 1;         // with cleaned: how much further than the network's the swinging knees bend (gait_knee_gain at the walk's median speed; 1: not)
  std::vector<Vec3> rest;       // J: rest offsets (the model's mean pose)
  const Vec3& at(int f, int j) const { return positions[static_cast<size_t>(f) * joints + j]; }
};

// Frames the path is extended by at each end before the network (the walk's
// first and last frames are then not window edges), and the frames of one
// generator pass for a path of `path_frames` frames that fits one window.
constexpr int kWalkLead = 16;
inline int walk_pass_frames(const ModelConfig& c, int path_frames) {
  const int m = c.time_multiple(), n = path_frames + 2 * kWalkLead;
  return n < 2 * m ? 2 * m : (n + m - 1) / m * m;
}

class Walker {
 public:
  // window: frames per generator pass (a multiple of the model's time
  // multiple); longer paths run in windows overlapping by window / 8.
  Status init(const Model& model, Backend backend = Backend::Auto, int window = 512, int threads = 0);  // threads: see Generator::init
  Status generate(const CurveSamples& curve, const float* w, const WalkOptions& opt, Walk* out);
  Generator& generator() { return gen_; }
  const Model* model() const { return model_; }

 private:
  const Model* model_ = nullptr;
  Generator gen_;
  int window_ = 0;
  std::vector<float> feat_, win_, win_fine_;
  std::vector<LayerStyle> layers_;
};

// A take's lean and arm swing on path-frame poses (frames x J, about each
// frame's path point, forward +z, up +y): joints above the hips turn about
// the hips by take.lean; each forearm and hand turn about their shoulder so
// that the hands' fore-aft range about the hips (gait's arm swing) is about
// swing_gain times as wide. Rigid turns of whole sub-chains: bone lengths
// stay. Returns, where a wider swing was held to take.hands_accel, the
// hands' range as walked over the take-free walk's (else 0). In walk_take.cpp.
double walk_take_variation(const Skeleton& s, const TakeVariation& take, double fps, int frames, Vec3* local);

// Foot cleanup alone, on a walk's positions (used by generate; public for
// tests): the body lowered onto its lower toe, planted toes locked, fast
// swings that snap re-timed. In walk_cleanup.cpp (its leg fixes: walk_legs.h).
void walk_foot_cleanup(const Skeleton& s, const WalkOptions& opt, Walk* w);

// The walk at out_fps: every joint follows a cubic B-spline close to the
// generated frames (C2: no jump in velocity or acceleration; see walk.cpp),
// solved again on the rigid skeleton, and a cleaned walk gets the export's
// fixes (swing clearance and height, flat feet, heels above the floor) at
// any rate; at the generated rate the frames are the walk's (and, without
// the cleanup, exactly them).
struct WalkFrames {
  int frames = 0;
  double fps = 15;
  std::vector<Vec3> roots;      // frames
  std::vector<Vec3> positions;  // frames x J (FK of globals: exact bone lengths)
  std::vector<Quat> globals;    // frames x J
  std::vector<uint8_t> contact; // frames x 2: the nearest generated frame's (empty when the walk has none)
  std::vector<Vec3> rest;       // J: the walk's rest offsets
};
constexpr double kMinOutputFps = 1, kMaxOutputFps = 240;  // out_fps outside is an error
Status walk_resample(const Walk& w, const Skeleton& s, double out_fps, WalkFrames* out);
// BVH of resampled frames, and of the walk at out_fps (walk_resample); centimetres.
Bvh walk_frames_to_bvh(const WalkFrames& r, const Skeleton& s);
Status walk_to_bvh(const Walk& w, const Skeleton& s, double out_fps, Bvh* out);
// JSON of resampled frames: {"fps", "frames", "joints", "parents", "positions": [x, y, z, ...] per frame, "contact"}.
std::string walk_to_json(const WalkFrames& w, const Skeleton& s);

}  // namespace mg
