// gait.h: the gait of a walk: its phase, its cadence, and the measures the
// evaluator and the tests judge walks by (real clips and generated walks alike).
//
//   mg::GaitJoints gj = mg::gait_joints(skeleton);
//   std::vector<double> phase;
//   int steps = mg::gait_phase(lead.data(), T, 0.06, &phase);   // lead: see gait_lead
//   mg::GaitMeasures g = mg::gait_measure(skeleton, positions, T, fps, 8);
//
// Phase (after Holden, Komura, Saito, "Phase-Functioned Neural Networks for
// Character Control", SIGGRAPH 2017, who mark it from foot contacts and
// interpolate linearly): in cycles, one cycle being two steps. It is an
// integer where the left foot is furthest ahead of the right along the path
// (about the left heel strike) and a half-integer where the right foot is,
// and linear in between. A model with a phase input (ModelConfig::phase)
// is driven by a phase that advances at the style's cadence, so the gait
// comes from the phase, not from wiggles of the path.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "math3.h"
#include "skeleton.h"

namespace mg {

struct GaitJoints {
  int hip[2] = {-1, -1}, knee[2] = {-1, -1}, ankle[2] = {-1, -1}, toe[2] = {-1, -1}, hand[2] = {-1, -1};
  int root = 0, neck = -1;
  bool ok = false;  // every leg joint found
};
GaitJoints gait_joints(const Skeleton& s);

// m/s: a toe slower than this is still (gait_measure's toe_still; the foot
// cleanup's and the retargeting's planted toe).
constexpr double kToeStillSpeed = 0.15;

// lead[t] = (left ankle - right ankle) . forward, metres, in the frame of the
// path (heading[t] as in path_headings).
void gait_lead(const GaitJoints& gj, const Vec3* positions, int joints, const double* heading, int frames, std::vector<double>* lead);

// Phase from the lead signal (see above). Returns the number of steps found
// (extremes of the lead at least 1 cm from zero, alternating). Before the
// first and after the last step the phase goes on at the nearest rate; with
// fewer than two steps it advances at fallback_rate cycles per frame.
// events: the frames of those extremes, when given.
int gait_phase(const double* lead, int frames, double fallback_rate, std::vector<double>* phase, std::vector<int>* events = nullptr);

// The generator's phase input, frames x 3 row-major: sin 2 pi phase,
// cos 2 pi phase, and the phase rate in cycles per frame * 10.
constexpr int kPhaseFeatures = 3;
void gait_phase_features(const double* phase, int frames, float* out);

// Cadence (steps/s) of a style at walking speed v: the style's own cadence at
// its natural speed, scaled by (v / natural speed)^exponent.
struct GaitStyle {
  double speed = 1.2;    // m/s, the style's mean real walking speed
  double cadence = 1.8;  // steps/s at that speed
  double spread = 0.05;  // standard deviation of log cadence over takes, at one speed
  // How the style's takes differ at one speed (0: not known, no variation):
  double lean_sd = 0;    // degrees of forward lean
  double swing_sd = 0;   // log arm swing
  double step_sd = 0;    // step-to-step variation of its median take (GaitMeasures::step_cv; 0: not known)
  // m: how high its swinging toes stay, the 5th percentile of the takes'
  // toe height while a toe moves faster than kScuffSpeed (0: not known).
  double swing_clear = 0;
  // m: how high its swings go, GaitMeasures::swing_height of its takes
  // pooled (0: not known).
  double swing_height = 0;
  // m: how low its ankles go, GaitMeasures::ankle_low of its takes pooled
  // (0: not known).
  double ankle_floor = 0;
  // m/s^2: how fast it moves, GaitMeasures::accel_p99 of its takes at the
  // model's rate, the largest (0: not known).
  double accel_top = 0;
  // m/s: the fastest the network saw it walk, its fastest take at the top
  // frame-rate factor of training (0: not known).
  double speed_top = 0;
  // How its knee flexion range grows with speed, range ~ speed^knee_exponent:
  // the slope of log range on log speed within styles, pooled over the
  // model's styles (a style's few takes give no slope of their own).
  double knee_exponent = 0;
  // When each foot is planted: per foot (left, right) and phase bin
  // (kStanceBins per cycle, bin 0 from phase 0), the share of the real
  // takes' frames the foot is planted in (its toe under 2 cm, slower than
  // kToeStillSpeed). Empty: not known.
  std::vector<float> stance = {};
};
constexpr int kStanceBins = 20;
// The stance bin (0 .. kStanceBins - 1) of a phase (cycles, finite).
int gait_stance_bin(double phase);
// The share of stance (as GaitStyle::stance) for `side` at `phase` (cycles); 1 where stance is empty.
double gait_planted(const std::vector<float>& stance, int side, double phase);
double gait_cadence(const GaitStyle& g, double exponent, double v);
// The style's swing height walked at v: swing_height, times (v / speed)^
// kSwingHeightExponent above its natural speed (within the Bandai-Namco
// styles, log swing height on log speed over their takes has slopes 0.1-
// 2.0, median 0.59). A slow style walked fast skimmed the floor: the wide
// model's not-confident (natural 0.46 m/s, swings 1.9 cm) at 1.8 m/s had
// its toes 1.4-2.4 cm up at 4-5 m/s for most of each swing (median contact
// toe speed 63 cm/s). Used by the export (walk_resample), not at the
// generated rate (there the higher raise gave the default model a spike
// frame). mg eval, default model: knee range 447 -> 448 of 448, the rest
// unchanged; wide: contact speed 639 -> 648 of 672, knee range 659 -> 661,
// swing height 610 -> 615, hover 354 -> 353, the rest unchanged (exponent
// 0.5: default knee unchanged).
constexpr double kSwingHeightExponent = 0.75;
double gait_swing_height(const GaitStyle& g, double v);
// How much further than the network the style's swinging knees bend walked
// at v: 1 up to speed_top, (v / speed_top)^knee_exponent above it, at most
// kMaxKneeGain. Frame-rate augmentation plays a take faster in the same
// poses, so the network learns a knee range flat in speed past the style's
// fastest take, where real knees flex more the faster one walks (Lelas et
// al., Gait & Posture 2003): the wide model's sad (takes at up to 0.60
// m/s) swung its knees 56-58 degrees at 0.6-1.8 m/s, the real range
// extrapolated to 1.8 m/s 81. Used by walk_foot_cleanup.
constexpr double kMaxKneeGain = 1.5;
double gait_knee_gain(const GaitStyle& g, double v);

// How a walk's phase is driven: a gait, the exponent, the starting phase,
// how much one step's duration differs from the next, and the longest step.
struct GaitPlan {
  GaitStyle gait;
  double exponent = 0.5;
  double phase0 = 0;      // cycles
  double step_sd = 0;     // standard deviation of log step rate, step to step
  uint32_t step_seed = 0; // its noise
  double max_step = 0;    // m per step: the cadence at speed v is at least v / max_step (0: unbounded)
};
// The plan's cadence at speed v: gait_cadence, raised where the step would
// be longer than max_step.
double gait_plan_cadence(const GaitPlan& p, double v);
// Step-to-step variation of a walk's rate: real stride times vary by a
// coefficient of variation of about 1-3 % in healthy adults and more in
// older ones (Hausdorff, "Gait variability: methods, modeling and meaning",
// J. NeuroEng. Rehab. 2:19, 2005); a walk whose every stride takes the same
// time repeats itself exactly once per stride. A style's own (its median
// take's GaitMeasures::step_cv, GaitStyle::step_sd) is used where it is
// larger, up to kMaxGaitStepSd: the Bandai-Namco takes' medians are 2-3 %
// for the young styles, 4-5 % for old, tired and chimpira, 7 % for sad
// (two takes, 2.7 and 10.8 %); musical's two, 1.6 and 18.9 %, gave a
// spike uncapped. The generated walks' step times (measured the same way)
// vary by 3-4 % at 3 %, so the young styles are not lowered. mg eval,
// default model: strides that differ like real ones 392 -> 410 of 448
// (sad's misses 18 -> 9, tired's 12 -> 9). Later (support toes held down,
// swings re-timed from 40 m/s^2), the cap 0.06 -> 0.08 -> 0.1: strides 409
// -> 412 -> 413 (sad 9 -> 6), no spike; wide model at 0.08: strides 479 ->
// 495 of 672, spike-free 664 -> 662 (its short CMU takes measure 20 %).
constexpr double kGaitStepSd = 0.03, kMaxGaitStepSd = 0.08;

// Phase of a walk along sampled path speeds (m/s per frame): it advances by
// cadence(speed) / 2 / fps cycles per frame from phase0, times
// exp(step_sd n) with n a standard normal drawn per step (from step_seed)
// and eased (smoothstep) from one step's value to the next.
void gait_plan_phase(const GaitStyle& g, double exponent, const double* speed, int frames, double fps, double phase0,
                     std::vector<double>* phase, double step_sd = 0, uint32_t step_seed = 0);
// The same for a plan: its phase0, step variation and step bound.
void gait_plan_phase(const GaitPlan& p, const double* speed, int frames, double fps, std::vector<double>* phase);

// What a user sees, from world positions (frames x J, metres, y up, floor at
// y = 0). Heading comes from the root's ground path smoothed over 0.4 s, so
// real clips and generated walks are measured the same way.
constexpr double kRepeatMinSeconds = 0.25, kRepeatMaxSeconds = 2.7;
// A swinging toe on the floor: the Bandai-Namco takes' toes are lower than
// this in 0.4 % of the frames they move faster than this (m, m/s).
constexpr double kScuffHeight = 0.0025, kScuffSpeed = 1.0;
// m/s: a toe in mid-swing (GaitMeasures::swing_height).
constexpr double kSwingFast = 2.0;
// A foot raised in place: a toe this high (m) moving slower than this
// horizontally (m/s). The Bandai-Namco takes: 0-2.2 % of toe frames per
// style (pooled over takes), the lift in place the cleanup had made 0.4-8 %.
constexpr double kHoverLow = 0.02, kHoverHigh = 0.06, kHoverSpeed = 0.2;
// A foot on tiptoe: the toe lower than this (m) with the foot (ankle to
// toe) pointing more than kMaxFootPitch degrees down. The Bandai-Namco
// takes' feet leave the floor at 43-60 degrees (median per style; p99
// 50-72); steeper than 72 in 0-2.4 % of toe frames (the median take per
// style; the largest take 4.7 %, most styles 0).
constexpr double kTiptoeHeight = 0.01, kMaxFootPitch = 72;
// m: a toe higher than this is off the floor (GaitMeasures::flight).
constexpr double kFlightHeight = 0.03;
// Degrees the foot (ankle to toe) points below the horizontal (negative: up).
double foot_pitch(Vec3 ankle, Vec3 toe);
struct GaitMeasures {
  double speed = 0;          // m/s, the root's mean ground displacement over 1 s windows
  double cadence = 0;        // steps/s (0: no steps found)
  int steps = 0;
  // Step-to-step variation: standard deviation over mean of the step times
  // (the lead's extremes refined to a fraction of a frame by a parabola; at
  // 15 fps whole frames alone add 4-5 %); NAN with fewer than 5 step times.
  double step_cv = NAN;
  double knee_range = 0;     // degrees: p95 - p5 of the knee flexion, mean of both knees
  double toe_still = 0;      // share of frames a toe moves slower than 15 cm/s, mean of both toes
  double contact_speed = 0;  // cm/s: the larger over both feet of the median horizontal toe speed while the toe is within 3 cm of the floor (height only)
  double contact_share = 0;  // share of frames a toe is within 3 cm of the floor
  double penetration = 0;    // cm: mean depth of the lowest toe below the floor
  double float_height = 0;   // cm: median height of the lower toe above the floor
  double flight = 0;         // %: frames with both toes higher than kFlightHeight (no foot down; a walk has one down)
  double swing_height = 0;   // cm: the lower quartile of the toes' height while they move faster than kSwingFast (how high swings go; NaN: none)
  double ankle_low = 0;      // cm: the 1st percentile of the ankles' height (a heel through the floor is low)
  double scuff = 0;          // %: of the frames a toe moves faster than kScuffSpeed (horizontally), those it is lower than kScuffHeight (a swing dragging on the floor)
  double tiptoe = 0;         // %: of the toe frames, those a toe is under kTiptoeHeight with its foot pitched past kMaxFootPitch
  double hover = 0;          // %: of the toe frames (both toes), those a toe is kHoverLow-kHoverHigh up moving slower than kHoverSpeed horizontally
  int spike_frames = 0;      // frames with a joint accelerating faster than 100 m/s^2
  double accel_p99 = 0;      // m/s^2 over all joints and frames
  double repetition = 0;     // cm: median over frames of the largest joint move (root-relative) between t and t + lag
  // The same at the lag (kRepeatMinSeconds to kRepeatMaxSeconds: up to about
  // two strides) where it is smallest, and that lag: how closely the walk
  // repeats itself at all (a walk whose strides are copies: near 0). NaN
  // when the walk is shorter than the smallest lag.
  double closest_repetition = 0, closest_lag = 0;  // cm, s
  double arm_swing = 0;      // cm: p95 - p5 of the hands' fore-aft offset from the root, mean of both
  double lean = 0;           // degrees: mean forward lean of root -> neck
};
GaitMeasures gait_measure(const Skeleton& s, const Vec3* positions, int frames, double fps, int repeat_lag);
// The q-quantile of v (the nearest rank; 0 for none).
double percentile(std::vector<double> v, double q);
// Appends to heights each frame's ankle height (m, both ankles).
void gait_ankle_heights(const Skeleton& s, const Vec3* positions, int frames, std::vector<double>* heights);
// Appends to heights each frame's toe height (m, both toes) where that toe
// moves faster than min_speed horizontally (GaitStyle::swing_clear).
void gait_swing_heights(const Skeleton& s, const Vec3* positions, int frames, double fps, std::vector<double>* heights, double min_speed = kScuffSpeed);

}  // namespace mg
