// math3.h: the small 3-D vocabulary shared by bvh, skeleton and curve.
// Double precision: motion data is parsed, converted and compared in doubles;
// the network works in float.
#pragma once

#include <cmath>

namespace mg {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }

// Unit quaternion, w + xi + yj + zk. Rotations compose as q_parent * q_child.
struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};

inline Quat operator*(Quat a, Quat b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
          a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
inline Quat conj(Quat q) { return {q.w, -q.x, -q.y, -q.z}; }
inline Quat quat_axis_angle(Vec3 unit_axis, double radians) {
  double s = std::sin(radians * 0.5);
  return {std::cos(radians * 0.5), unit_axis.x * s, unit_axis.y * s, unit_axis.z * s};
}
inline Vec3 rotate(Quat q, Vec3 v) {
  // v' = v + 2w(u x v) + 2u x (u x v), u = (x, y, z)
  Vec3 u{q.x, q.y, q.z};
  Vec3 t = cross(u, v) * 2.0;
  return v + t * q.w + cross(u, t);
}
inline Quat quat_normalize(Quat q) {
  double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (n == 0) return Quat{};
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}
// Spherical interpolation along the shorter arc.
inline Quat quat_slerp(Quat a, Quat b, double t) {
  double d = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
  if (d < 0) { b = {-b.w, -b.x, -b.y, -b.z}; d = -d; }
  if (d > 0.9995) {
    return quat_normalize({a.w + (b.w - a.w) * t, a.x + (b.x - a.x) * t,
                           a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t});
  }
  double th = std::acos(d), s = std::sin(th);
  double wa = std::sin((1 - t) * th) / s, wb = std::sin(t * th) / s;
  return {a.w * wa + b.w * wb, a.x * wa + b.x * wb, a.y * wa + b.y * wb, a.z * wa + b.z * wb};
}

constexpr double kPi = 3.14159265358979323846;

}  // namespace mg
