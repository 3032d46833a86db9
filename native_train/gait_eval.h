// gait_eval.h: walks on the paths people draw, measured as a user meets them
// (the exported 30 fps motion, height-only foot contact), beside real clips
// measured the same way. Used by `mg eval` and the shipped-model tests.
//
//   for (const mg::DrawnPath& p : mg::drawn_paths()) ...
//   mg::DrawnWalk dw;
//   mg::drawn_walk(model, walker, path, mg::StyleSpec{mix}, /*speed=*/0, /*seed=*/1, &dw);   // speed 0: the mix's natural speed
//   dw.g30.cadence, dw.g30.contact_speed, dw.g15.repetition ...
#pragma once

#include <string>
#include <vector>

#include "gait.h"
#include "model_file.h"
#include "status.h"
#include "style.h"
#include "walk.h"

namespace mg {

struct DrawnPath {
  std::string name;
  std::vector<double> xz;  // control points, metres
};
// A straight line (12 m), a circle (r 2.5 m, one lap), an S-curve and a
// polyline with 90-degree corners: the shapes people draw.
std::vector<DrawnPath> drawn_paths();

struct DrawnWalk {
  double speed = 0;             // m/s along the path
  bool natural = false;         // speed was the mix's natural speed
  GaitMeasures g15;             // at the generated rate, repetition at the time multiple
  GaitMeasures g30;             // the 30 fps export (spikes and acceleration at 30 fps)
  double trajectory_error = 0;  // m: mean distance of the root to the path
  Walk walk;                    // as generated (cleanup on)
};
// speed 0: the mix's natural speed (1.3 m/s for a model without one).
Status drawn_walk(const Model& m, Walker& walker, const DrawnPath& p, const StyleSpec& style, double speed, uint32_t seed,
                  DrawnWalk* out);

// Mean over frames of the root's ground distance to the nearest path sample
// within +-1 s (frames x J positions, path per frame).
double trajectory_error(const Vec3* positions, int joints, const Vec3* path, int frames, double fps);

// The median (of an even count, the mean of the middle two: of two takes,
// not the larger); NAN for none.
double median(std::vector<double> v);

// Per-style points (x, y), e.g. (log speed, a gait feature) of each take.
using StyleGroups = std::vector<std::vector<std::pair<double, double>>>;
// The least-squares slope of y over x pooled within groups (each group
// about its own means), clamped to [lo, hi]; `fallback` when x hardly varies.
double within_style_slope(const StyleGroups& groups, double lo, double hi, double fallback);
// Each group's standard deviation of y about its own line of that slope
// (y at one x: how takes differ at one speed); NAN for fewer than two points.
std::vector<double> within_style_sd(const StyleGroups& groups, double slope);

}  // namespace mg
