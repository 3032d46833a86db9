// mg_wasm.cpp: the embind shim over the core for the web page. No logic of
// its own: every call forwards to shared/ and returns values or an error
// message (never throws or aborts across the boundary).
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <emscripten.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "bvh.h"
#include "curve.h"
#include "gemm.h"
#include "model_file.h"
#include "style.h"
#include "walk.h"

using emscripten::val;

namespace {

struct Engine {
  std::string bytes;
  mg::Model model;
  std::unique_ptr<mg::Walker> walker;
  mg::Walk walk;
  std::string error;
};
Engine g;

val fail(const mg::Status& st) {
  g.error = st.message();
  return val(false);
}

// load(Uint8Array) -> true, or false with lastError().
val load(const std::string& bytes) {
  g.bytes = bytes;
  g.walker.reset();
  mg::Status st = mg::model_load(reinterpret_cast<const uint8_t*>(g.bytes.data()), g.bytes.size(), &g.model);
  if (!st) return fail(st);
  g.walker.reset(new mg::Walker);
  if (!(st = g.walker->init(g.model, mg::Backend::Portable, 512))) return fail(st);
  return val(true);
}

std::string last_error() { return g.error; }

val styles() {
  val a = val::array();
  for (const std::string& s : g.model.styles) a.call<void>("push", s);
  return a;
}

// Mean w per style, for the page's PCA map.
val style_vectors() {
  val a = val::array();
  for (const auto& w : g.model.style_mean_w) a.call<void>("push", val::array(w.begin(), w.end()));
  return a;
}

// naturalSpeed(style text, seed, strength) -> the mix's natural speed in
// m/s, or -1 when the model stores none (or the text does not parse).
double natural_speed(const std::string& style, unsigned seed, double strength) {
  std::vector<float> mix;
  mg::GaitPlan plan;
  if (!g.walker || !mg::style_parse(g.model, style, &mix).ok() || !mg::style_gait(g.model, mix, seed, static_cast<float>(strength), &plan)) return -1;
  return plan.gait.speed;
}

// generate(path [x, z, ...], style text, speed (<= 0: the mix's natural
// speed), seed, strength, cleanup) -> frames or -1.
int generate(val path, const std::string& style, double speed, unsigned seed, double strength, bool cleanup) {
  if (!g.walker) return (g.error = "no model is loaded", -1);
  std::vector<double> xz = emscripten::vecFromJSArray<double>(path);
  std::vector<float> mix, w(g.model.config.style_dim);
  mg::Status st = mg::style_parse(g.model, style, &mix);
  if (!st) return (g.error = st.message(), -1);
  mg::WalkOptions wo;
  wo.foot_cleanup = cleanup;
  const bool natural = mg::style_gait(g.model, mix, seed, static_cast<float>(strength), &wo.gait);
  mg::CurveOptions co;
  co.speed = mg::style_walk_speed(speed, natural, wo.gait);
  co.fps = g.model.config.fps;
  co.max_points = 100000;
  mg::CurveSamples c;
  if (!(st = mg::curve_resample(xz.data(), xz.size() / 2, co, &c))) return (g.error = st.message(), -1);
  mg::style_w(g.walker->generator(), g.model, mix, seed, static_cast<float>(strength), w.data());
  if (!(st = g.walker->generate(c, w.data(), wo, &g.walk))) return (g.error = st.message(), -1);
  return g.walk.frames;
}

// Positions of the last walk: Float32Array view, frames x joints x 3 (copy it before the next call).
val positions() {
  static std::vector<float> f;
  f.resize(g.walk.positions.size() * 3);
  for (size_t i = 0; i < g.walk.positions.size(); ++i) {
    f[3 * i] = static_cast<float>(g.walk.positions[i].x);
    f[3 * i + 1] = static_cast<float>(g.walk.positions[i].y);
    f[3 * i + 2] = static_cast<float>(g.walk.positions[i].z);
  }
  return val(emscripten::typed_memory_view(f.size(), f.data()));
}

val parents() { return val::array(g.model.skeleton.parents.begin(), g.model.skeleton.parents.end()); }
val joints() {
  val a = val::array();
  for (const std::string& s : g.model.skeleton.names) a.call<void>("push", s);
  return a;
}
double fps() { return g.model.config.fps; }
std::string bvh(double out_fps) { return g.walker ? mg::bvh_write(mg::walk_to_bvh(g.walk, g.model.skeleton, out_fps)) : std::string(); }

// styleParse(text) -> weights per style, or null (lastError).
val style_parse(const std::string& text) {
  std::vector<float> w;
  mg::Status st = mg::style_parse(g.model, text, &w);
  if (!st) return (g.error = st.message(), val::null());
  return val::array(w.begin(), w.end());
}

// The raw network pass, for golden-vector tests: features [input rows][T], w -> [3J][T].
val forward(val features, int frames, val w) {
  if (!g.walker) return (g.error = "no model is loaded", val::null());
  std::vector<float> f = emscripten::vecFromJSArray<float>(features), wv = emscripten::vecFromJSArray<float>(w);
  if (f.size() != static_cast<size_t>(g.model.config.input_rows()) * frames || wv.size() != static_cast<size_t>(g.model.config.style_dim))
    return (g.error = "forward: features must be input rows x frames and w style_dim long", val::null());
  mg::Status st = g.walker->generator().forward(f.data(), frames, wv.data());
  if (!st) return (g.error = st.message(), val::null());
  const float* y = g.walker->generator().output();
  return val::array(y, y + static_cast<size_t>(g.model.config.out_channels()) * frames);
}

// benchBackends(frames, reps) -> {portable, eigen, macs: {portable, eigen}}:
// median ms of one network pass on a fixed input per backend, the two
// interleaved pass by pass so a load change hits both alike, and the MACs
// each executes (portable's Winograd layers fewer); null on failure.
val bench_backends(int frames, int reps) {
  if (!g.walker || reps < 1 || reps > 1000) return val::null();
  const mg::Backend bs[2] = {mg::Backend::Portable, mg::Backend::Eigen};
  mg::Generator gen[2];
  std::vector<double> t[2];
  std::vector<float> f(static_cast<size_t>(g.model.config.input_rows()) * frames, 0.9f), w = g.model.style_mean_w[0];
  for (int k = 0; k < 2; ++k)
    if (!gen[k].init(g.model, frames, bs[k]).ok()) return val::null();
  for (int i = 0; i <= reps; ++i)
    for (int k = 0; k < 2; ++k) {
      double a = emscripten_get_now();
      if (!gen[k].forward(f.data(), frames, w.data()).ok()) return val::null();
      if (i) t[k].push_back(emscripten_get_now() - a);  // pass 0 warms up
    }
  val o = val::object(), macs = val::object();
  for (int k = 0; k < 2; ++k) {
    std::sort(t[k].begin(), t[k].end());
    o.set(mg::backend_name(bs[k]), t[k][t[k].size() / 2]);
    macs.set(mg::backend_name(bs[k]), static_cast<double>(gen[k].macs_executed(frames)));
  }
  o.set("macs", macs);
  return o;
}
// benchGemm(M, N, K, reps) -> {portable, eigen}: median ms of one plain
// C = A B (row-major, M x K times K x N) through the portable kernel and
// through Eigen, interleaved: the kernels alone, without the layers around them.
val bench_gemm(int M, int N, int K, int reps) {
  if (M < 1 || N < 1 || K < 1 || static_cast<double>(M) * N * K > 1e9 || reps < 1 || reps > 1000) return val::null();
  std::vector<float> a(static_cast<size_t>(M) * K), b(static_cast<size_t>(K) * N + mg::kGemmSlack), c(static_cast<size_t>(M) * N);
  for (size_t i = 0; i < a.size(); ++i) a[i] = static_cast<float>((i * 7 % 13) - 6) * 0.1f;
  for (size_t i = 0; i < b.size(); ++i) b[i] = static_cast<float>((i * 5 % 11) - 5) * 0.1f;
  mg::PackedA pa;
  mg::gemm_pack_a(M, K, a.data(), &pa);
  std::vector<int> off(K);
  for (int k = 0; k < K; ++k) off[k] = k * N;
  std::vector<double> t[2];
  for (int i = 0; i <= reps; ++i)
    for (int k = 0; k < 2; ++k) {
      double s = emscripten_get_now();
      if (k == 0) mg::gemm_conv(pa, off.data(), b.data(), 0, 1, N, nullptr, mg::GemmOut{c.data(), static_cast<size_t>(N), 0});
      else mg::gemm_eigen(M, N, K, a.data(), b.data(), nullptr, c.data());
      if (i) t[k].push_back(emscripten_get_now() - s);
    }
  val o = val::object();
  for (int k = 0; k < 2; ++k) {
    std::sort(t[k].begin(), t[k].end());
    o.set(k == 0 ? "portable" : "eigen", t[k][t[k].size() / 2]);
  }
  return o;
}
// The model's config as JSON (widths, joint_up, kernel, ...).
std::string config_json() { return mg::model_config_to_json(g.model.config); }
// Frames of the network pass for a path of path_frames frames (one window).
int pass_frames(int path_frames) { return mg::walk_pass_frames(g.model.config, path_frames); }
// MACs one pass executes (see mg::model_macs_executed), for GFLOP/s.
double macs(int frames) { return static_cast<double>(mg::model_macs_executed(g.model.config, frames)); }

// URL state: decode -> object or null (lastError), encode(object) -> string.
val url_decode(const std::string& text) {
  mg::UrlState s;
  mg::Status st = mg::url_state_decode(text, &s);
  if (!st) return (g.error = st.message(), val::null());
  val o = val::object();
  o.set("model", s.model);
  o.set("path", val::array(s.path_xz.begin(), s.path_xz.end()));
  o.set("style", s.style);
  o.set("speed", s.speed);
  o.set("seed", s.seed);
  o.set("strength", s.strength);
  return o;
}

std::string url_encode(val o) {
  mg::UrlState s;
  s.model = o["model"].as<std::string>();
  s.path_xz = emscripten::vecFromJSArray<double>(o["path"]);
  s.style = o["style"].as<std::string>();
  s.speed = o["speed"].as<double>();
  s.seed = o["seed"].as<unsigned>();
  s.strength = o["strength"].as<double>();
  return mg::url_state_encode(s);
}

}  // namespace

EMSCRIPTEN_BINDINGS(mg) {
  emscripten::function("load", &load);
  emscripten::function("lastError", &last_error);
  emscripten::function("styles", &styles);
  emscripten::function("styleVectors", &style_vectors);
  emscripten::function("generate", &generate);
  emscripten::function("naturalSpeed", &natural_speed);
  emscripten::function("positions", &positions);
  emscripten::function("parents", &parents);
  emscripten::function("joints", &joints);
  emscripten::function("fps", &fps);
  emscripten::function("bvh", &bvh);
  emscripten::function("forward", &forward);
  emscripten::function("styleParse", &style_parse);
  emscripten::function("benchBackends", &bench_backends);
  emscripten::function("passFrames", &pass_frames);
  emscripten::function("benchGemm", &bench_gemm);
  emscripten::function("configJson", &config_json);
  emscripten::function("macs", &macs);
  emscripten::function("urlDecode", &url_decode);
  emscripten::function("urlEncode", &url_encode);
}
