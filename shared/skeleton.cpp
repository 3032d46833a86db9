#include "skeleton.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "gait.h"

namespace mg {
namespace {

// The 5th percentile of the lowest joint over the clip: the floor's height.
double floor_height(const Motion& m) {
  if (m.num_frames == 0) return 0;
  std::vector<double> lowest(m.num_frames);
  for (int f = 0; f < m.num_frames; ++f) {
    double lo = 1e300;
    for (int j = 0; j < m.num_joints; ++j) lo = std::min(lo, m.at(f, j).y);
    lowest[f] = lo;
  }
  std::nth_element(lowest.begin(), lowest.begin() + lowest.size() / 20, lowest.end());
  return lowest[lowest.size() / 20];
}

// Puts each foot's planted toe at the floor: its median height h over the
// frames it moves slower than 15 cm/s over the ground is taken off by
// pitching the toe about the ankle (toe' = ankle + L unit(toe - ankle -
// (0, h, 0)), L kept), in every frame. A source's toe joint can sit
// centimetres above the floor on one foot only (CMU 142: the right toe 3 cm
// above the left when planted), which a style would otherwise learn as
// floating.
void level_planted_toes(const Skeleton& canon, double floor, Motion* m) {
  for (const char* side : {"Left", "Right"}) {
    const int ankle = canon.find(std::string(side) + "Foot"), toe = canon.find(std::string(side) + "Toe");
    if (ankle < 0 || toe < 0 || canon.parents[toe] != ankle || m->num_frames < 3) continue;
    std::vector<double> h;
    for (int f = 0; f < m->num_frames; ++f) {
      const int a = std::max(f - 1, 0), b = std::min(f + 1, m->num_frames - 1);
      const Vec3 d = m->at(b, toe) - m->at(a, toe);
      if (std::hypot(d.x, d.z) * m->fps / (b - a) < kToeStillSpeed) h.push_back(m->at(f, toe).y - floor);
    }
    if (h.size() < 5) continue;
    std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
    const double lift = h[h.size() / 2];
    for (int f = 0; f < m->num_frames; ++f) {
      const Vec3 a = m->at(f, ankle), d = m->at(f, toe) - a, e = d - Vec3{0, lift, 0};
      const double len = norm(d), el = norm(e);
      if (el > 1e-9) m->at(f, toe) = a + e * (len / el);
    }
  }
}

// Splits TSV text into lines of fields; drops comments and blank lines.
struct TsvLine {
  int number;
  std::vector<std::string_view> fields;
};

std::vector<TsvLine> tsv_lines(std::string_view t) {
  std::vector<TsvLine> out;
  int n = 0;
  while (!t.empty()) {
    size_t e = t.find('\n');
    std::string_view line = t.substr(0, e);
    t = e == std::string_view::npos ? std::string_view() : t.substr(e + 1);
    ++n;
    size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
    if (line.empty()) continue;
    TsvLine tl{n, {}};
    while (true) {
      size_t tab = line.find('\t');
      std::string_view f = line.substr(0, tab);
      while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
      while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
      tl.fields.push_back(f);
      if (tab == std::string_view::npos) break;
      line = line.substr(tab + 1);
    }
    out.push_back(std::move(tl));
  }
  return out;
}

bool parse_double(std::string_view s, double* v) {
  char buf[64];
  if (s.empty() || s.size() >= sizeof buf) return false;
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = 0;
  char* end = nullptr;
  *v = std::strtod(buf, &end);
  return end == buf + s.size() && std::isfinite(*v);
}

}  // namespace

int Skeleton::find(std::string_view name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

Status skeleton_parse(std::string_view tsv, Skeleton* out) {
  Skeleton s;
  for (const TsvLine& l : tsv_lines(tsv)) {
    if (l.fields.size() != 3) return errorf("skeleton line %d: expected 'name<TAB>parent<TAB>dx dy dz'", l.number);
    std::string name(l.fields[0]);
    if (name.empty() || s.find(name) >= 0) return errorf("skeleton line %d: joint name '%s' is empty or repeated", l.number, name.c_str());
    int parent = -1;
    if (l.fields[1] != "-") {
      parent = s.find(l.fields[1]);
      if (parent < 0) return errorf("skeleton line %d: parent '%.*s' is not defined above", l.number, static_cast<int>(l.fields[1].size()), l.fields[1].data());
    } else if (!s.names.empty()) {
      return errorf("skeleton line %d: only the first joint may be the root", l.number);
    }
    double d[3];
    std::string_view dirs = l.fields[2];
    for (double& v : d) {
      while (!dirs.empty() && dirs.front() == ' ') dirs.remove_prefix(1);
      size_t sp = dirs.find(' ');
      if (!parse_double(dirs.substr(0, sp), &v)) return errorf("skeleton line %d: bad rest direction", l.number);
      dirs = sp == std::string_view::npos ? std::string_view() : dirs.substr(sp + 1);
    }
    Vec3 dir{d[0], d[1], d[2]};
    double n = norm(dir);
    if (parent >= 0 && n < 1e-9) return errorf("skeleton line %d: rest direction of '%s' is zero", l.number, name.c_str());
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.rest_dir.push_back(n > 0 ? dir * (1.0 / n) : Vec3{});
    s.bone_length.push_back(0);
  }
  if (s.names.empty()) return Status::error("skeleton: no joints defined");
  *out = std::move(s);
  return Status();
}

Status jointmap_parse(std::string_view tsv, const Skeleton& canon, JointMap* out) {
  JointMap m;
  m.source.assign(canon.names.size(), std::string());
  std::vector<bool> seen(canon.names.size(), false);
  bool have_scale = false;
  for (const TsvLine& l : tsv_lines(tsv)) {
    if (l.fields.size() != 2) return errorf("joint map line %d: expected two tab-separated fields", l.number);
    if (l.fields[0] == "scale") {
      if (!parse_double(l.fields[1], &m.scale) || !(m.scale > 0))
        return errorf("joint map line %d: scale must be a positive number of metres per unit", l.number);
      have_scale = true;
      continue;
    }
    if (l.fields[0] == "floor") {
      if (l.fields[1] != "auto" && l.fields[1] != "none") return errorf("joint map line %d: floor must be 'auto' or 'none'", l.number);
      m.floor_auto = l.fields[1] == "auto";
      continue;
    }
    int j = canon.find(l.fields[0]);
    if (j < 0) return errorf("joint map line %d: '%.*s' is not a canonical joint", l.number, static_cast<int>(l.fields[0].size()), l.fields[0].data());
    if (seen[j]) return errorf("joint map line %d: canonical joint '%s' is mapped twice", l.number, canon.names[j].c_str());
    seen[j] = true;
    if (l.fields[1] != "-") m.source[j] = std::string(l.fields[1]);
  }
  if (!have_scale) return Status::error("joint map: no 'scale' line (metres per file unit)");
  for (size_t j = 0; j < seen.size(); ++j)
    if (!seen[j]) return errorf("joint map: canonical joint '%s' is not listed (write '-' if the source lacks it)", canon.names[j].c_str());
  *out = std::move(m);
  return Status();
}

Status motion_from_bvh(const Bvh& bvh, const Skeleton& canon, const JointMap& map, Motion* out, int first, int last) {
  if (last < 0) last = bvh.num_frames;
  if (first < 0 || first >= last || last > bvh.num_frames)
    return errorf("frame range [%d, %d) is outside the clip's %d frames", first, last, bvh.num_frames);
  std::vector<int> src(canon.names.size());
  for (size_t j = 0; j < src.size(); ++j) {
    if (map.source[j].empty()) return errorf("the joint map has no source joint for canonical joint '%s'", canon.names[j].c_str());
    src[j] = bvh.find_joint(map.source[j]);
    if (src[j] < 0) return errorf("the file has no joint named '%s' (mapped to canonical '%s')", map.source[j].c_str(), canon.names[j].c_str());
  }
  std::vector<Vec3> world;
  bvh_forward_kinematics(bvh, &world);
  const size_t nj = bvh.joints.size();
  Motion m;
  m.num_frames = last - first;
  m.num_joints = canon.size();
  m.fps = 1.0 / bvh.frame_time;
  m.positions.resize(static_cast<size_t>(m.num_frames) * m.num_joints);
  for (int f = 0; f < m.num_frames; ++f)
    for (int j = 0; j < m.num_joints; ++j) m.at(f, j) = world[static_cast<size_t>(f + first) * nj + src[j]] * map.scale;
  if (map.floor_auto) {
    const double floor = floor_height(m);
    for (Vec3& p : m.positions) p.y -= floor;
  }
  *out = std::move(m);
  return Status();
}

std::vector<double> motion_bone_lengths(const Motion& m, const Skeleton& canon) {
  std::vector<double> len(canon.names.size(), 0.0);
  std::vector<double> d(m.num_frames);
  for (int j = 0; j < canon.size(); ++j) {
    int p = canon.parents[j];
    if (p < 0 || m.num_frames == 0) continue;
    for (int f = 0; f < m.num_frames; ++f) d[f] = norm(m.at(f, j) - m.at(f, p));
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    len[j] = d[d.size() / 2];
  }
  return len;
}


double motion_retarget(const Skeleton& canon, const std::vector<double>& lengths, Motion* m) {
  const int J = canon.size();
  if (m->num_frames == 0 || m->num_joints != J || static_cast<int>(lengths.size()) != J) return 1.0;
  const std::vector<double> own = motion_bone_lengths(*m, canon);
  double leg_own = 0, leg_new = 0;
  for (const char* n : {"LeftLeg", "LeftFoot", "RightLeg", "RightFoot"}) {
    const int j = canon.find(n);
    if (j >= 0) leg_own += own[j], leg_new += lengths[j];
  }
  if (!(leg_own > 1e-6 && leg_new > 1e-6))  // no legs by these names: the whole body's ratio
    for (int j = 1; j < J; ++j) leg_own += own[j], leg_new += lengths[j];
  const double k = leg_own > 1e-6 && leg_new > 1e-6 ? leg_new / leg_own : 1.0;
  std::vector<Vec3> src(J);
  for (int f = 0; f < m->num_frames; ++f) {
    for (int j = 0; j < J; ++j) src[j] = m->at(f, j);
    for (int j = 0; j < J; ++j) {
      const int p = canon.parents[j];
      if (p < 0) {
        m->at(f, j) = src[j] * k;
      } else {
        const Vec3 d = src[j] - src[p];
        const double len = norm(d);
        m->at(f, j) = m->at(f, p) + (len > 1e-9 ? d * (lengths[j] / len) : canon.rest_dir[j] * lengths[j]);
      }
    }
  }
  const double floor = floor_height(*m);
  for (int pass = 0; pass < 3; ++pass) level_planted_toes(canon, floor, m);  // the pitch takes off less than h where the foot is not level
  for (Vec3& p : m->positions) p.y -= floor;
  return k;
}

Motion motion_resample(const Motion& m, double src_fps, double dst_fps) {
  Motion r;
  r.num_joints = m.num_joints;
  r.fps = dst_fps;
  if (m.num_frames == 0 || !(src_fps > 0) || !(dst_fps > 0)) return r;
  double duration = (m.num_frames - 1) / src_fps;
  r.num_frames = static_cast<int>(std::floor(duration * dst_fps + 1e-9)) + 1;
  r.positions.resize(static_cast<size_t>(r.num_frames) * r.num_joints);
  for (int f = 0; f < r.num_frames; ++f) {
    double s = f / dst_fps * src_fps;
    int a = std::min(static_cast<int>(s), m.num_frames - 1);
    int b = std::min(a + 1, m.num_frames - 1);
    double t = s - a;
    for (int j = 0; j < r.num_joints; ++j) r.at(f, j) = m.at(a, j) * (1 - t) + m.at(b, j) * t;
  }
  return r;
}

}  // namespace mg

namespace mg {
namespace {

// Rotation (3x3, columns = images of X, Y, Z) <-> quaternion.
struct Mat3 {
  double m[3][3];
};
Quat quat_from_mat(const Mat3& R) {
  const auto& m = R.m;
  double tr = m[0][0] + m[1][1] + m[2][2];
  Quat q;
  if (tr > 0) {
    double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s};
  } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
    double s = std::sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2;
    q = {(m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s};
  } else if (m[1][1] > m[2][2]) {
    double s = std::sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2;
    q = {(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s};
  } else {
    double s = std::sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2;
    q = {(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s};
  }
  return quat_normalize(q);
}
Mat3 mat_from_quat(Quat q) {
  Vec3 x = rotate(q, {1, 0, 0}), y = rotate(q, {0, 1, 0}), z = rotate(q, {0, 0, 1});
  return {{{x.x, y.x, z.x}, {x.y, y.y, z.y}, {x.z, y.z, z.z}}};
}
Vec3 unit(Vec3 v) {
  double n = norm(v);
  return n > 1e-12 ? v * (1.0 / n) : Vec3{0, 1, 0};
}
// Orthonormal frame with `up` exact and `side` orthogonalised against it.
Mat3 frame(Vec3 up, Vec3 side) {
  Vec3 y = unit(up);
  Vec3 x = side - y * dot(side, y);
  if (norm(x) < 1e-9) x = std::fabs(y.x) < 0.9 ? Vec3{1, 0, 0} - y * y.x : Vec3{0, 0, 1} - y * y.z;
  x = unit(x);
  Vec3 z = cross(x, y);
  return {{{x.x, y.x, z.x}, {x.y, y.y, z.y}, {x.z, y.z, z.z}}};
}
Quat frame_quat(Vec3 up, Vec3 side) { return quat_from_mat(frame(up, side)); }

// Smallest rotation taking unit a to unit b.
Quat quat_between(Vec3 a, Vec3 b) {
  double d = dot(a, b);
  if (d < -0.999999) {
    Vec3 axis = cross({1, 0, 0}, a);
    if (norm(axis) < 1e-6) axis = cross({0, 1, 0}, a);
    return quat_axis_angle(unit(axis), kPi);
  }
  Vec3 c = cross(a, b);
  return quat_normalize({1 + d, c.x, c.y, c.z});
}

struct Children {
  std::vector<std::vector<int>> of;
  std::vector<int> left, right;  // per joint: a Left*/Right* child pair, or -1
};
Children children_of(const Skeleton& s) {
  Children c;
  c.of.resize(s.size());
  c.left.assign(s.size(), -1);
  c.right.assign(s.size(), -1);
  for (int j = 1; j < s.size(); ++j) {
    int p = s.parents[j];
    c.of[p].push_back(j);
    if (s.names[j].rfind("Left", 0) == 0 && c.left[p] < 0) c.left[p] = j;
    if (s.names[j].rfind("Right", 0) == 0 && c.right[p] < 0) c.right[p] = j;
  }
  return c;
}

// A toe leaf's End Site direction at rest: forward along the foot at the
// toe's own height (its bone points down at the floor); {0,0,0} for any
// other joint.
Vec3 toe_tip_rest_dir(const Skeleton& s, const std::vector<Vec3>& rest, int j) {
  if (j <= 0 || s.names[j].find("Toe") == std::string::npos) return {};
  const Vec3 d = rest[j];
  return std::hypot(d.x, d.z) > 1e-6 ? unit(Vec3{d.x, 0, d.z}) : Vec3{};
}

}  // namespace

void skeleton_rest_offsets(const Skeleton& s, const Vec3* mean_pose, std::vector<Vec3>* rest) {
  rest->assign(s.size(), Vec3{});
  for (int j = 1; j < s.size(); ++j) {
    Vec3 d = mean_pose[j] - mean_pose[s.parents[j]];
    (*rest)[j] = (norm(d) > 1e-9 ? unit(d) : s.rest_dir[j]) * s.bone_length[j];
  }
}

void skeleton_solve(const Skeleton& s, const std::vector<Vec3>& rest, const Vec3* positions, Quat* globals, int frames) {
  // Per joint, once: its first child, its Left*/Right* children, and for a
  // joint with both the rest frame they span.
  struct Node {
    int first = -1, left = -1, right = -1, count = 0;
    int left_next = -1, right_next = -1;  // left's and right's first children (themselves where they have none)
    Quat rest_frame;
  };
  const int J = s.size();
  std::vector<Node> node(J);
  for (int k = 1; k < J; ++k) {
    Node& n = node[s.parents[k]];
    if (n.first < 0) n.first = k;
    ++n.count;
    if (n.left < 0 && s.names[k].rfind("Left", 0) == 0) n.left = k;
    if (n.right < 0 && s.names[k].rfind("Right", 0) == 0) n.right = k;
  }
  // The side axis of a joint with a left and a right child is taken across
  // both them and their children: CMU's LeftShoulder and RightShoulder are
  // one point (a wide model's chest turned on the network's noise there,
  // half round for a frame), their arms stand apart.
  for (Node& n : node) {
    if (n.count < 2 || n.left < 0 || n.right < 0) continue;
    const bool root = &n == &node[0];  // the hips: their legs swing apart, not across
    n.left_next = !root && node[n.left].first >= 0 ? node[n.left].first : n.left;
    n.right_next = !root && node[n.right].first >= 0 ? node[n.right].first : n.right;
    auto at = [&](int k, int next) { return next == k ? rest[k] : rest[k] + rest[next]; };  // from the joint, at rest
    n.rest_frame = conj(frame_quat(rest[n.first], rest[n.left] - rest[n.right] + at(n.left, n.left_next) - at(n.right, n.right_next)));
  }
  std::vector<Vec3> tips(J);
  for (int j = 0; j < J; ++j) tips[j] = toe_tip_rest_dir(s, rest, j);
  for (int f = 0; f < frames; ++f) {
    const Vec3* p = positions + static_cast<size_t>(f) * J;
    Quat* g = globals + static_cast<size_t>(f) * J;
    for (int j = 0; j < J; ++j) {
      const Node& n = node[j];
      const Quat parent = j == 0 ? Quat{} : g[s.parents[j]];
      if (n.count == 0) {
        // A leaf turns with its parent, but a toe bends up where the foot
        // pitches down (heel off): its tip stays level, as real toes stay
        // on the floor at toe-off (the tip turned with the foot dipped up
        // to 2 cm under it).
        g[j] = parent;
        const Vec3 tip = norm(tips[j]) > 0 ? rotate(parent, tips[j]) : Vec3{};
        if (tip.y < 0 && std::hypot(tip.x, tip.z) > 1e-6) g[j] = quat_normalize(quat_between(tip, unit(Vec3{tip.x, 0, tip.z})) * parent);
      } else if (n.count == 1 || n.left < 0 || n.right < 0) {
        Vec3 want = unit(p[n.first] - p[j]);
        Vec3 have = unit(rotate(parent, rest[n.first]));
        g[j] = quat_normalize(quat_between(have, want) * parent);
      } else {
        g[j] = quat_normalize(frame_quat(p[n.first] - p[j], p[n.left] - p[n.right] + p[n.left_next] - p[n.right_next]) * n.rest_frame);
      }
    }
  }
}

void skeleton_fk(const Skeleton& s, const std::vector<Vec3>& rest, Vec3 root, const Quat* g, Vec3* p) {
  p[0] = root;
  for (int j = 1; j < s.size(); ++j) p[j] = p[s.parents[j]] + rotate(g[s.parents[j]], rest[j]);
}

Vec3 quat_to_euler_zxy(Quat q, const Vec3* prev) {
  Mat3 R = mat_from_quat(q);
  const auto& m = R.m;
  double b = std::asin(std::clamp(m[2][1], -1.0, 1.0));
  double a, c;
  if (std::fabs(m[2][1]) < 0.9999999) {
    a = std::atan2(-m[0][1], m[1][1]);
    c = std::atan2(-m[2][0], m[2][2]);
  } else {  // gimbal lock: put everything in a
    a = std::atan2(m[1][0], m[0][0]);
    c = 0;
  }
  const double k = 180.0 / kPi;
  Vec3 e{a * k, b * k, c * k};  // (Z, X, Y)
  if (prev) {
    auto near = [](double v, double ref) { return v + 360.0 * std::round((ref - v) / 360.0); };
    e = {near(e.x, prev->x), near(e.y, prev->y), near(e.z, prev->z)};
  }
  return e;
}

Bvh skeleton_to_bvh(const Skeleton& s, const std::vector<Vec3>& rest, const Vec3* roots, const Quat* g, int frames, double fps) {
  const double cm = 100.0;
  Bvh b;
  Children ch = children_of(s);
  for (int j = 0; j < s.size(); ++j) {
    BvhJoint jt;
    jt.name = s.names[j];
    jt.parent = s.parents[j];
    jt.offset = j == 0 ? Vec3{} : rest[j] * cm;
    if (j == 0) jt.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
    jt.channels.insert(jt.channels.end(), {BvhChannel::Zrotation, BvhChannel::Xrotation, BvhChannel::Yrotation});
    jt.first_channel = b.num_channels;
    b.num_channels += static_cast<int>(jt.channels.size());
    if (ch.of[j].empty()) {
      jt.has_end_site = true;
      // Along the leaf's bone; a toe's End Site points forward along the
      // foot at the toe's own height (the bone itself points down at the floor).
      Vec3 d = j > 0 ? unit(rest[j]) : Vec3{0, 1, 0};
      double len = 0.08;
      const Vec3 tip = toe_tip_rest_dir(s, rest, j);
      if (norm(tip) > 0) {
        d = tip;
        len = 0.05;  // the toes' own length, about
      }
      jt.end_site = d * (len * cm);
    }
    b.joints.push_back(jt);
  }
  b.num_frames = frames;
  b.frame_time = 1.0 / fps;
  b.motion.resize(static_cast<size_t>(frames) * b.num_channels);
  std::vector<Vec3> prev(s.size());
  for (int f = 0; f < frames; ++f) {
    const Quat* gf = g + static_cast<size_t>(f) * s.size();
    double* row = &b.motion[static_cast<size_t>(f) * b.num_channels];
    row[0] = roots[f].x * cm;
    row[1] = roots[f].y * cm;
    row[2] = roots[f].z * cm;
    for (int j = 0; j < s.size(); ++j) {
      Quat local = j == 0 ? gf[0] : conj(gf[s.parents[j]]) * gf[j];
      Vec3 e = quat_to_euler_zxy(local, f > 0 ? &prev[j] : nullptr);
      prev[j] = e;
      double* o = row + b.joints[j].first_channel + (j == 0 ? 3 : 0);
      o[0] = e.x;
      o[1] = e.y;
      o[2] = e.z;
    }
  }
  return b;
}

}  // namespace mg
