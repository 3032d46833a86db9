// cmu_manifest.cpp: see cmu_manifest.h.
#include "cmu_manifest.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <system_error>

#include "bvh.h"
#include "dataset.h"
#include "io.h"
#include "skeleton.h"

namespace mg {

namespace {

bool digits(const std::string& s) {
  return !s.empty() && s.size() <= 3 && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

// "SS_TT.bvh" -> its path, for every such file under dir (directory links not followed).
Status find_bvh_files(const std::string& dir, int max_entries, std::map<std::string, std::string>* out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::error(quote(dir, 200) + " is not a folder");
  fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
  if (ec) return Status::error("cannot read " + quote(dir, 200) + ": " + ec.message());
  int n = 0;
  for (; it != end; it.increment(ec)) {
    if (ec) return Status::error("cannot read " + quote(dir, 200) + ": " + ec.message());
    if (++n > max_entries) return errorf("%s holds more than %d entries; point --dir at the fetched CMU folders", quote(dir, 200).c_str(), max_entries);
    const fs::path& p = it->path();
    if (p.extension() != ".bvh" || !it->is_regular_file(ec)) continue;
    const std::string name = p.filename().string();
    if (!out->count(name)) (*out)[name] = p.string();
  }
  return Status();
}

// path relative to dir, lexically (a link stays where it is found).
std::string relative_to(const std::string& path, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p = fs::absolute(path, ec).lexically_normal(), d = fs::absolute(dir, ec).lexically_normal();
  fs::path r = p.lexically_relative(d);
  return r.empty() ? p.generic_string() : r.generic_string();
}

}  // namespace

Status cmu_trials_parse(const std::string& tsv, std::vector<CmuTrial>* out) {
  out->clear();
  size_t a = 0;
  int line = 0;
  bool header = true;
  while (a < tsv.size()) {
    size_t b = tsv.find('\n', a);
    std::string l = tsv.substr(a, b == std::string::npos ? std::string::npos : b - a);
    a = b == std::string::npos ? tsv.size() : b + 1;
    ++line;
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (l.empty() || l[0] == '#') continue;
    std::vector<std::string> f = split_tabs(l);
    if (header) {  // subject, trial, style_label, description, role, ...
      header = false;
      if (f.size() < 5 || f[0] != "subject" || f[1] != "trial" || f[2] != "style_label" || f[4] != "role")
        return errorf("line %d: the header must start subject, trial, style_label, description, role", line);
      continue;
    }
    if (f.size() < 5) return errorf("line %d: %zu columns, want at least 5", line, f.size());
    if (!digits(f[0]) || !digits(f[1])) return errorf("line %d: subject and trial must be numbers, not %s, %s", line, quote(f[0]).c_str(), quote(f[1]).c_str());
    out->push_back({f[0], f[1], f[2], f[3], f[4]});
  }
  if (out->empty()) return Status::error("no trials listed");
  return Status();
}

bool cmu_paper_style(const CmuTrial& t) { return t.role == "train-walk" && t.label != "Singingintherainjump"; }

std::string cmu_style_name(const std::string& label) {
  static const std::map<std::string, std::string> words = {{"Elderlyman", "elderly-man"}, {"Painfulleftknee", "painful-left-knee"}};
  auto w = words.find(label);
  if (w != words.end()) return w->second;
  std::string s;
  for (size_t i = 0; i < label.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(label[i]);
    if (std::isupper(c) && i > 0) s += '-';
    s += static_cast<char>(std::tolower(c));
  }
  return s;
}

Status cmu_manifest_make(const std::vector<CmuTrial>& trials, const CmuManifestOptions& o, CmuManifest* out) {
  *out = CmuManifest();
  if (!(o.test_share >= 0 && o.test_share < 1)) return errorf("the test share %g is outside [0, 1)", o.test_share);
  std::string text;
  Skeleton canon;
  MG_TRY(skeleton_dir_canonical(o.skeleton_dir, &canon));
  // Every joint map of the folder, by name.
  std::vector<std::pair<std::string, JointMap>> maps;
  {
    std::error_code ec;
    std::vector<std::string> names;
    for (std::filesystem::directory_iterator it(o.skeleton_dir, ec), end; !ec && it != end; it.increment(ec))
      if (it->path().extension() == ".tsv" && it->path().stem() != "canonical") names.push_back(it->path().stem().string());
    if (ec) return Status::error("cannot read " + quote(o.skeleton_dir, 200) + ": " + ec.message());
    std::sort(names.begin(), names.end());
    for (const std::string& n : names) {
      maps.push_back({n, JointMap()});
      MG_TRY(skeleton_dir_map(o.skeleton_dir, n, canon, &maps.back().second));
    }
  }
  std::map<std::string, std::string> files;
  MG_TRY(find_bvh_files(o.dir, o.max_entries, &files));
  const std::string out_dir = o.out_dir.empty() ? o.dir : o.out_dir;
  for (const CmuTrial& t : trials) {
    if (!cmu_paper_style(t)) continue;
    const std::string id = t.subject + "_" + t.trial + " (" + t.label + ")";
    auto f = files.find(t.file_name());
    if (f == files.end()) {
      out->missing.push_back(id);
      continue;
    }
    Status st = file_read(f->second, &text, kMaxBvhBytes, bvh_check_start);
    Bvh bvh;
    if (st) st = bvh_parse(text, &bvh);
    if (!st) {
      out->refused.push_back(f->second + ": " + st.message());
      continue;
    }
    // The joint map whose every mapped joint the file has; a canonical joint
    // no map finds is named in the refusal.
    const std::pair<std::string, JointMap>* pick = nullptr;
    std::string lacking;
    for (const auto& m : maps) {
      std::string miss;
      for (int j = 0; j < canon.size(); ++j)
        if (m.second.source[j].empty() || bvh.find_joint(m.second.source[j]) < 0) miss += (miss.empty() ? "" : ", ") + canon.names[j];
      if (miss.empty()) {
        pick = &m;
        break;
      }
      if (lacking.empty() || miss.size() < lacking.size()) lacking = m.first + " lacks " + miss;
    }
    if (!pick) {
      out->refused.push_back(f->second + ": no joint map in " + o.skeleton_dir + " fits its joints (closest: " + lacking + ")");
      continue;
    }
    CmuManifest::Row r;
    r.trial = t;
    r.style = cmu_style_name(t.label);
    r.file = relative_to(f->second, out_dir);
    r.skeleton = pick->first;
    r.frames = bvh.num_frames;
    r.fps = bvh.frame_time > 0 ? 1 / bvh.frame_time : 0;
    r.first = 1;  // cgspeed's T-pose (a retarget without one loses a frame)
    r.cut = r.first + static_cast<int>(std::lround((r.frames - r.first) * (1 - o.test_share)));
    if (r.frames - r.first < 16) {
      out->refused.push_back(f->second + ": " + std::to_string(r.frames) + " frames, too short to walk");
      continue;
    }
    out->rows.push_back(r);
  }
  if (out->rows.empty())
    return Status::error("none of the paper's " + std::to_string(std::count_if(trials.begin(), trials.end(), cmu_paper_style)) +
                         " walking trials was found usable under " + quote(o.dir, 200) +
                         (out->refused.empty() ? std::string() : "; " + out->refused.front()));
  std::string& m = out->tsv;
  m = "# The paper's CMU walking styles (subjects 137 and 142), written by `mg data cmu-manifest`.\n"
      "# Each trial: frames [1, cut) train, [cut, end) test (frame 0 is cgspeed's T-pose). See data/cmu/SOURCE.md.\n"
      "file\tstyle\tskeleton\tsplit\tfirst\tlast\tsource_style\n";
  for (const CmuManifest::Row& r : out->rows) {
    const std::string src = "CMU " + r.trial.subject + "_" + r.trial.trial + " " + r.trial.label;
    m += r.file + "\t" + r.style + "\t" + r.skeleton + "\ttrain\t" + std::to_string(r.first) + "\t" + std::to_string(r.cut) + "\t" + src + "\n";
    if (r.cut < r.frames)
      m += r.file + "\t" + r.style + "\t" + r.skeleton + "\ttest\t" + std::to_string(r.cut) + "\t-\t" + src + "\n";
  }
  return Status();
}

std::string CmuManifest::report() const {
  std::string s = "| style | trial | skeleton | frames | fps | train s | test s |\n|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    char b[256];
    std::snprintf(b, sizeof b, "| %s | %s_%s | %s | %d | %.0f | %.1f | %.1f |\n", r.style.c_str(), r.trial.subject.c_str(), r.trial.trial.c_str(),
                  r.skeleton.c_str(), r.frames, r.fps, r.fps > 0 ? (r.cut - r.first) / r.fps : 0.0, r.fps > 0 ? (r.frames - r.cut) / r.fps : 0.0);
    s += b;
  }
  if (!missing.empty()) {
    s += "not found (" + std::to_string(missing.size()) + "):";
    for (const std::string& m : missing) s += " " + m;
    s += "\n";
  }
  for (const std::string& r : refused) s += "refused: " + r + "\n";
  return s;
}

}  // namespace mg
