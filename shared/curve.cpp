#include "curve.h"

#include <algorithm>
#include <cmath>

namespace mg {
namespace {

struct P2 {
  double x, z;
};
P2 operator+(P2 a, P2 b) { return {a.x + b.x, a.z + b.z}; }
P2 operator-(P2 a, P2 b) { return {a.x - b.x, a.z - b.z}; }
P2 operator*(P2 a, double s) { return {a.x * s, a.z * s}; }
double dist(P2 a, P2 b) { return std::hypot(a.x - b.x, a.z - b.z); }

Status clean_points(const double* xz, size_t n, const CurveOptions& opt, std::vector<P2>* pts) {
  if (n > opt.max_points) return errorf("the path has %zu points; at most %zu are allowed", n, opt.max_points);
  if (n > 0 && xz == nullptr) return Status::error("the path's point array is missing");
  pts->clear();
  pts->reserve(n);
  for (size_t i = 0; i < n; ++i) {
    P2 p{xz[2 * i], xz[2 * i + 1]};
    if (!std::isfinite(p.x) || !std::isfinite(p.z)) return errorf("path point %zu is not a finite number", i);
    if (std::fabs(p.x) > opt.max_coordinate || std::fabs(p.z) > opt.max_coordinate)
      return errorf("path point %zu (%g, %g) is more than %g m from the origin", i, p.x, p.z, opt.max_coordinate);
    if (pts->empty() || dist(pts->back(), p) >= 1e-3) pts->push_back(p);
  }
  if (pts->size() < 2) return Status::error("the path needs at least two distinct points (1 mm apart); there is nothing to follow");
  return Status();
}

// Centripetal Catmull-Rom (alpha = 0.5) between p1 and p2, Barry-Goldman form.
P2 catmull_rom(P2 p0, P2 p1, P2 p2, P2 p3, double u) {
  auto knot = [](P2 a, P2 b) { return std::max(std::sqrt(dist(a, b)), 1e-6); };
  double t0 = 0, t1 = t0 + knot(p0, p1), t2 = t1 + knot(p1, p2), t3 = t2 + knot(p2, p3);
  double t = t1 + (t2 - t1) * u;
  P2 a1 = p0 * ((t1 - t) / (t1 - t0)) + p1 * ((t - t0) / (t1 - t0));
  P2 a2 = p1 * ((t2 - t) / (t2 - t1)) + p2 * ((t - t1) / (t2 - t1));
  P2 a3 = p2 * ((t3 - t) / (t3 - t2)) + p3 * ((t - t2) / (t3 - t2));
  P2 b1 = a1 * ((t2 - t) / (t2 - t0)) + a2 * ((t - t0) / (t2 - t0));
  P2 b2 = a2 * ((t3 - t) / (t3 - t1)) + a3 * ((t - t1) / (t3 - t1));
  return b1 * ((t2 - t) / (t2 - t1)) + b2 * ((t - t1) / (t2 - t1));
}

// Dense polyline along the spline: each segment is cut into pieces of about
// 2 cm (at most 64, at least 1), so the cost is bounded by length and count.
void dense_polyline(const std::vector<P2>& p, std::vector<P2>* out) {
  const size_t n = p.size();
  // A path that ends where it starts is a loop: its end segments take their
  // tangents from the other end, so the join is as smooth as the rest.
  const bool closed = n >= 4 && dist(p[0], p[n - 1]) < 1e-3 + 1e-9;
  out->clear();
  out->push_back(p[0]);
  for (size_t i = 0; i + 1 < n; ++i) {
    // Open paths get phantom end points by reflection.
    P2 p0 = i > 0 ? p[i - 1] : closed ? p[n - 2] : p[0] * 2.0 - p[1];
    P2 p3 = i + 2 < n ? p[i + 2] : closed ? p[1] : p[n - 1] * 2.0 - p[n - 2];
    double len = dist(p[i], p[i + 1]);
    int pieces = static_cast<int>(std::clamp(std::ceil(len / 0.02), 1.0, 64.0));
    for (int k = 1; k <= pieces; ++k) out->push_back(k == pieces ? p[i + 1] : catmull_rom(p0, p[i], p[i + 1], p3, double(k) / pieces));
  }
}

}  // namespace

Status curve_polyline(const double* xz, size_t n, const CurveOptions& opt, std::vector<Vec3>* out) {
  std::vector<P2> pts, dense;
  MG_TRY(clean_points(xz, n, opt, &pts));
  dense_polyline(pts, &dense);
  out->clear();
  out->reserve(dense.size());
  for (P2 q : dense) out->push_back({q.x, 0, q.z});
  return Status();
}

Status curve_resample(const double* xz, size_t n, const CurveOptions& opt, CurveSamples* out) {
  if (!(opt.speed > 0) || opt.speed > 20 || !std::isfinite(opt.speed)) return errorf("speed %g m/s is outside (0, 20]", opt.speed);
  if (!(opt.fps > 0) || opt.fps > 1000 || !std::isfinite(opt.fps)) return errorf("frame rate %g is outside (0, 1000]", opt.fps);
  std::vector<P2> pts;
  MG_TRY(clean_points(xz, n, opt, &pts));
  const double step = opt.speed / opt.fps;
  // The spline is never shorter than its control polygon; reject long paths
  // before building anything proportional to their length.
  double poly = 0;
  for (size_t i = 0; i + 1 < pts.size(); ++i) poly += dist(pts[i], pts[i + 1]);
  if (poly / step + 1 > opt.max_frames)
    return errorf("the path is %.1f m long: at %.2f m/s and %g fps that is more than the limit of %d frames", poly, opt.speed,
                  opt.fps, opt.max_frames);
  std::vector<P2> dense;
  dense_polyline(pts, &dense);
  std::vector<double> cum(dense.size(), 0.0);
  for (size_t i = 1; i < dense.size(); ++i) cum[i] = cum[i - 1] + dist(dense[i - 1], dense[i]);
  const double total = cum.back();
  long long frames = static_cast<long long>(std::floor(total / step)) + 1;
  if (frames < 2) frames = 2;
  if (frames > opt.max_frames)
    return errorf("the path is %.1f m long: at %.2f m/s and %g fps that is more than the limit of %d frames", total, opt.speed,
                  opt.fps, opt.max_frames);
  CurveSamples c;
  c.length = total;
  c.position.resize(static_cast<size_t>(frames));
  size_t seg = 0;
  for (long long f = 0; f < frames; ++f) {
    double s = (frames == 2 && total < step) ? (f ? total : 0) : std::min(f * step, total);
    while (seg + 2 < dense.size() && cum[seg + 1] < s) ++seg;
    double d = cum[seg + 1] - cum[seg];
    double t = d > 0 ? std::clamp((s - cum[seg]) / d, 0.0, 1.0) : 0.0;
    P2 q = dense[seg] + (dense[seg + 1] - dense[seg]) * t;
    c.position[static_cast<size_t>(f)] = {q.x, 0, q.z};
  }
  c.velocity.resize(c.position.size());
  for (size_t t = 0; t + 1 < c.position.size(); ++t) c.velocity[t] = c.position[t + 1] - c.position[t];
  c.velocity.back() = c.velocity[c.velocity.size() - 2];
  *out = std::move(c);
  return Status();
}

}  // namespace mg

namespace mg {

void path_headings(const Vec3* p, int n, std::vector<double>* heading) {
  heading->assign(static_cast<size_t>(std::max(n, 0)), 0.0);
  if (n < 2) return;
  std::vector<bool> known(n, false);
  for (int t = 0; t < n; ++t) {
    Vec3 d = p[std::min(t + 1, n - 1)] - p[std::max(t - 1, 0)];
    if (std::hypot(d.x, d.z) > 1e-4) {
      (*heading)[t] = std::atan2(d.x, d.z);
      known[t] = true;
    }
  }
  int first = -1;
  for (int t = 0; t < n && first < 0; ++t)
    if (known[t]) first = t;
  if (first < 0) return;  // never moves: face +Z
  for (int t = 0; t < first; ++t) (*heading)[t] = (*heading)[first];
  for (int t = first + 1; t < n; ++t)
    if (!known[t]) (*heading)[t] = (*heading)[t - 1];
}

void path_features(const Vec3* p, const double* heading, int n, float* out) {
  if (n <= 0) return;
  auto speed = [&](int t) {
    if (t >= n - 1) t = n - 2;
    if (t < 0) return 0.0;
    Vec3 d = p[t + 1] - p[t];
    return std::hypot(d.x, d.z);
  };
  auto yaw = [&](int t) {
    if (t >= n - 1) t = n - 2;
    if (t < 0) return 0.0;
    double a = heading[t + 1] - heading[t];
    return std::remainder(a, 2 * kPi);
  };
  for (int t = 0; t < n; ++t) {
    out[t * kPathFeatures + 0] = static_cast<float>(speed(t) * 10);
    out[t * kPathFeatures + 1] = static_cast<float>(yaw(t) * 10);
    int u = std::min(t, n - 3);
    out[t * kPathFeatures + 2] = static_cast<float>(u >= 0 ? (speed(u + 1) - speed(u)) * 100 : 0.0);
  }
}

void path_smooth(const Vec3* p, int n, double sigma, std::vector<Vec3>* out, bool twice) {
  if (twice && n > 0) {  // S(p) + S(p - S(p))
    std::vector<Vec3> s1, rest(static_cast<size_t>(n)), s2;
    path_smooth(p, n, sigma, &s1, false);
    for (int t = 0; t < n; ++t) rest[t] = p[t] - s1[t];
    path_smooth(rest.data(), n, sigma, &s2, false);
    out->resize(static_cast<size_t>(n));
    for (int t = 0; t < n; ++t) (*out)[t] = {s1[t].x + s2[t].x, 0, s1[t].z + s2[t].z};
    return;
  }
  out->assign(static_cast<size_t>(std::max(n, 0)), Vec3{});
  if (n <= 0) return;
  int r = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> w(2 * r + 1);
  for (int k = -r; k <= r; ++k) w[k + r] = sigma > 0 ? std::exp(-0.5 * k * k / (sigma * sigma)) : (k == 0);
  // Beyond the ends the path goes on point-reflected through its end point
  // (p[-k] = 2 p[0] - p[k]), so motion at a steady speed keeps its speed up
  // to the last frame; renormalising a truncated kernel would pull the ends
  // inwards and slow the path down there.
  auto at = [&](int u) {
    if (u < 0) return p[0] * 2.0 - p[std::min(-u, n - 1)];
    if (u >= n) return p[n - 1] * 2.0 - p[std::max(2 * (n - 1) - u, 0)];
    return p[u];
  };
  double ws = 0;
  for (double x : w) ws += x;
  for (int t = 0; t < n; ++t) {
    Vec3 acc;
    for (int k = -r; k <= r; ++k) acc = acc + at(t + k) * w[k + r];
    (*out)[t] = acc * (1.0 / ws);
    (*out)[t].y = 0;
  }
}

}  // namespace mg
