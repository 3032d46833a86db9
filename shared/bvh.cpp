#include "bvh.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "checked.h"
#include "number_text.h"

namespace mg {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Whitespace tokenizer that knows line numbers. Braces are tokens of their
// own even when glued to a word ("Hips{").
class Lexer {
 public:
  explicit Lexer(std::string_view t) : t_(t) {}

  void skip_space() {
    while (pos_ < t_.size() && is_space(t_[pos_])) {
      if (t_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  bool at_end() { skip_space(); return pos_ >= t_.size(); }
  int line() const { return line_; }
  size_t remaining() const { return t_.size() - pos_; }

  std::string_view next() {
    skip_space();
    size_t b = pos_;
    if (pos_ < t_.size() && (t_[pos_] == '{' || t_[pos_] == '}')) return t_.substr(pos_++, 1);
    while (pos_ < t_.size() && !is_space(t_[pos_]) && t_[pos_] != '{' && t_[pos_] != '}') ++pos_;
    return t_.substr(b, pos_ - b);
  }
  std::string_view peek() {
    size_t p = pos_;
    int l = line_;
    std::string_view s = next();
    pos_ = p;
    line_ = l;
    return s;
  }
  // The rest of the current line (after skipping leading blanks on it), with
  // a trailing '{' left in the stream. Used for joint names, which may hold spaces.
  std::string_view rest_of_line() {
    while (pos_ < t_.size() && (t_[pos_] == ' ' || t_[pos_] == '\t')) ++pos_;
    size_t b = pos_;
    while (pos_ < t_.size() && t_[pos_] != '\n' && t_[pos_] != '\r' && t_[pos_] != '{') ++pos_;
    size_t e = pos_;
    while (e > b && (t_[e - 1] == ' ' || t_[e - 1] == '\t')) --e;
    return t_.substr(b, e - b);
  }
  // Advances over blanks but not newlines; true when the line ends here.
  bool at_line_end() {
    while (pos_ < t_.size() && (t_[pos_] == ' ' || t_[pos_] == '\t' || t_[pos_] == '\r')) ++pos_;
    return pos_ >= t_.size() || t_[pos_] == '\n';
  }

 private:
  std::string_view t_;
  size_t pos_ = 0;
  int line_ = 1;
};

std::string shown(std::string_view tok) { return tok.empty() ? "end of file" : quote(tok, 40); }

Status parse_number(std::string_view tok, int line, const char* what, double* out, double max_abs) {
  char buf[64];
  if (tok.empty()) return errorf("line %d: expected %s, found end of file", line, what);
  if (tok.size() >= sizeof buf) return errorf("line %d: expected %s, found %s", line, what, shown(tok).c_str());
  std::memcpy(buf, tok.data(), tok.size());
  buf[tok.size()] = 0;
  char* end = nullptr;
  double v = std::strtod(buf, &end);
  if (end != buf + tok.size()) return errorf("line %d: expected %s, found %s", line, what, shown(tok).c_str());
  if (!std::isfinite(v)) return errorf("line %d: %s is %s; only finite numbers are allowed", line, what, shown(tok).c_str());
  if (std::fabs(v) > max_abs)
    return errorf("line %d: %s is %s; no capture has values beyond +-%g", line, what, shown(tok).c_str(), max_abs);
  *out = v;
  return Status();
}

Status parse_int(std::string_view tok, int line, const char* what, long long* out) {
  if (tok.empty() || tok.size() > 18) return errorf("line %d: expected %s, found %s", line, what, shown(tok).c_str());
  long long v = 0;
  for (char c : tok) {
    if (c < '0' || c > '9') return errorf("line %d: expected %s (a non-negative integer), found %s", line, what, shown(tok).c_str());
    v = v * 10 + (c - '0');
  }
  *out = v;
  return Status();
}

bool channel_from_name(std::string_view s, BvhChannel* c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i) {
    if (s.size() == std::strlen(names[i])) {
      bool eq = true;  // case-insensitive: some exporters write "XPOSITION"
      for (size_t k = 0; k < s.size() && eq; ++k) eq = (s[k] | 0x20) == (names[i][k] | 0x20);
      if (eq) { *c = static_cast<BvhChannel>(i); return true; }
    }
  }
  return false;
}

Status expect(Lexer& lx, std::string_view want) {
  int line = (lx.skip_space(), lx.line());
  std::string_view t = lx.next();
  if (t != want) return errorf("line %d: expected '%.*s', found %s", line, static_cast<int>(want.size()), want.data(), shown(t).c_str());
  return Status();
}

Status parse_vec3(Lexer& lx, const char* what, Vec3* v, double max_abs) {
  double xyz[3];
  for (double& d : xyz) {
    lx.skip_space();
    int line = lx.line();
    MG_TRY(parse_number(lx.next(), line, what, &d, max_abs));
  }
  *v = {xyz[0], xyz[1], xyz[2]};
  return Status();
}

Status parse_hierarchy(Lexer& lx, Bvh* bvh, const BvhLimits& lim) {
  MG_TRY(expect(lx, "HIERARCHY"));
  MG_TRY(expect(lx, "ROOT"));
  // Stack of open blocks: a joint index, or -1 for an End Site block.
  std::vector<int> stack;
  auto open_joint = [&](int parent) -> Status {
    int line = lx.line();
    std::string_view name = lx.rest_of_line();
    if (name.empty()) return errorf("line %d: expected a joint name", line);
    if (name.size() > 256) return errorf("line %d: joint name %s is longer than 256 bytes", line, quote(name).c_str());
    if (static_cast<int>(bvh->joints.size()) >= lim.max_joints)
      return errorf("line %d: more than %d joints; this is not a skeleton we can use", line, lim.max_joints);
    BvhJoint j;
    j.name = std::string(name);
    j.parent = parent;
    bvh->joints.push_back(std::move(j));
    MG_TRY(expect(lx, "{"));
    if (static_cast<int>(stack.size()) >= lim.max_depth)
      return errorf("line %d: hierarchy deeper than %d levels", line, lim.max_depth);
    stack.push_back(static_cast<int>(bvh->joints.size()) - 1);
    return Status();
  };
  MG_TRY(open_joint(-1));
  while (!stack.empty()) {
    lx.skip_space();
    int line = lx.line();
    std::string_view t = lx.next();
    int top = stack.back();
    if (t == "OFFSET") {
      Vec3 v;
      MG_TRY(parse_vec3(lx, "an OFFSET number", &v, lim.max_abs_value));
      if (top >= 0) bvh->joints[top].offset = v;
      else bvh->joints[stack[stack.size() - 2]].end_site = v;
    } else if (t == "CHANNELS") {
      if (top < 0) return errorf("line %d: an End Site cannot have CHANNELS", line);
      BvhJoint& j = bvh->joints[top];
      if (!j.channels.empty()) return errorf("line %d: joint %s has a second CHANNELS line", line, quote(j.name).c_str());
      long long n = 0;
      MG_TRY(parse_int(lx.next(), line, "a channel count", &n));
      if (n > 6) return errorf("line %d: joint %s declares %lld channels; at most 6 are allowed", line, quote(j.name).c_str(), n);
      unsigned seen = 0;
      for (long long k = 0; k < n; ++k) {
        lx.skip_space();
        int cl = lx.line();
        std::string_view cn = lx.next();
        BvhChannel c;
        if (!channel_from_name(cn, &c))
          return errorf("line %d: joint %s declares %lld channels, but %s is not a channel name (Xposition ... Zrotation)",
                        cl, quote(j.name).c_str(), n, shown(cn).c_str());
        if (seen & (1u << static_cast<int>(c))) return errorf("line %d: joint %s repeats channel %s", cl, quote(j.name).c_str(), bvh_channel_name(c));
        seen |= 1u << static_cast<int>(c);
        j.channels.push_back(c);
      }
      j.first_channel = bvh->num_channels;
      bvh->num_channels += static_cast<int>(n);
    } else if (t == "JOINT") {
      if (top < 0) return errorf("line %d: an End Site cannot have child joints", line);
      MG_TRY(open_joint(top));
    } else if (t == "End") {
      if (top < 0) return errorf("line %d: End Site inside an End Site", line);
      MG_TRY(expect(lx, "Site"));
      MG_TRY(expect(lx, "{"));
      bvh->joints[top].has_end_site = true;
      stack.push_back(-1);
    } else if (t == "}") {
      stack.pop_back();
    } else {
      return errorf("line %d: expected OFFSET, CHANNELS, JOINT, End Site or '}', found %s", line, shown(t).c_str());
    }
  }
  if (bvh->num_channels == 0) return errorf("line %d: the hierarchy declares no channels", lx.line());
  return Status();
}

Status parse_motion(Lexer& lx, Bvh* bvh, const BvhLimits& lim) {
  MG_TRY(expect(lx, "MOTION"));
  MG_TRY(expect(lx, "Frames:"));
  lx.skip_space();
  int line = lx.line();
  long long frames = 0;
  MG_TRY(parse_int(lx.next(), line, "the frame count after 'Frames:'", &frames));
  MG_TRY(expect(lx, "Frame"));
  MG_TRY(expect(lx, "Time:"));
  lx.skip_space();
  line = lx.line();
  MG_TRY(parse_number(lx.next(), line, "the frame time in seconds", &bvh->frame_time, 1e300));
  if (!(bvh->frame_time >= lim.min_frame_time) || bvh->frame_time > lim.max_frame_time)
    return errorf("line %d: frame time %g s is not a capture's frame time (%g to %g s)", line, bvh->frame_time, lim.min_frame_time,
                  lim.max_frame_time);

  const long long nc = bvh->num_channels;
  // Every value takes at least two bytes (a digit and a separator), so a
  // declared size larger than that is rejected before anything is allocated.
  long long values = 0;
  if (!checked_mul(frames, nc, &values) || values > lim.max_values)
    return errorf("line %d: %lld frames of %lld channels is more than the limit of %lld values", line, frames, nc, lim.max_values);
  if (values > static_cast<long long>(lx.remaining() / 2) + 1)
    return errorf("line %d: header declares %lld frames of %lld channels, but only %zu bytes of data follow", line, frames,
                  nc, lx.remaining());
  bvh->num_frames = static_cast<int>(frames);
  bvh->motion.clear();
  bvh->motion.reserve(static_cast<size_t>(values));
  for (long long f = 0; f < frames; ++f) {
    if (lx.at_end())
      return errorf("line %d: header declares %lld frames, but the data ends after %lld", lx.line(), frames, f);
    lx.skip_space();
    int row_line = lx.line();
    for (long long c = 0; c < nc; ++c) {
      if (c > 0 && lx.at_line_end())
        return errorf("line %d: frame %lld has %lld values; the hierarchy declares %lld channels", row_line, f + 1, c, nc);
      lx.skip_space();
      double v;
      MG_TRY(parse_number(lx.next(), lx.line(), "a channel value", &v, lim.max_abs_value));
      bvh->motion.push_back(v);
    }
    if (!lx.at_line_end())
      return errorf("line %d: frame %lld has more than the %lld values the hierarchy declares", row_line, f + 1, nc);
  }
  if (!lx.at_end())
    return errorf("line %d: data continues after the %lld frames the header declares", lx.line(), frames);
  return Status();
}

void append_number(std::string& s, double v) { number_append_g(s, v); }

void write_joint(const Bvh& b, int j, int depth, std::string& s) {
  const BvhJoint& jt = b.joints[j];
  std::string ind(depth, '\t');
  s += ind + (jt.parent < 0 ? "ROOT " : "JOINT ") + jt.name + "\n" + ind + "{\n";
  s += ind + "\tOFFSET ";
  append_number(s, jt.offset.x); s += ' ';
  append_number(s, jt.offset.y); s += ' ';
  append_number(s, jt.offset.z); s += '\n';
  if (!jt.channels.empty()) {
    s += ind + "\tCHANNELS " + std::to_string(jt.channels.size());
    for (BvhChannel c : jt.channels) { s += ' '; s += bvh_channel_name(c); }
    s += '\n';
  }
  for (size_t k = j + 1; k < b.joints.size(); ++k)
    if (b.joints[k].parent == j) write_joint(b, static_cast<int>(k), depth + 1, s);
  if (jt.has_end_site) {
    s += ind + "\tEnd Site\n" + ind + "\t{\n" + ind + "\t\tOFFSET ";
    append_number(s, jt.end_site.x); s += ' ';
    append_number(s, jt.end_site.y); s += ' ';
    append_number(s, jt.end_site.z); s += '\n';
    s += ind + "\t}\n";
  }
  s += ind + "}\n";
}

}  // namespace

const char* bvh_channel_name(BvhChannel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

int Bvh::find_joint(std::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

Status bvh_parse(std::string_view text, Bvh* out, const BvhLimits& limits) {
  Bvh b;
  // A UTF-8 byte-order mark is harmless; skip it.
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  Lexer lx(text);
  MG_TRY(parse_hierarchy(lx, &b, limits));
  MG_TRY(parse_motion(lx, &b, limits));
  *out = std::move(b);
  return Status();
}

Status bvh_check_start(std::string_view text) {
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  Lexer lx(text);
  lx.skip_space();
  if (lx.remaining() == 0) return Status();  // all blanks so far (or empty): the parser will say what is missing
  std::string_view t = lx.next();
  if (std::string_view("HIERARCHY").substr(0, t.size()) == t && lx.remaining() == 0) return Status();  // cut inside the word
  if (t != "HIERARCHY") return errorf("line %d: expected 'HIERARCHY', found %s (not a BVH file)", lx.line(), shown(t).c_str());
  return Status();
}

std::string bvh_write(const Bvh& b) {
  std::string s = "HIERARCHY\n";
  s.reserve(b.motion.size() * 10 + 4096);
  for (size_t j = 0; j < b.joints.size(); ++j)
    if (b.joints[j].parent < 0) write_joint(b, static_cast<int>(j), 0, s);
  s += "MOTION\nFrames: " + std::to_string(b.num_frames) + "\nFrame Time: ";
  append_number(s, b.frame_time);
  s += '\n';
  for (int f = 0; f < b.num_frames; ++f) {
    for (int c = 0; c < b.num_channels; ++c) {
      if (c) s += ' ';
      append_number(s, b.value(f, c));
    }
    s += '\n';
  }
  return s;
}

Quat bvh_joint_rotation(const Bvh& b, int frame, int joint) {
  const BvhJoint& j = b.joints[joint];
  Quat q;
  for (size_t k = 0; k < j.channels.size(); ++k) {
    BvhChannel c = j.channels[k];
    if (c < BvhChannel::Xrotation) continue;
    double rad = b.value(frame, j.first_channel + static_cast<int>(k)) * (kPi / 180.0);
    Vec3 axis = c == BvhChannel::Xrotation ? Vec3{1, 0, 0} : c == BvhChannel::Yrotation ? Vec3{0, 1, 0} : Vec3{0, 0, 1};
    q = q * quat_axis_angle(axis, rad);
  }
  return q;
}

Vec3 bvh_joint_translation(const Bvh& b, int frame, int joint) {
  const BvhJoint& j = b.joints[joint];
  Vec3 t = j.offset;
  for (size_t k = 0; k < j.channels.size(); ++k) {
    double v = b.value(frame, j.first_channel + static_cast<int>(k));
    switch (j.channels[k]) {
      case BvhChannel::Xposition: t.x = v; break;
      case BvhChannel::Yposition: t.y = v; break;
      case BvhChannel::Zposition: t.z = v; break;
      default: break;
    }
  }
  return t;
}

void bvh_forward_kinematics(const Bvh& b, std::vector<Vec3>* positions, std::vector<Quat>* rotations) {
  const size_t nj = b.joints.size();
  positions->assign(static_cast<size_t>(b.num_frames) * nj, Vec3{});
  std::vector<Quat> rot_local(nj);
  std::vector<Quat>& rot = *(rotations ? rotations : &rot_local);
  rot.assign(static_cast<size_t>(b.num_frames) * nj, Quat{});
  for (int f = 0; f < b.num_frames; ++f) {
    Vec3* p = positions->data() + static_cast<size_t>(f) * nj;
    Quat* r = rot.data() + static_cast<size_t>(f) * nj;
    for (size_t j = 0; j < nj; ++j) {
      Quat lq = bvh_joint_rotation(b, f, static_cast<int>(j));
      Vec3 lt = bvh_joint_translation(b, f, static_cast<int>(j));
      int par = b.joints[j].parent;
      if (par < 0) {
        p[j] = lt;
        r[j] = lq;
      } else {
        p[j] = p[par] + rotate(r[par], lt);
        r[j] = quat_normalize(r[par] * lq);
      }
    }
  }
}

}  // namespace mg
