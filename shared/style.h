// style.h: from what a user types (or a URL holds) to the style vector w.
//
//   std::vector<float> mix;                                   // one weight per model style
//   mg::style_parse(model, "old - normal + proud", &mix);     // or "happy:0.8,sad:0.2", "0.5*happy + 0.5*sad"
//   std::vector<float> w(model.config.style_dim);
//   mg::style_w(gen, model, mix, /*seed=*/7, /*strength=*/1.0f, w.data());
//
// w = wbar + strength * (sum_i a_i w_i - wbar), where w_i = mapping(style i,
// z(seed)) is that style's vector for the seed's noise (seed 0: the style's
// mean w over many z, stored in the model), and wbar is the mean over styles.
// Mixing and arithmetic happen in w-space, as in the paper.
//
// The URL state codec keeps the page's whole state in its hash, as key=value
// pairs (the same keys the CLI takes):
//   v=1&m=default&p=<path>&s=happy:0.8,sad:0.2&sp=1.3&seed=7&k=1   (no sp: the mix's natural speed)
// p is the control points in centimetres, delta-coded as zigzag varints and
// base64url'd. Decoding checks every field and fails with a sentence.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "generator.h"
#include "model_file.h"
#include "status.h"
#include "walk.h"

namespace mg {

Status style_parse(const Model& m, const std::string& spec, std::vector<float>* weights);

// Layer mixing: "coarse=old;fine=happy" walks with old's style in the coarse
// layers (the deep levels, long time steps) and happy's in the fine ones;
// each side is a mix as style_parse reads it; ";split=N" puts the boundary
// at level N (fine: levels 0 .. N-1; default kStyleSplit, at most the
// model's levels). Text without '=' is one mix for every layer.
constexpr int kStyleSplit = 2;
struct StyleSpec {
  StyleSpec() = default;
  explicit StyleSpec(std::vector<float> mix) : coarse(std::move(mix)) {}  // one mix for every layer
  std::vector<float> coarse;  // weights per style: every layer's, or the coarse layers' when fine is set
  std::vector<float> fine;    // empty: no layer mix
  int split = 0;              // fine layers: levels below split (0 when fine is empty)
  bool layered() const { return !fine.empty(); }
};
Status style_spec_parse(const Model& m, const std::string& text, StyleSpec* out);
// Canonical text: style_format's for one mix, else "coarse=...;fine=...;split=N".
std::string style_spec_format(const Model& m, const StyleSpec& s);
// Canonical text of a mix: "happy:0.8,sad:0.2" (zero weights left out).
std::string style_format(const Model& m, const std::vector<float>& weights);
// Deterministic standard-normal noise for a seed (identical natively and in wasm).
void style_noise(uint32_t seed, int n, float* z);
// The style vector of a mix: each style's w for the seed's noise z (seed 0:
// the style's mean w), mixed by weight, then strengthened away from the mean
// over styles. `variation` scales how far a seed's w lies from its style's
// mean w (psi in StyleGAN's truncation, Karras et al. 2019, taken above 1):
// the trained mapping varies w over z less than real takes vary (seeds gave
// 2-10x less spread of lean and arm swing than takes at 1). 2 brings the
// styles with many takes near take-like spread; 3 went further but cost
// style accuracy and knee range (measured with mg eval; README, Evaluation).
constexpr float kTakeVariation = 2.0f;
void style_w(const Generator& g, const Model& m, const std::vector<float>& weights, uint32_t seed, float strength, float* w,
             float variation = kTakeVariation);
// A take that wanders, as real ones do from stride to stride: w along a
// walk of `frames` frames ([frames][style_dim], for WalkOptions::w_track).
// Keys every kStyleDriftSeconds hold w(seed) + (w(z + drift n_k) -
// w(z - drift n_k)) / 2, z = z(seed), n_k the seed's own noise for key k
// (antithetic: the walk keeps its take's w on average, so seeds differ as
// much as without drift), joined by a uniform cubic B-spline (C2: no kink in
// the poses). With one w per walk every stride was a near copy of the one
// two before: mg eval's closest self-repetition reached 0.7 x the real
// style's in 282 of 448 drawn walks, with drift 0.7 in 365 (knee range and
// style accuracy no lower; 1.0 cost spikes and test-path accuracy).
// A model may carry its own (Model::style_drift, which style_walk uses).
// Once flicking arms were eased (walk_cleanup.cpp, ease_arms): the default model at
// 0.85, strides copies in 23 of 448 walks (0.7: 35; 1.0: 14, with 2
// walks with a spike, active's seed 5); the wide model, whose mapping
// varies w less, at 1.0: 96 of 672 (0.7: 173; 1.3, before the easing: 68,
// with 7 more walks with a spike).
// Seed 0 (the mean take) or drift 0: style_w throughout.
constexpr double kStyleDriftSeconds = 1.0;
constexpr float kStyleDrift = 0.7f;
void style_track(const Generator& g, const Model& m, const std::vector<float>& weights, uint32_t seed, float strength, int frames,
                 std::vector<float>* out, float drift = kStyleDrift, float variation = kTakeVariation);

// A plan's longest step (GaitPlan::max_step): kMaxStepMargin times the
// longest mean step (speed / cadence) of the model's styles (the default
// model's: angry, 0.75 m). The cadence model alone, extrapolated to a slow
// style walked fast, asked for steps no take makes (sad at 1.8 m/s: 1.0 m);
// the network slid the stance foot (0.3-0.9 m/s) and held both toes up
// (median lower toe 0.94 cm, real sad takes 0.01). mg eval, default model,
// no bound -> margin 1.1: toe float bar 426 -> 431 of 448, toes still 443
// -> 445, contact speed 447 -> 448, spike-free 447 -> 445, strides 364 ->
// 362 (margin 1.0: float 436 but spike-free 444, cadence and knee 446).
constexpr double kMaxStepMargin = 1.1;
double style_max_step(const std::vector<GaitStyle>& gait);

// The gait a mix walks with (models that store one: Model::gait): its natural
// speed and cadence are weighted geometric means of its styles', mixed and
// strengthened as w is (missing weight goes to the mean over styles), then
// clamped to 0.3-2.2 m/s and 0.8-3 steps/s. A seed also picks how this take
// differs: its cadence times exp(spread * n), its starting phase and its
// step-to-step variation (style_step_sd; seed 0: the mean take, phase 0,
// every step alike); max_step as above, whatever the seed. Returns false,
// leaving out as it is, when the model stores no gait.
bool style_gait(const Model& m, const std::vector<float>& weights, uint32_t seed, float strength, GaitPlan* out);
// A mix's step-to-step variation: its styles' step_sd held to
// [kGaitStepSd, kMaxGaitStepSd] (gait.h), weighted, missing weight to the
// mean over styles.
double style_step_sd(const Model& m, const std::vector<float>& weights);
// A spec's gait: its coarse mix's, so a layer mix keeps the coarse style's
// cadence and natural speed (the gait plan drives the phase input, which no
// layer group owns; what each group moves: docs/results/README.md, Layer mixing).
bool style_gait(const Model& m, const StyleSpec& s, uint32_t seed, float strength, GaitPlan* out);
// How a seed's take of a mix differs (WalkOptions::take): lean =
// kTakeSpread lean_sd n1 degrees and arm swing gain exp(kSwingSpread
// swing_sd n2), n1, n2 the seed's even_noise (noise.h) clamped to
// +-kTakeClamp, the spreads the weighted means of the styles' (GaitStyle:
// the real takes' spreads at one speed; missing weight goes to the mean
// over styles), the gain kept to [kMinSwingGain, kMaxSwingGain]. The
// network alone varied lean and arm swing over seeds 2-10x less than takes
// differ. mg eval, default model (with every style's steps varying by 3 %),
// styles whose seeds spread at least half as much as their takes in
// cadence, lean and arm swing: 4 of 16 without;
// kTakeSpread 0.7 / 0.85 / 1: 10 / 12 / 12, drawn-path style accuracy
// 90.9 / 89.1 / 86.6 % (96.9 without: a classifier trained on one or two
// takes per style reads lean and arm swing as style); kTakeSpread 1 with
// the gain in 0.1-2 and n to +-2: 12 and 85.3 %. Later (cadence spread
// over every take, the seeds' spread over 16 seeds), n to +-2 instead of
// +-1.5: all three 13 -> 14 of 16 (angry's arm swing), accuracy unchanged
// (87.2 %), wide unchanged. n1, n2 from even_noise instead of independent
// draws (any 5 seeds in a row: their sd 0.85 or more of the clamped
// normal's, against as low as 0.12): mg eval, default model, sad's arm
// swing sd over 16 seeds 2.97 -> 4.76 cm (takes 8.84): all three 14 -> 15 of
// 16; wide 14 -> 15 of 19; issue bars and accuracy unchanged. Once the arm
// turn made the gain it is given (walk_take_variation), the arm swing's own
// spread, 0.85 -> 1 (the takes' whole spread): seeds' arm swing spread like
// takes' in 16 -> 16 of 16 and 17 -> 19 of 19 (wide clumsy 8.86 -> 9.93 cm
// against 9.32, musical 20.30 -> 21.15 against 20.33), accuracy 95.0 ->
// 93.8 % and 66.2 -> 65.0 %, issue bars unchanged. Its hands_accel is the
// model's fastest real take (GaitStyle::accel_top). Seed 0, or a model
// without take spreads: no variation.
constexpr double kMinSwingGain = 0.3, kMaxSwingGain = 1.5, kTakeClamp = 2.0, kTakeSpread = 0.85, kSwingSpread = 1.0;
TakeVariation style_take(const Model& m, const std::vector<float>& weights, uint32_t seed);
// The style of a walk of `frames` frames: w and wo->w_track (style_w and
// style_track of the coarse mix), wo->take (style_take of the coarse mix),
// and for a layer mix wo's fine_* from the fine mix with the same seed.
void style_walk(const Generator& g, const Model& m, const StyleSpec& s, uint32_t seed, float strength, int frames, std::vector<float>* w,
                WalkOptions* wo);
// The speed a walk goes at: `requested` when positive, else the plan's
// natural speed when style_gait knew one (`known`), else 1.3 m/s.
inline double style_walk_speed(double requested, bool known, const GaitPlan& plan) {
  return requested > 0 ? requested : known ? plan.gait.speed : 1.3;
}

constexpr int kUrlStateVersion = 1;
struct UrlState {
  std::string model = "default";
  std::vector<double> path_xz;  // metres, x z x z ...
  std::string style = "normal";
  double speed = 0;  // m/s; 0: the mix's natural speed (no 'sp' in the link)
  uint32_t seed = 1;
  double strength = 1.0;
  // Decoding: the keys the link has that this codec does not read (newer
  // pages may add some, so they are not an error), the first kUrlMaxIgnored,
  // each cut to 24 characters, anything but letters, digits, '-', '_' and
  // '.' shown as '?'. Not encoded.
  std::vector<std::string> ignored;
};
constexpr size_t kUrlMaxIgnored = 8;
std::string url_state_encode(const UrlState& s);
Status url_state_decode(const std::string& text, UrlState* out);  // accepts a leading '#' or '?'

}  // namespace mg
