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

namespace mg {

// ---- The path frame: how motion is expressed relative to a path ----------
//
// The generator never sees world coordinates. At every frame the path has a
// point p_t and a heading theta_t (the direction of its tangent; 0 faces +Z,
// positive turns towards +X). Joint positions are given in that frame
// (x: to the path's left, z: along it, y: up), and the network's input is the
// path's own motion in that frame: speed, yaw rate and acceleration. A walk is
// thus the same input wherever and whichever way it goes, so the model needs
// no yaw augmentation and cannot drift off a rotated path.

// Headings from the central-difference tangent; where the path stands still
// (steps under 0.1 mm) the heading is carried over from the neighbours.
void path_headings(const Vec3* p, int frames, std::vector<double>* heading);

// Network input, frames x kPathFeatures, row-major:
//   speed along the path (m/frame) * 10, yaw rate (rad/frame) * 10,
//   speed change (m/frame^2) * 100. The last frame repeats the one before.
constexpr int kPathFeatures = 3;
void path_features(const Vec3* p, const double* heading, int frames, float* out);

// Gaussian smoothing of a ground trajectory (sigma in frames), the path
// point-reflected beyond its ends (a steady walk keeps its speed to the
// end); turns a captured root path into the path a user would draw.
// twice: Tukey's twicing, S(p) + S(p - S(p)): the per-step sway goes as
// before, but a turn keeps its radius (a plain Gaussian of 0.6 s moves a
// walk round a 3 m circle about 10 cm inwards; twicing, about 0.3 cm).
void path_smooth(const Vec3* p, int frames, double sigma, std::vector<Vec3>* out, bool twice = false);

// World <-> path frame for one point.
inline Vec3 path_to_local(Vec3 world, Vec3 origin, double heading) {
  double c = std::cos(heading), s = std::sin(heading);
  Vec3 d = world - origin;
  return {d.x * c - d.z * s, world.y, d.x * s + d.z * c};
}
inline Vec3 path_to_world(Vec3 local, Vec3 origin, double heading) {
  double c = std::cos(heading), s = std::sin(heading);
  return {origin.x + local.x * c + local.z * s, local.y, origin.z - local.x * s + local.z * c};
}

}  // namespace mg
