#include "skeleton.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace mg {
namespace {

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
  std::vector<double> lowest(m.num_frames);
  for (int f = 0; f < m.num_frames; ++f) {
    double lo = 1e300;
    for (int j = 0; j < m.num_joints; ++j) {
      Vec3 p = world[static_cast<size_t>(f + first) * nj + src[j]] * map.scale;
      m.at(f, j) = p;
      lo = std::min(lo, p.y);
    }
    lowest[f] = lo;
  }
  if (map.floor_auto) {
    std::vector<double> s = lowest;
    size_t k = s.size() / 20;
    std::nth_element(s.begin(), s.begin() + k, s.end());
    double floor = s[k];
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
