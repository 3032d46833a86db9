#include "dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "bvh.h"
#include "checked.h"
#include "io.h"
#include "safetensors.h"

namespace mg {

using json = nlohmann::json;

namespace {

bool parse_frame(const std::string& s, int* v) {
  if (s == "-" || s.empty()) return true;
  char* e = nullptr;
  long x = std::strtol(s.c_str(), &e, 10);
  if (*e || x < 0 || x > 100000000) return false;
  *v = static_cast<int>(x);
  return true;
}

}  // namespace

Status manifest_parse(const std::string& text, const std::string& dir, Manifest* out) {
  Manifest m;
  m.dir = dir;
  std::map<std::string, int> col;
  int n = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t e = text.find('\n', pos);
    std::string line = text.substr(pos, e == std::string::npos ? std::string::npos : e - pos);
    pos = e == std::string::npos ? text.size() + 1 : e + 1;
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f = split_tabs(line);
    if (col.empty()) {
      for (size_t i = 0; i < f.size(); ++i) col[f[i]] = static_cast<int>(i);
      for (const char* need : {"file", "style", "skeleton"})
        if (!col.count(need)) return errorf("manifest line %d: the header has no '%s' column", n, need);
      continue;
    }
    auto get = [&](const char* name) -> std::string {
      auto it = col.find(name);
      return it != col.end() && it->second < static_cast<int>(f.size()) ? f[it->second] : std::string();
    };
    ManifestRow r;
    r.line = n;
    r.file = path_join(dir, get("file"));
    r.style = get("style");
    r.skeleton = get("skeleton");
    r.source = get("source");
    if (r.source.empty()) {  // the folder the file is in
      const std::string folder = path_dirname(r.file);
      const size_t slash = folder.find_last_of('/');
      r.source = slash == std::string::npos ? folder : folder.substr(slash + 1);
    }
    r.source_style = get("source_style");
    if (get("file").empty() || r.style.empty() || r.skeleton.empty())
      return errorf("manifest line %d: file, style and skeleton must not be empty", n);
    std::string split = get("split");
    if (split == "test") r.test = true;
    else if (!split.empty() && split != "train") return errorf("manifest line %d: split must be 'train' or 'test', not '%s'", n, split.c_str());
    if (!parse_frame(get("first"), &r.first) || !parse_frame(get("last"), &r.last))
      return errorf("manifest line %d: first and last must be frame numbers or '-'", n);
    m.rows.push_back(std::move(r));
  }
  if (m.rows.empty()) return Status::error("the manifest lists no clips");
  *out = std::move(m);
  return Status();
}

Status manifest_load(const std::string& path, Manifest* out) {
  std::string text;
  MG_TRY(file_read(path, &text, kMaxTextBytes));
  Status st = manifest_parse(text, path_dirname(path), out);
  if (!st) return Status::error(path + ": " + st.message());
  return Status();
}

Status skeleton_dir_canonical(const std::string& dir, Skeleton* out) {
  std::string text;
  MG_TRY(file_read(path_join(dir, "canonical.tsv"), &text, kMaxConfigBytes));
  return skeleton_parse(text, out);
}

Status skeleton_dir_map(const std::string& dir, const std::string& name, const Skeleton& canon, JointMap* out) {
  std::string text, path = path_join(dir, name + ".tsv");
  MG_TRY(file_read(path, &text, kMaxConfigBytes));
  Status st = jointmap_parse(text, canon, out);
  if (!st) return Status::error(path + ": " + st.message());
  return Status();
}

Status dataset_build(const Manifest& m, const DatasetOptions& opt, DatasetBuild* out, const ProgressFn& progress) {
  if (!(opt.fps >= 1 && opt.fps <= 240)) return errorf("dataset frame rate %g is outside [1, 240] fps", opt.fps);
  std::string skel_dir = opt.skeleton_dir.empty() ? path_join(m.dir, "skeletons") : opt.skeleton_dir;
  std::string text;
  Skeleton canon;
  MG_TRY(skeleton_dir_canonical(skel_dir, &canon));
  std::map<std::string, JointMap> maps;
  std::vector<std::string> styles;
  for (const ManifestRow& r : m.rows)
    if (std::find(styles.begin(), styles.end(), r.style) == styles.end()) styles.push_back(r.style);
  std::sort(styles.begin(), styles.end());

  const int J = canon.size();
  // Every clip at the dataset's rate first; then, when they are retargeted,
  // onto the median bone lengths over clips.
  struct Loaded {
    const ManifestRow* row;
    Motion motion;
  };
  std::vector<Loaded> loaded;
  std::vector<std::vector<double>> lengths(J);
  long long total_frames = 0;
  for (size_t i = 0; i < m.rows.size(); ++i) {
    const ManifestRow& r = m.rows[i];
    if (progress) progress(static_cast<int>(i), static_cast<int>(m.rows.size()), r.file);
    if (!maps.count(r.skeleton)) MG_TRY(skeleton_dir_map(skel_dir, r.skeleton, canon, &maps[r.skeleton]));
    MG_TRY(file_read(r.file, &text, kMaxBvhBytes, bvh_check_start));
    Bvh bvh;
    Status st = bvh_parse(text, &bvh);
    if (!st) return Status::error(r.file + ": " + st.message());
    Motion mo;
    st = motion_from_bvh(bvh, canon, maps[r.skeleton], &mo, r.first, r.last);
    if (!st) return errorf("manifest line %d (%s): %s", r.line, r.file.c_str(), st.message().c_str());
    // Bounded before resampling: a long clip at a low source rate must not
    // become gigabytes at a high dataset rate.
    const double seconds = (mo.num_frames - 1) / mo.fps;
    if (seconds > opt.max_clip_seconds)
      return errorf("manifest line %d (%s): the clip is %.1f s long; clips of at most %g s are accepted (cut it with first/last)", r.line,
                    quote(r.file, 200).c_str(), seconds, opt.max_clip_seconds);
    const long long frames_after = static_cast<long long>(seconds * opt.fps) + 2;
    if (total_frames + frames_after > opt.max_frames)
      return errorf("manifest line %d: the dataset would pass %lld frames at %g fps; split the manifest", r.line, opt.max_frames, opt.fps);
    Motion rs = motion_resample(mo, mo.fps, opt.fps);
    if (rs.num_frames < 2) return errorf("%s: fewer than two frames at %g fps", r.file.c_str(), opt.fps);
    total_frames += rs.num_frames;
    std::vector<double> bl = motion_bone_lengths(rs, canon);
    for (int j = 0; j < J; ++j) lengths[j].push_back(bl[j]);
    loaded.push_back({&r, std::move(rs)});
  }
  if (progress) progress(static_cast<int>(m.rows.size()), static_cast<int>(m.rows.size()), "");
  for (int j = 0; j < J; ++j) {
    std::vector<double>& v = lengths[j];
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    canon.bone_length[j] = v[v.size() / 2];
  }
  const bool retarget = opt.retarget == Retarget::On || (opt.retarget == Retarget::Auto && maps.size() > 1);

  std::vector<float> positions, root;
  std::vector<int64_t> cstart, cframes, cstyle, ctest;
  std::vector<std::string> names, sources, source_styles;
  std::map<std::string, StyleSummary> sum;
  std::map<std::pair<std::string, std::string>, SourceSummary> by_source;
  for (Loaded& l : loaded) {
    const ManifestRow& r = *l.row;
    Motion& rs = l.motion;
    if (retarget) motion_retarget(canon, canon.bone_length, &rs);
    cstart.push_back(static_cast<int64_t>(root.size() / 3));
    cframes.push_back(rs.num_frames);
    cstyle.push_back(std::find(styles.begin(), styles.end(), r.style) - styles.begin());
    ctest.push_back(r.test ? 1 : 0);
    size_t slash = r.file.find_last_of('/');
    names.push_back(slash == std::string::npos ? r.file : r.file.substr(slash + 1));
    sources.push_back(r.source);
    source_styles.push_back(r.source_style.empty() ? r.style : r.source_style);
    for (int f = 0; f < rs.num_frames; ++f) {
      Vec3 h = rs.at(f, 0);
      root.insert(root.end(), {static_cast<float>(h.x), 0.f, static_cast<float>(h.z)});
      for (int j = 0; j < J; ++j) {
        Vec3 p = rs.at(f, j);
        positions.insert(positions.end(), {static_cast<float>(p.x - h.x), static_cast<float>(p.y), static_cast<float>(p.z - h.z)});
      }
    }
    const double secs = (rs.num_frames - 1) / opt.fps;
    StyleSummary& s = sum[r.style];
    s.style = r.style;
    (r.test ? s.test_clips : s.train_clips)++;
    s.frames += rs.num_frames;
    s.seconds += secs;
    SourceSummary& so = by_source[{r.style, r.source}];
    so.style = r.style;
    so.source = r.source;
    if (std::find(so.labels.begin(), so.labels.end(), source_styles.back()) == so.labels.end()) so.labels.push_back(source_styles.back());
    so.clips++;
    so.seconds += secs;
  }
  // Normalisation statistics over training frames.
  std::vector<double> mean(J * 3, 0.0), sq(J * 3, 0.0);
  long long count = 0;
  for (size_t c = 0; c < cstart.size(); ++c) {
    if (ctest[c]) continue;
    for (int64_t f = cstart[c]; f < cstart[c] + cframes[c]; ++f, ++count)
      for (int k = 0; k < J * 3; ++k) {
        double v = positions[static_cast<size_t>(f) * J * 3 + k];
        mean[k] += v;
        sq[k] += v * v;
      }
  }
  if (count == 0) return Status::error("the manifest has no training clips (all are marked test)");
  std::vector<float> fmean(J * 3), fstd(J * 3);
  for (int k = 0; k < J * 3; ++k) {
    double mu = mean[k] / count;
    fmean[k] = static_cast<float>(mu);
    fstd[k] = static_cast<float>(std::sqrt(std::max(sq[k] / count - mu * mu, 1e-8)));
  }

  StWriter w;
  const int64_t N = static_cast<int64_t>(root.size() / 3), C = static_cast<int64_t>(cstart.size());
  w.add_f32("positions", {N, J, 3}, positions.data());
  w.add_f32("root", {N, 3}, root.data());
  w.add_i64("clip_start", {C}, cstart.data());
  w.add_i64("clip_frames", {C}, cframes.data());
  w.add_i64("clip_style", {C}, cstyle.data());
  w.add_i64("clip_test", {C}, ctest.data());
  w.add_f32("pos_mean", {J * 3}, fmean.data());
  w.add_f32("pos_std", {J * 3}, fstd.data());
  json joints = canon.names, parents = canon.parents, bl = canon.bone_length, dirs = json::array();
  for (const Vec3& d : canon.rest_dir) dirs.push_back({d.x, d.y, d.z});
  w.metadata["format"] = "motiongan-dataset";
  w.metadata["version"] = "1";
  w.metadata["fps"] = std::to_string(opt.fps);
  w.metadata["joints"] = joints.dump();
  w.metadata["parents"] = parents.dump();
  w.metadata["bone_lengths"] = bl.dump();
  w.metadata["rest_dirs"] = dirs.dump();
  w.metadata["styles"] = json(styles).dump();
  w.metadata["clips"] = json(names).dump();
  w.metadata["clip_sources"] = json(sources).dump();
  w.metadata["clip_source_styles"] = json(source_styles).dump();
  w.metadata["retargeted"] = retarget ? "1" : "0";

  DatasetBuild b;
  b.bytes = w.serialize();
  b.clips = static_cast<int>(C);
  b.frames = N;
  for (const std::string& s : styles) b.summary.push_back(sum[s]);
  for (auto& kv : by_source) b.sources.push_back(kv.second);
  b.retargeted = retarget;
  *out = std::move(b);
  return Status();
}

Status dataset_parse(const std::string& bytes, Dataset* out) {
  StFile f;
  MG_TRY(safetensors_parse(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &f));
  auto meta = [&](const char* k) -> const std::string* {
    auto it = f.metadata.find(k);
    return it == f.metadata.end() ? nullptr : &it->second;
  };
  if (!meta("format") || *meta("format") != "motiongan-dataset") return Status::error("not a motiongan dataset file (metadata 'format')");
  if (!meta("version") || *meta("version") != "1") return Status::error("unsupported dataset version (this build reads version 1)");
  for (const char* k : {"fps", "joints", "parents", "bone_lengths", "rest_dirs", "styles", "clips"})
    if (!meta(k)) return errorf("dataset metadata lacks '%s'", k);
  Dataset d;
  json joints = json::parse(*meta("joints"), nullptr, false), parents = json::parse(*meta("parents"), nullptr, false);
  json bl = json::parse(*meta("bone_lengths"), nullptr, false), dirs = json::parse(*meta("rest_dirs"), nullptr, false);
  json styles = json::parse(*meta("styles"), nullptr, false), clips = json::parse(*meta("clips"), nullptr, false);
  auto is_arr = [](const json& j, size_t n) { return j.is_array() && (n == 0 || j.size() == n); };
  if (!is_arr(joints, 0) || joints.empty()) return Status::error("dataset metadata 'joints' is not a list");
  const size_t J = joints.size();
  if (!is_arr(parents, J) || !is_arr(bl, J) || !is_arr(dirs, J) || !is_arr(styles, 0) || !is_arr(clips, 0))
    return Status::error("dataset skeleton metadata is inconsistent");
  for (size_t j = 0; j < J; ++j) {
    if (!joints[j].is_string() || !parents[j].is_number_integer() || !bl[j].is_number() || !is_arr(dirs[j], 3))
      return errorf("dataset skeleton entry %zu is malformed", j);
    const long long p = parents[j].get<long long>();  // read wide: a huge value must not truncate into range
    if (p >= static_cast<long long>(j) || (j > 0 && p < 0) || (j == 0 && p != -1)) return errorf("dataset joint %zu has a bad parent", j);
    const double len = bl[j].get<double>();
    if (!(len >= 0 && len <= 10)) return errorf("dataset bone %zu has length %g m", j, len);
    for (int k = 0; k < 3; ++k)
      if (!dirs[j][k].is_number() || !(std::fabs(dirs[j][k].get<double>()) <= 1e3)) return errorf("dataset joint %zu has a bad rest direction", j);
    d.skeleton.names.push_back(joints[j].get<std::string>());
    d.skeleton.parents.push_back(static_cast<int>(p));
    d.skeleton.bone_length.push_back(bl[j].get<double>());
    d.skeleton.rest_dir.push_back({dirs[j][0].get<double>(), dirs[j][1].get<double>(), dirs[j][2].get<double>()});
  }
  for (const json& s : styles) {
    if (!s.is_string()) return Status::error("dataset style names must be strings");
    d.styles.push_back(s.get<std::string>());
  }
  {
    char* end = nullptr;
    const std::string& fs = *meta("fps");
    d.fps = std::strtod(fs.c_str(), &end);
    if (end == fs.c_str() || *end || !(d.fps >= 1 && d.fps <= 240)) return errorf("dataset metadata 'fps' is %s; expected a rate in [1, 240]", quote(fs).c_str());
  }
  const char* need[] = {"positions", "root", "clip_start", "clip_frames", "clip_style", "clip_test", "pos_mean", "pos_std"};
  for (const char* n : need)
    if (!f.find(n)) return errorf("dataset lacks tensor '%s'", n);
  const StTensor& tp = *f.find("positions");
  if (tp.shape.size() != 3 || tp.shape[1] != static_cast<int64_t>(J) || tp.shape[2] != 3) return Status::error("dataset 'positions' has the wrong shape");
  const int64_t N = tp.shape[0];
  const StTensor& tr = *f.find("root");
  if (tr.shape.size() != 2 || tr.shape[0] != N || tr.shape[1] != 3) return Status::error("dataset 'root' has the wrong shape");
  MG_TRY(safetensors_to_f32(f, tp, &d.positions));
  MG_TRY(safetensors_to_f32(f, tr, &d.root));
  MG_TRY(safetensors_to_f32(f, *f.find("pos_mean"), &d.pos_mean));
  MG_TRY(safetensors_to_f32(f, *f.find("pos_std"), &d.pos_std));
  if (d.pos_mean.size() != J * 3 || d.pos_std.size() != J * 3) return Status::error("dataset statistics have the wrong size");
  // The same bound the BVH reader sets (1e7 file units at a scale of at most 1 m per unit, far looser in practice).
  for (const std::vector<float>* v : {&d.positions, &d.root, &d.pos_mean})
    for (float x : *v)
      if (!(std::fabs(x) <= 1e7f)) return Status::error("dataset positions hold a non-finite or absurd value (beyond 1e7 m)");
  for (float s : d.pos_std)
    if (!(s > 0 && s <= 1e7f)) return Status::error("dataset 'pos_std' must be positive and finite");
  std::vector<int64_t> cs, cf, cy, ct;
  MG_TRY(safetensors_to_i64(f, *f.find("clip_start"), &cs));
  MG_TRY(safetensors_to_i64(f, *f.find("clip_frames"), &cf));
  MG_TRY(safetensors_to_i64(f, *f.find("clip_style"), &cy));
  MG_TRY(safetensors_to_i64(f, *f.find("clip_test"), &ct));
  if (cf.size() != cs.size() || cy.size() != cs.size() || ct.size() != cs.size() || clips.size() != cs.size())
    return Status::error("dataset clip tables disagree in length");
  for (size_t c = 0; c < cs.size(); ++c) {
    int64_t end = 0;
    if (cs[c] < 0 || cf[c] < 1 || cf[c] > INT32_MAX || !checked_add(cs[c], cf[c], &end) || end > N || cy[c] < 0 ||
        cy[c] >= static_cast<int64_t>(d.styles.size()) || !clips[c].is_string())
      return errorf("dataset clip %zu is out of range", c);
    d.clips.push_back({clips[c].get<std::string>(), static_cast<int>(cy[c]), ct[c] != 0, cs[c], static_cast<int>(cf[c]), "", ""});
  }
  // Optional (files from before sources were kept have none).
  if (meta("clip_sources") && meta("clip_source_styles")) {
    json so = json::parse(*meta("clip_sources"), nullptr, false), sl = json::parse(*meta("clip_source_styles"), nullptr, false);
    if (!is_arr(so, d.clips.size()) || !is_arr(sl, d.clips.size())) return Status::error("dataset metadata 'clip_sources' does not match the clips");
    for (size_t c = 0; c < d.clips.size(); ++c) {
      if (!so[c].is_string() || !sl[c].is_string()) return errorf("dataset clip %zu: its source is not text", c);
      d.clips[c].source = so[c].get<std::string>();
      d.clips[c].source_style = sl[c].get<std::string>();
    }
  }
  *out = std::move(d);
  return Status();
}

std::string dataset_summary_table(const std::vector<StyleSummary>& rows) {
  std::string s;
  char buf[256];
  std::snprintf(buf, sizeof buf, "| %-14s | %5s | %4s | %7s | %6s |\n|%s|%s|%s|%s|%s|\n", "style", "train", "test", "seconds", "frames",
                "----------------", "-------", "------", "---------", "--------");
  s += buf;
  StyleSummary tot;
  for (const StyleSummary& r : rows) {
    std::snprintf(buf, sizeof buf, "| %-14s | %5d | %4d | %7.1f | %6lld |\n", r.style.c_str(), r.train_clips, r.test_clips, r.seconds, r.frames);
    s += buf;
    tot.train_clips += r.train_clips;
    tot.test_clips += r.test_clips;
    tot.seconds += r.seconds;
    tot.frames += r.frames;
  }
  std::snprintf(buf, sizeof buf, "| %-14s | %5d | %4d | %7.1f | %6lld |\n", "total", tot.train_clips, tot.test_clips, tot.seconds, tot.frames);
  s += buf;
  return s;
}

std::string dataset_source_table(const std::vector<SourceSummary>& rows) {
  std::string s = "| style | source | labels there | clips | seconds |\n|---|---|---|---|---|\n";
  char buf[64];
  for (const SourceSummary& r : rows) {
    std::string labels;
    for (const std::string& l : r.labels) labels += (labels.empty() ? "" : ", ") + l;
    std::snprintf(buf, sizeof buf, " | %d | %.1f |\n", r.clips, r.seconds);
    s += "| " + r.style + " | " + r.source + " | " + labels + buf;
  }
  return s;
}

std::vector<std::string> dataset_style_sources(const Dataset& d) {
  std::vector<std::vector<std::pair<std::string, std::string>>> seen(d.styles.size());
  for (const Clip& c : d.clips) {
    if (c.source.empty()) continue;
    auto& v = seen[c.style];
    const std::pair<std::string, std::string> k{c.source, c.source_style};
    if (std::find(v.begin(), v.end(), k) == v.end()) v.push_back(k);
  }
  std::vector<std::string> out(d.styles.size());
  for (size_t s = 0; s < seen.size(); ++s)
    for (const auto& k : seen[s]) out[s] += (out[s].empty() ? "" : ", ") + k.first + " (" + k.second + ")";
  for (const std::string& o : out)
    if (!o.empty()) return out;
  return {};
}

}  // namespace mg
