// curve.h: a drawn path on the ground plane -> the generator's input.
//
//   std::vector<double> xz = {0,0, 3,0, 3,3};        // control points, metres
//   mg::CurveSamples c;
//   mg::Status st = mg::curve_resample(xz.data(), xz.size() / 2, mg::CurveOptions(), &c);
//   // c.position[t], c.velocity[t]: t = 0 .. c.num_frames()-1, y = 0
//
// The control points become a centripetal Catmull-Rom spline (a C1 cubic that
// passes through every point and never forms cusps or self-loops inside a
// segment; Yuksel, Schaefer, Keyser 2011), which is then resampled by arc
// length so that consecutive frames are speed / fps metres apart.
//
// Edge cases, by design:
// - consecutive duplicates (closer than 1 mm) are merged;
// - a path whose last point is its first is a closed loop, smooth at the join;
// - fewer than two distinct points (one point, a zero-length path) is an
//   error: there is nothing to follow; a caller that wants standing still
//   asks for it explicitly;
// - a path shorter than one step gives two frames (start and end);
// - cost is O(points + frames); more than max_points points, a path longer
//   than max_frames frames, or non-finite / absurd coordinates are errors.
#pragma once

#include <cstddef>
#include <vector>

#include "math3.h"
#include "status.h"

namespace mg {

struct CurveOptions {
  double speed = 1.3;          // metres per second along the path
  double fps = 15;             // frames per second of the output
  int max_frames = 15 * 600;   // 10 minutes at 15 fps
  size_t max_points = 1000000;
  double max_coordinate = 1e5; // metres
};

struct CurveSamples {
  std::vector<Vec3> position;  // on the spline, every speed/fps metres
  std::vector<Vec3> velocity;  // position[t+1] - position[t]; the last repeats the one before
  double length = 0;           // arc length of the spline in metres
  int num_frames() const { return static_cast<int>(position.size()); }
};

Status curve_resample(const double* xz, size_t num_points, const CurveOptions& opt, CurveSamples* out);

// Evaluates the spline densely (for drawing it). Same validation as above.
Status curve_polyline(const double* xz, size_t num_points, const CurveOptions& opt, std::vector<Vec3>* out);

}  // namespace mg
