#include "model_file.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "safetensors.h"

namespace mg {

using json = nlohmann::json;

int Model::style_index(const std::string& name) const {
  for (size_t i = 0; i < styles.size(); ++i) {
    const std::string& s = styles[i];
    if (s.size() != name.size()) continue;
    bool eq = true;
    for (size_t k = 0; k < s.size() && eq; ++k) eq = std::tolower(static_cast<unsigned char>(s[k])) == std::tolower(static_cast<unsigned char>(name[k]));
    if (eq) return static_cast<int>(i);
  }
  return -1;
}

namespace {

// A list of n numbers, each within +-max_abs (so finite as float too).
Status float_list(const json& j, size_t n, const char* what, std::vector<float>* out, double max_abs = 1e4) {
  if (!j.is_array() || j.size() != n) return errorf("metadata '%s' must be a list of %zu numbers", what, n);
  out->clear();
  for (const json& v : j) {
    if (!v.is_number() || !(std::fabs(v.get<double>()) <= max_abs))
      return errorf("metadata '%s' holds a non-number or a value beyond +-%g", what, max_abs);
    out->push_back(v.get<float>());
  }
  return Status();
}

}  // namespace

Status model_gait_parse(const std::string& text, int styles, std::vector<GaitStyle>* gait, double* exponent) {
  json g = json::parse(text, nullptr, false);
  if (!g.is_object() || !g.contains("exponent") || !g["exponent"].is_number()) return Status::error("metadata 'gait' must be an object with an 'exponent'");
  const double e = g["exponent"].get<double>();
  if (!(e >= 0 && e <= 2)) return Status::error("metadata gait 'exponent' must be in [0, 2]");
  std::vector<float> sp, ca, sd;
  MG_TRY(float_list(g.value("speed", json()), styles, "gait speed", &sp));
  MG_TRY(float_list(g.value("cadence", json()), styles, "gait cadence", &ca));
  MG_TRY(float_list(g.value("spread", json()), styles, "gait spread", &sd));
  std::vector<GaitStyle> out;
  for (int s = 0; s < styles; ++s) {
    if (!(sp[s] >= 0.1f && sp[s] <= 5) || !(ca[s] >= 0.2f && ca[s] <= 5) || !(sd[s] >= 0 && sd[s] <= 1))
      return errorf("metadata gait of style %d is out of range (speed %g m/s, cadence %g steps/s, spread %g)", s, sp[s], ca[s], sd[s]);
    out.push_back({sp[s], ca[s], sd[s]});
  }
  // Optional (models exported before them vary no take's lean or arm swing).
  if (g.contains("lean_sd") || g.contains("swing_sd")) {
    std::vector<float> lsd, wsd;
    MG_TRY(float_list(g.value("lean_sd", json()), styles, "gait lean_sd", &lsd));
    MG_TRY(float_list(g.value("swing_sd", json()), styles, "gait swing_sd", &wsd));
    for (int s = 0; s < styles; ++s) {
      if (!(lsd[s] >= 0 && lsd[s] <= 20) || !(wsd[s] >= 0 && wsd[s] <= 3))
        return errorf("metadata gait of style %d is out of range (lean_sd %g degrees, swing_sd %g)", s, lsd[s], wsd[s]);
      out[s].lean_sd = lsd[s];
      out[s].swing_sd = wsd[s];
    }
  }
  // Optional too: one number per style in [lo, hi].
  auto per_style = [&](const char* key, double lo, double hi, const char* unit, double GaitStyle::*field) -> Status {
    if (!g.contains(key)) return Status();
    std::vector<float> v;
    MG_TRY(float_list(g[key], styles, ("gait " + std::string(key)).c_str(), &v));
    for (int s = 0; s < styles; ++s) {
      if (!(v[s] >= lo && v[s] <= hi)) return errorf("metadata gait of style %d is out of range (%s %g%s)", s, key, v[s], unit);
      out[s].*field = v[s];
    }
    return Status();
  };
  MG_TRY(per_style("step_sd", 0, 0.5, "", &GaitStyle::step_sd));
  MG_TRY(per_style("swing_clear", 0, 0.2, " m", &GaitStyle::swing_clear));
  MG_TRY(per_style("swing_height", 0, 0.3, " m", &GaitStyle::swing_height));
  MG_TRY(per_style("ankle_floor", 0, 0.3, " m", &GaitStyle::ankle_floor));
  MG_TRY(per_style("accel_top", 0, 1000, " m/s^2", &GaitStyle::accel_top));
  MG_TRY(per_style("speed_top", 0, 10, " m/s", &GaitStyle::speed_top));
  MG_TRY(per_style("knee_exponent", 0, 1, "", &GaitStyle::knee_exponent));
  if (g.contains("stance")) {  // optional too: per style, 2 x kStanceBins shares
    const json& st = g["stance"];
    if (!st.is_array() || st.size() != static_cast<size_t>(styles)) return errorf("metadata gait 'stance' must be a list of %d lists", styles);
    for (int s = 0; s < styles; ++s) {
      std::vector<float> v;
      MG_TRY(float_list(st[s], 2 * kStanceBins, "gait stance", &v, 1.0));
      for (float x : v)
        if (!(x >= 0)) return errorf("metadata gait stance of style %d holds a share below 0", s);
      out[s].stance = std::move(v);
    }
  }
  *gait = std::move(out);
  *exponent = e;
  return Status();
}

std::string model_gait_format(const std::vector<GaitStyle>& gait, double exponent) {
  json sp = json::array(), ca = json::array(), sd = json::array(), lsd = json::array(), wsd = json::array(), ssd = json::array(), sc = json::array(), sh = json::array(), af = json::array(), ha = json::array(), vt = json::array(), ke = json::array(), st = json::array();
  bool stance = !gait.empty();
  for (const GaitStyle& g : gait) {
    sp.push_back(g.speed), ca.push_back(g.cadence), sd.push_back(g.spread);
    lsd.push_back(g.lean_sd), wsd.push_back(g.swing_sd), ssd.push_back(g.step_sd), sc.push_back(g.swing_clear), sh.push_back(g.swing_height), af.push_back(g.ankle_floor), ha.push_back(g.accel_top);
    vt.push_back(g.speed_top), ke.push_back(g.knee_exponent);
    st.push_back(g.stance);
    stance &= g.stance.size() == 2 * kStanceBins;
  }
  json j = {{"exponent", exponent}, {"speed", sp}, {"cadence", ca}, {"spread", sd}, {"lean_sd", lsd}, {"swing_sd", wsd}, {"step_sd", ssd}, {"swing_clear", sc}, {"swing_height", sh}, {"ankle_floor", af}, {"accel_top", ha}, {"speed_top", vt}, {"knee_exponent", ke}};
  if (stance) j["stance"] = st;
  return j.dump();
}

Status model_load(const uint8_t* bytes, size_t size, Model* out) {
  StFile f;
  MG_TRY(safetensors_parse(bytes, size, &f));
  auto meta = [&](const char* k, const std::string** v) -> Status {
    auto it = f.metadata.find(k);
    if (it == f.metadata.end()) return errorf("the weight file's metadata lacks '%s' (not a MotionGAN model?)", k);
    *v = &it->second;
    return Status();
  };
  const std::string *format = nullptr, *version = nullptr, *config = nullptr, *skel = nullptr, *styles = nullptr, *mean_w = nullptr,
                    *pmean = nullptr, *pstd = nullptr;
  MG_TRY(meta("format", &format));
  if (*format != kModelFormat) return errorf("the weight file's format is %s, not '%s'", quote(*format).c_str(), kModelFormat);
  MG_TRY(meta("version", &version));
  if (*version != std::to_string(kModelVersion))
    return errorf("the weight file is version %s; this build reads version %d", quote(*version, 16).c_str(), kModelVersion);
  MG_TRY(meta("config", &config));
  MG_TRY(meta("skeleton", &skel));
  MG_TRY(meta("styles", &styles));
  MG_TRY(meta("style_mean_w", &mean_w));
  MG_TRY(meta("pos_mean", &pmean));
  MG_TRY(meta("pos_std", &pstd));

  Model m;
  Status st = model_config_parse(*config, &m.config);
  if (!st) return Status::error("weight file: " + st.message());
  const ModelConfig& c = m.config;

  json sk = json::parse(*skel, nullptr, false);
  if (!sk.is_object()) return Status::error("metadata 'skeleton' is not a JSON object");
  for (const char* k : {"joints", "parents", "bone_lengths", "rest_dirs"})
    if (!sk.contains(k) || !sk[k].is_array() || sk[k].size() != static_cast<size_t>(c.num_joints))
      return errorf("metadata skeleton '%s' must list %d joints", k, c.num_joints);
  for (int j = 0; j < c.num_joints; ++j) {
    const json &n = sk["joints"][j], &p = sk["parents"][j], &l = sk["bone_lengths"][j], &d = sk["rest_dirs"][j];
    if (!n.is_string() || !p.is_number_integer() || !l.is_number() || !d.is_array() || d.size() != 3)
      return errorf("metadata skeleton joint %d is malformed", j);
    int parent = p.get<int>();
    if ((j == 0) != (parent == -1) || parent >= j) return errorf("metadata skeleton joint %d has parent %d; parents must come first", j, parent);
    double len = l.get<double>();
    if (!std::isfinite(len) || len < 0 || len > 10) return errorf("metadata skeleton bone %d has length %g m", j, len);
    Vec3 dir;
    double* dd[3] = {&dir.x, &dir.y, &dir.z};
    for (int k = 0; k < 3; ++k) {
      if (!d[k].is_number()) return errorf("metadata skeleton joint %d has a bad rest direction", j);
      *dd[k] = d[k].get<double>();
    }
    if (!std::isfinite(norm(dir)) || (j > 0 && norm(dir) < 1e-9)) return errorf("metadata skeleton joint %d has a bad rest direction", j);
    if (n.get<std::string>().empty() || n.get<std::string>().size() > 256) return errorf("metadata skeleton joint %d has an empty name or one over 256 bytes", j);
    m.skeleton.names.push_back(n.get<std::string>());
    m.skeleton.parents.push_back(parent);
    m.skeleton.bone_length.push_back(len);
    m.skeleton.rest_dir.push_back(j > 0 ? dir * (1.0 / norm(dir)) : Vec3{});
  }

  json sj = json::parse(*styles, nullptr, false);
  if (!sj.is_array() || sj.size() != static_cast<size_t>(c.num_styles)) return errorf("metadata 'styles' must list %d names", c.num_styles);
  for (const json& s : sj) {
    if (!s.is_string() || s.get<std::string>().empty() || s.get<std::string>().size() > 64)
      return Status::error("metadata 'styles' holds an empty or non-string name, or one over 64 bytes");
    m.styles.push_back(s.get<std::string>());
  }
  json wj = json::parse(*mean_w, nullptr, false);
  if (!wj.is_array() || wj.size() != static_cast<size_t>(c.num_styles)) return errorf("metadata 'style_mean_w' must have %d rows", c.num_styles);
  for (const json& row : wj) {
    std::vector<float> v;
    MG_TRY(float_list(row, c.style_dim, "style_mean_w", &v));
    m.style_mean_w.push_back(std::move(v));
  }
  MG_TRY(float_list(json::parse(*pmean, nullptr, false), c.out_channels(), "pos_mean", &m.pos_mean));
  MG_TRY(float_list(json::parse(*pstd, nullptr, false), c.out_channels(), "pos_std", &m.pos_std));
  for (float s : m.pos_std)
    if (!(s >= 1e-6f)) return Status::error("metadata 'pos_std' must be at least 1e-6");
  auto it = f.metadata.find("license");
  if (it != f.metadata.end()) m.license = it->second;
  it = f.metadata.find("iterations");
  if (it != f.metadata.end()) m.iterations = std::atoll(it->second.c_str());
  it = f.metadata.find("gait");
  if (it != f.metadata.end()) MG_TRY(model_gait_parse(it->second, c.num_styles, &m.gait, &m.gait_exponent));
  it = f.metadata.find("style_drift");
  if (it != f.metadata.end()) {
    const json v = json::parse(it->second, nullptr, false);
    if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= kMaxStyleDrift))
      return errorf("metadata 'style_drift' must be a number in [0, %g]", kMaxStyleDrift);
    m.style_drift = v.get<double>();
  }
  it = f.metadata.find("style_sources");
  if (it != f.metadata.end()) {
    json so = json::parse(it->second, nullptr, false);
    if (!so.is_array() || so.size() != static_cast<size_t>(c.num_styles)) return Status::error("metadata 'style_sources' must list one text per style");
    for (const json& t : so) {
      if (!t.is_string() || t.get_ref<const std::string&>().size() > kMaxStyleSourceBytes)
        return errorf("metadata 'style_sources' must hold texts of at most %zu bytes", kMaxStyleSourceBytes);
      m.style_sources.push_back(t.get<std::string>());
    }
  }
  if (c.phase && m.gait.empty()) return Status::error("the model has a phase input but no 'gait' metadata to drive it");

  std::vector<TensorSpec> specs = model_tensor_specs(c);
  if (f.tensors.size() != specs.size())
    return errorf("the weight file holds %zu tensors; config '%s' needs %zu", f.tensors.size(), c.name.c_str(), specs.size());
  for (const TensorSpec& s : specs) {
    const StTensor* t = f.find(s.name);
    if (!t) return errorf("the weight file lacks tensor '%s'", s.name.c_str());
    if (t->shape != s.shape) {
      std::string want, got;
      for (int64_t d : s.shape) want += (want.empty() ? "" : ", ") + std::to_string(d);
      for (int64_t d : t->shape) got += (got.empty() ? "" : ", ") + std::to_string(d);
      return errorf("tensor '%s' has shape [%s]; the config needs [%s]", s.name.c_str(), got.substr(0, 200).c_str(), want.c_str());
    }
    if (t->dtype != StDtype::F32 && t->dtype != StDtype::F16) return errorf("tensor '%s' is %s; weights must be F32 or F16", s.name.c_str(), st_dtype_name(t->dtype));
    if (t->dtype == StDtype::F16) m.f16 = true;
    std::vector<float> v;
    MG_TRY(safetensors_to_f32(f, *t, &v));
    for (float x : v)
      if (!std::isfinite(x)) return errorf("tensor '%s' holds a non-finite value", s.name.c_str());
    m.tensors[s.name] = std::move(v);
  }
  *out = std::move(m);
  return Status();
}

}  // namespace mg
