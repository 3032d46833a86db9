#include "model_config.h"

#include <nlohmann/json.hpp>

namespace mg {

using json = nlohmann::json;

int ModelConfig::joint_axis(int level) const {
  int h = 3;
  for (int i = levels(); i > level; --i) h *= joint_up[i - 1];
  return h;
}

Status model_config_parse(const std::string& text, ModelConfig* out) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Status::error("model config is not a JSON object");
  ModelConfig c;
  auto get_int = [&](const char* k, int* v, int lo, int hi) -> Status {
    if (!j.contains(k)) return Status();
    if (!j[k].is_number_integer()) return errorf("model config '%s' must be an integer", k);
    long long x = j[k].get<long long>();
    if (x < lo || x > hi) return errorf("model config '%s' = %lld is outside [%d, %d]", k, x, lo, hi);
    *v = static_cast<int>(x);
    return Status();
  };
  auto get_list = [&](const char* k, std::vector<int>* v, int lo, int hi) -> Status {
    if (!j.contains(k)) return Status();
    if (!j[k].is_array() || j[k].empty() || j[k].size() > 8) return errorf("model config '%s' must be a list of 1 to 8 integers", k);
    v->clear();
    for (const json& e : j[k]) {
      if (!e.is_number_integer() || e.get<long long>() < lo || e.get<long long>() > hi)
        return errorf("model config '%s' entries must be integers in [%d, %d]", k, lo, hi);
      v->push_back(e.get<int>());
    }
    return Status();
  };
  if (j.contains("name")) {
    if (!j["name"].is_string()) return Status::error("model config 'name' must be a string");
    c.name = j["name"].get<std::string>();
  }
  MG_TRY(get_list("widths", &c.widths, 1, 1024));
  MG_TRY(get_list("joint_up", &c.joint_up, 1, 9));
  MG_TRY(get_int("kernel", &c.kernel, 1, 15));
  MG_TRY(get_int("style_dim", &c.style_dim, 1, 1024));
  MG_TRY(get_int("z_dim", &c.z_dim, 1, 1024));
  MG_TRY(get_int("embed_dim", &c.embed_dim, 1, 1024));
  MG_TRY(get_int("mlp_layers", &c.mlp_layers, 1, 8));
  MG_TRY(get_int("num_joints", &c.num_joints, 2, 256));
  MG_TRY(get_int("num_styles", &c.num_styles, 1, 1024));
  MG_TRY(get_int("window", &c.window, 8, 4096));
  if (j.contains("fps")) {
    if (!j["fps"].is_number() || !(j["fps"].get<double>() >= 1) || j["fps"].get<double>() > 240)
      return Status::error("model config 'fps' must be a number in [1, 240]");
    c.fps = j["fps"].get<double>();
  }
  if (j.contains("phase")) {
    if (!j["phase"].is_boolean()) return Status::error("model config 'phase' must be true or false");
    c.phase = j["phase"].get<bool>();
  }
  for (const char* k : {"leaky_slope", "norm_eps"}) {
    if (!j.contains(k)) continue;
    if (!j[k].is_number() || j[k].get<double>() < 0 || j[k].get<double>() > 1) return errorf("model config '%s' must be in [0, 1]", k);
    (std::string(k) == "leaky_slope" ? c.leaky_slope : c.norm_eps) = j[k].get<float>();
  }
  if (c.kernel % 2 == 0) return Status::error("model config 'kernel' must be odd");
  if (c.widths.size() < 2) return Status::error("model config 'widths' needs at least two levels");
  if (c.joint_up.size() != c.widths.size() - 1)
    return errorf("model config 'joint_up' has %zu entries; 'widths' implies %zu", c.joint_up.size(), c.widths.size() - 1);
  if (c.window % c.time_multiple() != 0) return errorf("model config 'window' must be a multiple of %d", c.time_multiple());
  if (c.joint_axis(0) > 243) return Status::error("model config 'joint_up' grows the joint axis beyond 243");
  *out = c;
  return Status();
}

std::string model_config_to_json(const ModelConfig& c) {
  json j = {{"name", c.name},           {"widths", c.widths},         {"joint_up", c.joint_up},   {"kernel", c.kernel},
            {"style_dim", c.style_dim}, {"z_dim", c.z_dim},           {"embed_dim", c.embed_dim}, {"mlp_layers", c.mlp_layers},
            {"num_joints", c.num_joints}, {"num_styles", c.num_styles}, {"window", c.window},      {"fps", c.fps},
            {"leaky_slope", c.leaky_slope}, {"norm_eps", c.norm_eps}};
  if (c.phase) j["phase"] = true;  // absent in models without it, so their files stay as they were
  return j.dump();
}

std::vector<TensorSpec> model_tensor_specs(const ModelConfig& c) {
  std::vector<TensorSpec> t;
  const int64_t W = c.style_dim, K = c.kernel;
  t.push_back({"mapping.embed.weight", {c.num_styles, c.embed_dim}});
  for (int i = 0; i < c.mlp_layers; ++i) {
    int64_t in = i == 0 ? c.embed_dim + c.z_dim : W;
    t.push_back({"mapping.fc" + std::to_string(i) + ".weight", {W, in}});
    t.push_back({"mapping.fc" + std::to_string(i) + ".bias", {W}});
  }
  auto adain = [&](const std::string& p, int64_t ch) {
    t.push_back({p + ".affine.weight", {2 * ch, W}});
    t.push_back({p + ".affine.bias", {2 * ch}});
  };
  const int n = c.levels();
  for (int i = 0; i <= n; ++i) {
    std::string p = "enc" + std::to_string(i);
    int64_t in = i == 0 ? c.input_channels() : c.widths[i - 1];
    t.push_back({p + ".conv.weight", {c.widths[i], in, 3, K}});
    t.push_back({p + ".conv.bias", {c.widths[i]}});
    adain(p, c.widths[i]);
  }
  for (int i = n; i >= 1; --i) {
    std::string u = "up" + std::to_string(i), d = "dec" + std::to_string(i);
    t.push_back({u + ".conv.weight", {c.widths[i], c.widths[i - 1], c.joint_up[i - 1], 4}});
    t.push_back({u + ".conv.bias", {c.widths[i - 1]}});
    adain(u, c.widths[i - 1]);
    t.push_back({d + ".conv.weight", {c.widths[i - 1], 2 * c.widths[i - 1], 3, K}});
    t.push_back({d + ".conv.bias", {c.widths[i - 1]}});
    adain(d, c.widths[i - 1]);
  }
  t.push_back({"out.weight", {c.out_channels(), c.widths[0], c.joint_axis(0), 1}});
  t.push_back({"out.bias", {c.out_channels()}});
  return t;
}

int64_t model_parameters(const ModelConfig& c) {
  int64_t n = 0;
  for (const TensorSpec& s : model_tensor_specs(c)) {
    int64_t k = 1;
    for (int64_t d : s.shape) k *= d;
    n += k;
  }
  return n;
}

static int64_t count_macs(const ModelConfig& c, int frames, bool executed) {
  const int n = c.levels();
  const int64_t K = c.kernel;
  int64_t macs = 0;
  for (int i = 0; i <= n; ++i) {
    int64_t T = frames >> i, in = i == 0 ? c.input_channels() : c.widths[i - 1];
    macs += 3 * T * c.widths[i] * in * 3 * K;
  }
  for (int i = n; i >= 1; --i) {
    int64_t Tin = frames >> i, Hin = c.joint_axis(i), Hout = c.joint_axis(i - 1), Tout = frames >> (i - 1);
    macs += Hin * Tin * c.widths[i] * c.widths[i - 1] * c.joint_up[i - 1] * 4;
    const int64_t skip_h = executed ? model_skip_rows(static_cast<int>(Hout)) : Hout;
    macs += (Hout + skip_h) * Tout * c.widths[i - 1] * c.widths[i - 1] * 3 * K;
  }
  macs += static_cast<int64_t>(frames) * c.out_channels() * c.widths[0] * c.joint_axis(0);
  return macs;
}

int64_t model_macs(const ModelConfig& c, int frames) { return count_macs(c, frames, false); }
int64_t model_macs_executed(const ModelConfig& c, int frames) { return count_macs(c, frames, true); }

}  // namespace mg
