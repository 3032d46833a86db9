#include "export.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "curve.h"
#include "gait.h"
#include "io.h"
#include "model_file.h"
#include "safetensors.h"

namespace mg {

using json = nlohmann::json;

namespace {

std::vector<float> to_vec(const torch::Tensor& t) {
  auto c = t.detach().contiguous().to(torch::kFloat);
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

// Path features of a fixed test curve: a quarter circle then an S, sampled
// as the core samples drawn paths; with the phase rows (a steady 1.8 steps/s)
// when the model has them.
torch::Tensor golden_features(int frames, int variant, bool phase_rows) {
  std::vector<double> xz;
  if (variant == 0) {
    for (int i = 0; i <= 8; ++i) xz.insert(xz.end(), {3 * std::sin(i * kPi / 16), 3 - 3 * std::cos(i * kPi / 16)});
  } else {
    for (int i = 0; i <= 20; ++i) xz.insert(xz.end(), {0.8 * std::sin(i * 0.6), i * 0.7});
  }
  CurveOptions co;
  co.speed = variant == 0 ? 1.2 : 1.5;
  CurveSamples c;
  curve_resample(xz.data(), xz.size() / 2, co, &c);
  std::vector<Vec3> p(frames);
  for (int t = 0; t < frames; ++t) p[t] = c.position[std::min(t, c.num_frames() - 1)];
  std::vector<double> h;
  path_headings(p.data(), frames, &h);
  std::vector<float> f(static_cast<size_t>(frames) * kPathFeatures);
  path_features(p.data(), h.data(), frames, f.data());
  auto path = torch::from_blob(f.data(), {1, frames, kPathFeatures}).transpose(1, 2).contiguous().clone();
  if (!phase_rows) return path;
  std::vector<double> speed(frames, co.speed), ph;
  gait_plan_phase(GaitStyle{co.speed, 1.8, 0}, 0.5, speed.data(), frames, co.fps, 0.25 * variant, &ph);
  std::vector<float> pf(static_cast<size_t>(frames) * kPhaseFeatures);
  gait_phase_features(ph.data(), frames, pf.data());
  auto rows = torch::from_blob(pf.data(), {1, frames, kPhaseFeatures}).transpose(1, 2).contiguous().clone();
  return torch::cat({path, rows}, 1);
}

}  // namespace

Status model_export_bytes(RunState& st, bool f16, int samples, std::string* weights, std::string* golden) {
  torch::NoGradGuard ng;
  st.g->eval();
  const ModelConfig& mc = st.cfg.model;
  std::vector<TensorSpec> specs = model_tensor_specs(mc);
  auto params = st.g->named_parameters(true);
  if (params.size() != specs.size())
    return errorf("the generator has %zu tensors but the tensor-name contract lists %zu", params.size(), specs.size());
  StWriter w;
  for (size_t i = 0; i < specs.size(); ++i) {
    const auto& p = params[i];
    if (p.key() != specs[i].name) return errorf("generator tensor %zu is '%s'; the contract says '%s'", i, p.key().c_str(), specs[i].name.c_str());
    if (p.value().sizes().vec() != specs[i].shape) return errorf("generator tensor '%s' has an unexpected shape", p.key().c_str());
    std::vector<float> v = to_vec(p.value());
    if (f16) w.add_f16(specs[i].name, specs[i].shape, v.data());
    else w.add_f32(specs[i].name, specs[i].shape, v.data());
  }
  // Mean w per style over many z (fixed seed: exports are reproducible).
  torch::manual_seed(12345);
  auto z = torch::randn({samples, mc.z_dim});
  json mean_w = json::array();
  for (int s = 0; s < mc.num_styles; ++s) {
    auto ws = st.g->mapping->forward(torch::full({samples}, s, torch::kLong), z).mean(0);
    mean_w.push_back(to_vec(ws));
  }
  json dirs = json::array();
  for (const Vec3& d : st.skeleton.rest_dir) dirs.push_back({d.x, d.y, d.z});
  json skel = {{"joints", st.skeleton.names}, {"parents", st.skeleton.parents}, {"bone_lengths", st.skeleton.bone_length}, {"rest_dirs", dirs}};
  w.metadata["format"] = "motiongan-model";
  w.metadata["version"] = "1";
  w.metadata["config"] = model_config_to_json(mc);
  w.metadata["skeleton"] = skel.dump();
  w.metadata["styles"] = json(st.styles).dump();
  w.metadata["style_mean_w"] = mean_w.dump();
  w.metadata["pos_mean"] = json(to_vec(st.pos_mean)).dump();
  w.metadata["pos_std"] = json(to_vec(st.pos_std)).dump();
  w.metadata["license"] = st.cfg.train.license;
  w.metadata["iterations"] = std::to_string(st.iter);
  if (!st.gait.empty()) w.metadata["gait"] = model_gait_format(st.gait, st.gait_exponent);
  if (!st.style_sources.empty()) w.metadata["style_sources"] = json(st.style_sources).dump();
  w.metadata["producer"] = "motiongan-cpp mg export";
  *weights = w.serialize();

  // Golden vectors from the F32 weights held by the trainer.
  StWriter g;
  const int T0 = mc.time_multiple() * std::max(2, 64 / mc.time_multiple()), T1 = mc.time_multiple() * ((152 + mc.time_multiple() - 1) / mc.time_multiple());
  torch::manual_seed(777);
  auto z0 = torch::randn({1, mc.z_dim});
  auto style0 = torch::zeros({1}, torch::kLong);
  auto w0 = st.g->mapping->forward(style0, z0);
  auto f0 = golden_features(T0, 0, mc.phase);
  auto y0 = st.g->forward(f0, w0);
  auto w1 = torch::tensor(mean_w[std::min(1, mc.num_styles - 1)].get<std::vector<float>>()).view({1, -1});
  auto f1 = golden_features(T1, 1, mc.phase);
  auto y1 = st.g->forward(f1, w1);
  auto add = [&](const std::string& n, const torch::Tensor& t) {
    std::vector<float> v = to_vec(t);
    g.add_f32(n, t.sizes().vec(), v.data());
  };
  add("case0.z", z0);
  add("case0.w", w0);
  add("case0.features", f0);
  add("case0.output", y0);
  add("case1.w", w1);
  add("case1.features", f1);
  add("case1.output", y1);
  std::vector<int64_t> s0 = {0};
  g.add_i64("case0.style", {1}, s0.data());
  g.metadata["format"] = "motiongan-golden";
  g.metadata["version"] = "1";
  *golden = g.serialize();
  return Status();
}

Status model_export(const ExportOptions& o) {
  RunState st;
  MG_TRY(run_load(o.run_dir, &st));
  std::string weights, golden;
  try {
    MG_TRY(model_export_bytes(st, o.f16, o.mean_w_samples, &weights, &golden));
  } catch (const c10::Error& e) {
    return errorf("export failed: %s", e.what_without_backtrace());
  }
  MG_TRY(file_write_atomic(o.out, weights));
  std::string gpath = o.golden;
  if (gpath.empty()) {
    gpath = o.out;
    const std::string ext = ".safetensors";
    if (gpath.size() > ext.size() && gpath.compare(gpath.size() - ext.size(), ext.size(), ext) == 0) gpath.resize(gpath.size() - ext.size());
    gpath += ".golden.safetensors";
  }
  MG_TRY(file_write_atomic(gpath, golden));
  std::fprintf(stderr, "export: %s (%s, %.2f MB, %lld iterations) and %s\n", o.out.c_str(), o.f16 ? "F16" : "F32", weights.size() / 1e6,
               st.iter, gpath.c_str());
  return Status();
}

Status model_gait_restamp(const GaitRestampOptions& o) {
  std::string bytes, text;
  MG_TRY(file_read_safetensors(o.data_path, &bytes, kMaxDatasetBytes));
  Dataset data;
  Status ds = dataset_parse(bytes, &data);
  if (!ds) return Status::error(o.data_path + ": " + ds.message());
  RunConfig rc;
  if (!o.config_path.empty()) {
    MG_TRY(file_read(o.config_path, &text, kMaxConfigBytes));
    MG_TRY(run_config_parse(text, &rc));
  }
  TrainConfig captured = rc.train;  // every take at its captured rate, as train does
  captured.speed_factors = {1.0};
  const int window = 2 * rc.model.time_multiple();
  std::vector<GaitStyle> gait;
  double exponent = 0.5;
  Model m;
  std::string mb;
  if (!o.model_in.empty()) {
    MG_TRY(file_read_safetensors(o.model_in, &mb, kMaxModelBytes));
    MG_TRY(model_load(reinterpret_cast<const uint8_t*>(mb.data()), mb.size(), &m));
    if (m.styles != data.styles)
      return errorf("%s's styles are not the dataset's (%zu and %zu styles, or another order)", o.model_in.c_str(), m.styles.size(), data.styles.size());
  }
  TrainData takes = train_data_build(data, captured, window, false);
  // A trained model keeps the speeds and cadences its phase input was trained with.
  if (!m.gait.empty()) {
    gait = m.gait;
    exponent = m.gait_exponent;
  } else {
    train_gait_stats(takes, static_cast<int>(data.styles.size()), data.fps, &gait, &exponent);
  }
  if (rc.model.phase) train_stance_set(train_stance_table(takes, data.skeleton, data.fps, static_cast<int>(data.styles.size())), &gait);
  train_data_add_test(data, captured, window, &takes);
  train_take_spreads(takes, data.skeleton, data.fps, train_top_factor(rc.train), &gait);
  std::printf("gait of %s%s%s: cadence ~ speed^%.2f\n", o.data_path.c_str(), m.gait.empty() ? "" : " (speed, cadence as in ",
              m.gait.empty() ? "" : (o.model_in + ")").c_str(), exponent);
  if (!gait.empty()) std::printf("knee range ~ speed^%.2f past the fastest seen (top m/s)\n", gait[0].knee_exponent);
  std::printf("%-16s %8s %9s %8s %9s %9s %8s %9s %9s %9s %11s %6s\n", "style", "speed", "cadence", "cad sd", "lean sd", "swing sd", "step sd", "clear cm", "swing cm", "ankle cm", "accel m/s2", "top");
  for (size_t s = 0; s < gait.size(); ++s)
    std::printf("%-16s %8.2f %9.2f %8.3f %9.2f %9.3f %8.3f %9.1f %9.1f %9.1f %11.1f %6.2f\n", data.styles[s].c_str(), gait[s].speed, gait[s].cadence, gait[s].spread, gait[s].lean_sd,
                gait[s].swing_sd, gait[s].step_sd, 100 * gait[s].swing_clear, 100 * gait[s].swing_height, 100 * gait[s].ankle_floor, gait[s].accel_top, gait[s].speed_top);
  if (o.model_in.empty()) return Status();
  StFile f;
  MG_TRY(safetensors_parse(reinterpret_cast<const uint8_t*>(mb.data()), mb.size(), &f));
  StWriter w;
  w.metadata = f.metadata;
  w.metadata["gait"] = model_gait_format(gait, exponent);
  if (o.drift >= 0) w.metadata["style_drift"] = json(o.drift).dump();
  for (const StTensor& t : f.tensors) w.add(t.name, t.dtype, t.shape, f.data + t.begin, t.end - t.begin);
  const std::string bytes_out = w.serialize();
  Model check;  // never leave a file the core refuses
  MG_TRY(model_load(reinterpret_cast<const uint8_t*>(bytes_out.data()), bytes_out.size(), &check));
  MG_TRY(file_write_atomic(o.out, bytes_out));
  std::fprintf(stderr, "data gait: %s with the gait of %s -> %s\n", o.model_in.c_str(), o.data_path.c_str(), o.out.c_str());
  return Status();
}

}  // namespace mg
