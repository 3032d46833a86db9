// mg_wasm.cpp: the embind shim over the core for the web page. No logic of
// its own: every call forwards to shared/ and returns values or an error
// message (never throws or aborts across the boundary).
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <emscripten.h>

#include <algorithm>
#include <cmath>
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
  mg::WalkFrames shown;    // the walk at kShowFps: what the page plays and the BVH holds
  mg::TakeVariation take;  // the last walk's (style_take of its seed)
  std::string error;
};
Engine g;
// The page's frame rate: the export's frames (walk_resample's cleanup runs on
// them), not the generated ones.
constexpr double kShowFps = 30;

val fail(const mg::Status& st) {
  g.error = st.message();
  return val(false);
}

// Arguments arrive as JS values and are checked here: a throw from C++
// (bad_alloc, length_error) would cross into JS as a bare number and leak
// the exception (catching is disabled in this build), so nothing that can
// throw is reached with an unchecked size.
bool arg_error(const char* fn, const char* what) {
  g.error = std::string(fn) + ": " + what;
  return false;
}
bool num_arg(const char* fn, const val& v, double lo, double hi, const char* what, double* out) {
  if (!v.isNumber()) return arg_error(fn, what);
  const double x = v.as<double>();
  if (!(x >= lo && x <= hi)) return arg_error(fn, what);
  *out = x;
  return true;
}
bool whole_arg(const char* fn, const val& v, double lo, double hi, const char* what, double* out) {
  return num_arg(fn, v, lo, hi, what, out) && (*out == std::floor(*out) || arg_error(fn, what));
}
bool int_arg(const char* fn, const val& v, double lo, double hi, const char* what, int* out) {
  double x;
  if (!whole_arg(fn, v, lo, hi, what, &x)) return false;
  *out = static_cast<int>(x);
  return true;
}
bool str_arg(const char* fn, const val& v, size_t max, const char* what, std::string* out) {
  if (!v.isString() || v["length"].as<double>() > static_cast<double>(max)) return arg_error(fn, what);
  *out = v.as<std::string>();
  return true;
}
// An Array (or typed array) of at most max finite numbers.
bool nums_arg(const char* fn, const val& v, size_t max, const char* what, std::vector<double>* out) {
  const bool typed = !v.isNull() && !v.isUndefined() && val::global("ArrayBuffer").call<bool>("isView", v);
  if (!(v.isArray() || typed) || !v["length"].isNumber() || v["length"].as<double>() > static_cast<double>(max)) return arg_error(fn, what);
  *out = emscripten::convertJSArrayToNumberVector<double>(v);
  for (double x : *out)
    if (!std::isfinite(x)) return arg_error(fn, what);
  return true;
}
bool model_loaded(const char* fn) { return g.walker ? true : arg_error(fn, "no model is loaded"); }

// load(Uint8Array or string of bytes) -> true, or false with lastError().
val load(val bytes) {
  const bool typed = bytes.instanceof(val::global("Uint8Array"));
  if (!typed && !bytes.isString()) return fail(mg::Status::error("load: expected the model file's bytes (a Uint8Array)"));
  if (bytes["length"].as<double>() > 256.0 * (1 << 20)) return fail(mg::Status::error("load: a model file is at most 256 MiB"));
  g.bytes = bytes.as<std::string>();
  g.walker.reset();
  g.walk = mg::Walk();
  g.shown = mg::WalkFrames();
  mg::Status st = mg::model_load(reinterpret_cast<const uint8_t*>(g.bytes.data()), g.bytes.size(), &g.model);
  if (!st) return fail(st);
  g.walker.reset(new mg::Walker);
  if (!(st = g.walker->init(g.model, mg::Backend::Portable, 512))) {
    g.walker.reset();
    return fail(st);
  }
  return val(true);
}

std::string last_error() { return g.error; }

val styles() {
  val a = val::array();
  for (const std::string& s : g.model.styles) a.call<void>("push", s);
  return a;
}

// modelInfo() -> {name, license, sources: each style's datasets (empty when the file stores none)}.
val model_info() {
  if (!model_loaded("modelInfo")) return val::null();
  val o = val::object(), src = val::array();
  for (const std::string& s : g.model.style_sources) src.call<void>("push", s);
  o.set("name", g.model.config.name);
  o.set("license", g.model.license);
  o.set("sources", src);
  return o;
}

// Mean w per style, for the page's PCA map.
val style_vectors() {
  val a = val::array();
  for (const auto& w : g.model.style_mean_w) a.call<void>("push", val::array(w.begin(), w.end()));
  return a;
}

// naturalSpeed(style text, seed, strength) -> the mix's natural speed in
// m/s, or -1 when the model stores none (or an argument is bad: lastError).
double natural_speed(val style_v, val seed_v, val strength_v) {
  std::string style;
  double seed, strength;
  if (!model_loaded("naturalSpeed") || !str_arg("naturalSpeed", style_v, 4096, "style must be a string of at most 4096 characters", &style) ||
      !whole_arg("naturalSpeed", seed_v, 0, 4294967295.0, "seed must be a whole number in [0, 2^32)", &seed) ||
      !num_arg("naturalSpeed", strength_v, -3, 3, "strength must be a number in [-3, 3]", &strength))
    return -1;
  mg::StyleSpec spec;
  mg::GaitPlan plan;
  mg::Status st = mg::style_spec_parse(g.model, style, &spec);
  if (!st) return (g.error = st.message(), -1);
  if (!mg::style_gait(g.model, spec, static_cast<uint32_t>(seed), static_cast<float>(strength), &plan)) return -1;
  return plan.gait.speed;
}

// generate(path [x, z, ...], style text, speed (<= 0: the mix's natural
// speed), seed, strength, cleanup) -> frames at showFps(), or -1 with lastError().
int generate(val path_v, val style_v, val speed_v, val seed_v, val strength_v, val cleanup_v) {
  constexpr size_t kMaxPoints = 100000;
  std::vector<double> xz;
  std::string style;
  double speed, seed, strength;
  if (!model_loaded("generate") || !nums_arg("generate", path_v, 2 * kMaxPoints, "path must be an array of at most 100000 finite [x, z] pairs", &xz) ||
      !str_arg("generate", style_v, 4096, "style must be a string of at most 4096 characters", &style) ||
      !num_arg("generate", speed_v, -1e9, 5, "speed must be a number <= 5 (m/s; 0 or less: natural speed)", &speed) ||
      !whole_arg("generate", seed_v, 0, 4294967295.0, "seed must be a whole number in [0, 2^32)", &seed) ||
      !num_arg("generate", strength_v, -3, 3, "strength must be a number in [-3, 3]", &strength))
    return -1;
  if (speed > 0 && speed < 0.2) return (arg_error("generate", "speed must be at least 0.2 m/s (or 0 for the natural speed)"), -1);
  const bool cleanup = cleanup_v.isUndefined() ? true : cleanup_v.as<bool>();
  mg::StyleSpec spec;
  mg::Status st = mg::style_spec_parse(g.model, style, &spec);
  if (!st) return (g.error = st.message(), -1);
  mg::WalkOptions wo;
  wo.foot_cleanup = cleanup;
  const uint32_t sd = static_cast<uint32_t>(seed);
  const bool natural = mg::style_gait(g.model, spec, sd, static_cast<float>(strength), &wo.gait);
  mg::CurveOptions co;
  co.speed = mg::style_walk_speed(speed, natural, wo.gait);
  co.fps = g.model.config.fps;
  co.max_points = kMaxPoints;
  mg::CurveSamples c;
  if (!(st = mg::curve_resample(xz.data(), xz.size() / 2, co, &c))) return (g.error = st.message(), -1);
  std::vector<float> w;
  mg::style_walk(g.walker->generator(), g.model, spec, sd, static_cast<float>(strength), c.num_frames(), &w, &wo);
  g.shown = mg::WalkFrames();
  if (!(st = g.walker->generate(c, w.data(), wo, &g.walk)) || !(st = mg::walk_resample(g.walk, g.model.skeleton, kShowFps, &g.shown)))
    return (g.error = st.message(), -1);
  g.take = wo.take;
  return g.shown.frames;
}

// The last walk's take and how it walked: {lean: degrees forward, swing: arm
// swing gain, held: the arm swing as walked where its hands were held to the
// fastest real take's acceleration, else 0 (0, 1 and 0 for seed 0); knee: how
// much further than the network's its swinging knees bent, walked faster than
// the style was trained up to (1: not)}.
val last_take() {
  val o = val::object();
  o.set("lean", g.take.lean);
  o.set("swing", g.take.swing_gain);
  o.set("held", g.walk.swing_held);
  o.set("knee", g.walk.knee_gain);
  return o;
}

// Positions of the last walk at showFps(): Float32Array view, frames x joints x 3 (copy it before the next call).
val positions() {
  static std::vector<float> f;
  const std::vector<mg::Vec3>& p = g.shown.positions;
  f.resize(p.size() * 3);
  for (size_t i = 0; i < p.size(); ++i) {
    f[3 * i] = static_cast<float>(p[i].x);
    f[3 * i + 1] = static_cast<float>(p[i].y);
    f[3 * i + 2] = static_cast<float>(p[i].z);
  }
  return val(emscripten::typed_memory_view(f.size(), f.data()));
}

// The path's spline (the curve a walk follows), densely: Float32Array x, z, x, z ...; null on a bad path.
val spline(val path_v) {
  std::vector<double> xz;
  if (!nums_arg("spline", path_v, 200000, "path must be an array of at most 100000 finite [x, z] pairs", &xz)) return val::null();
  std::vector<mg::Vec3> pts;
  mg::Status st = mg::curve_polyline(xz.data(), xz.size() / 2, mg::CurveOptions(), &pts);
  if (!st) return (fail(st), val::null());
  static std::vector<float> f;
  f.resize(pts.size() * 2);
  for (size_t i = 0; i < pts.size(); ++i) {
    f[2 * i] = static_cast<float>(pts[i].x);
    f[2 * i + 1] = static_cast<float>(pts[i].z);
  }
  return val(emscripten::typed_memory_view(f.size(), f.data()));
}

// Planted feet of the last walk at showFps(): Uint8Array view, frames x 2 (left, right), 1 where the cleanup locked the foot.
val contacts() { return val(emscripten::typed_memory_view(g.shown.contact.size(), g.shown.contact.data())); }

val parents() { return val::array(g.model.skeleton.parents.begin(), g.model.skeleton.parents.end()); }
val joints() {
  val a = val::array();
  for (const std::string& s : g.model.skeleton.names) a.call<void>("push", s);
  return a;
}
double fps() { return g.model.config.fps; }  // the model's generated rate (passFrames, forward)
double show_fps() { return kShowFps; }

// bvh(fps) -> the last walk as BVH text at fps (1 to 240), or null (lastError).
val bvh(val fps_v) {
  double out_fps;
  if (!model_loaded("bvh") || !num_arg("bvh", fps_v, mg::kMinOutputFps, mg::kMaxOutputFps, "fps must be a number in [1, 240]", &out_fps))
    return val::null();
  if (g.shown.frames < 1) return (arg_error("bvh", "there is no walk yet: call generate first"), val::null());
  if (out_fps == g.shown.fps) return val(mg::bvh_write(mg::walk_frames_to_bvh(g.shown, g.model.skeleton)));
  mg::Bvh b;
  mg::Status st = mg::walk_to_bvh(g.walk, g.model.skeleton, out_fps, &b);
  if (!st) return (g.error = st.message(), val::null());
  return val(mg::bvh_write(b));
}

// styleParse(text) -> {coarse: weights per style, fine: weights per style or
// null (no layer mix), split: the fine layers are the levels below it (0:
// none), levels: the model's, text and fineText: canonical}, or
// null (lastError). Text: see style.h.
val style_parse(val text_v) {
  std::string text;
  if (!model_loaded("styleParse") || !str_arg("styleParse", text_v, 4096, "the style must be a string of at most 4096 characters", &text)) return val::null();
  mg::StyleSpec spec;
  mg::Status st = mg::style_spec_parse(g.model, text, &spec);
  if (!st) return (g.error = st.message(), val::null());
  val o = val::object();
  o.set("coarse", val::array(spec.coarse.begin(), spec.coarse.end()));
  o.set("fine", spec.layered() ? val::array(spec.fine.begin(), spec.fine.end()) : val::null());
  o.set("split", spec.split);
  o.set("levels", g.model.config.levels());
  o.set("text", mg::style_spec_format(g.model, spec));
  o.set("fineText", mg::style_format(g.model, spec.fine));
  return o;
}

// Frames a network pass can take: a multiple of the model's time multiple, at most 4096 here.
bool pass_frames_arg(const char* fn, const val& v, int* frames) {
  const int mul = g.model.config.time_multiple();
  if (!int_arg(fn, v, 2 * mul, 4096, "frames must be a whole number of frames in [2 x, 4096] for the model's time multiple x", frames) ||
      *frames % mul != 0)
    return arg_error(fn, "frames must be a multiple of the model's time multiple, at most 4096");
  return true;
}

// The raw network pass, for golden-vector tests: features [input rows][T], w -> [3J][T].
val forward(val features_v, val frames_v, val w_v) {
  int frames = 0;
  std::vector<double> fd, wd;
  const size_t rows = static_cast<size_t>(g.model.config.input_rows());
  if (!model_loaded("forward") || !pass_frames_arg("forward", frames_v, &frames) ||
      !nums_arg("forward", features_v, rows * 4096, "features must be an array of input rows x frames numbers", &fd) ||
      !nums_arg("forward", w_v, 1024, "w must be an array of style_dim numbers", &wd))
    return val::null();
  if (fd.size() != rows * frames || wd.size() != static_cast<size_t>(g.model.config.style_dim))
    return (arg_error("forward", "features must be input rows x frames and w style_dim long"), val::null());
  std::vector<float> f(fd.begin(), fd.end()), wv(wd.begin(), wd.end());
  mg::Status st = g.walker->generator().forward(f.data(), frames, wv.data());
  if (!st) return (g.error = st.message(), val::null());
  const float* y = g.walker->generator().output();
  return val::array(y, y + static_cast<size_t>(g.model.config.out_channels()) * frames);
}

// benchBackends(frames, reps) -> {portable, eigen, macs: {portable, eigen}}:
// median ms of one network pass on a fixed input per backend, the two
// interleaved pass by pass so a load change hits both alike, and the MACs
// each executes (portable's Winograd layers fewer); null on failure.
val bench_backends(val frames_v, val reps_v) {
  int frames = 0, reps = 0;
  if (!model_loaded("benchBackends") || !pass_frames_arg("benchBackends", frames_v, &frames) ||
      !int_arg("benchBackends", reps_v, 1, 1000, "reps must be a whole number in [1, 1000]", &reps))
    return val::null();
  const mg::Backend bs[2] = {mg::Backend::Portable, mg::Backend::Eigen};
  mg::Generator gen[2];
  std::vector<double> t[2];
  std::vector<float> f(static_cast<size_t>(g.model.config.input_rows()) * frames, 0.9f), w = g.model.style_mean_w[0];
  for (int k = 0; k < 2; ++k) {
    mg::Status st = gen[k].init(g.model, frames, bs[k]);
    if (!st) return (g.error = st.message(), val::null());
  }
  for (int i = 0; i <= reps; ++i)
    for (int k = 0; k < 2; ++k) {
      double a = emscripten_get_now();
      mg::Status st = gen[k].forward(f.data(), frames, w.data());
      if (!st) return (g.error = st.message(), val::null());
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
val bench_gemm(val m_v, val n_v, val k_v, val reps_v) {
  int M = 0, N = 0, K = 0, reps = 0;
  const char* dims = "M, N and K must be whole numbers in [1, 65536] with M N K at most 1e9";
  if (!int_arg("benchGemm", m_v, 1, 65536, dims, &M) || !int_arg("benchGemm", n_v, 1, 65536, dims, &N) ||
      !int_arg("benchGemm", k_v, 1, 65536, dims, &K) || !int_arg("benchGemm", reps_v, 1, 1000, "reps must be a whole number in [1, 1000]", &reps))
    return val::null();
  if (static_cast<double>(M) * N * K > 1e9 || static_cast<double>(M) * K > 1e8 || static_cast<double>(K) * N > 1e8 || static_cast<double>(M) * N > 1e8)
    return (arg_error("benchGemm", dims), val::null());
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
// Frames of the network pass for a path of path_frames frames (one window), or -1.
int pass_frames(val path_frames_v) {
  int n = 0;
  if (!model_loaded("passFrames") || !int_arg("passFrames", path_frames_v, 1, 1e6, "path frames must be a whole number in [1, 1e6]", &n)) return -1;
  return mg::walk_pass_frames(g.model.config, n);
}
// MACs one pass executes (see mg::model_macs_executed), for GFLOP/s; -1 on a bad argument.
double macs(val frames_v) {
  int frames = 0;
  if (!model_loaded("macs") || !int_arg("macs", frames_v, 1, 65536, "frames must be a whole number in [1, 65536]", &frames)) return -1;
  return static_cast<double>(mg::model_macs_executed(g.model.config, frames));
}

// URL state: decode -> object or null (lastError), encode(object) -> string or null.
val url_decode(val text_v) {
  std::string text;
  if (!str_arg("urlDecode", text_v, 65536, "the link state must be a string of at most 65536 characters", &text)) return val::null();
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
  o.set("ignored", val::array(s.ignored.begin(), s.ignored.end()));
  return o;
}

val url_encode(val o) {
  const char* fn = "urlEncode";
  if (o.isNull() || o.isUndefined() || o.typeOf().as<std::string>() != "object") return (arg_error(fn, "expected a state object"), val::null());
  mg::UrlState s;
  double seed;
  if (!str_arg(fn, o["model"], 64, "model must be a string of at most 64 characters", &s.model) ||
      !nums_arg(fn, o["path"], 20000, "path must be an array of at most 10000 finite [x, z] pairs", &s.path_xz) ||
      !str_arg(fn, o["style"], 1024, "style must be a string of at most 1024 characters", &s.style) ||
      !num_arg(fn, o["speed"], 0, 5, "speed must be a number in [0, 5]", &s.speed) ||
      !whole_arg(fn, o["seed"], 0, 4294967295.0, "seed must be a whole number in [0, 2^32)", &seed) ||
      !num_arg(fn, o["strength"], -3, 3, "strength must be a number in [-3, 3]", &s.strength))
    return val::null();
  s.seed = static_cast<uint32_t>(seed);
  return val(mg::url_state_encode(s));
}

}  // namespace

EMSCRIPTEN_BINDINGS(mg) {
  emscripten::function("load", &load);
  emscripten::function("lastError", &last_error);
  emscripten::function("styles", &styles);
  emscripten::function("modelInfo", &model_info);
  emscripten::function("styleVectors", &style_vectors);
  emscripten::function("generate", &generate);
  emscripten::function("naturalSpeed", &natural_speed);
  emscripten::function("lastTake", &last_take);
  emscripten::function("positions", &positions);
  emscripten::function("contacts", &contacts);
  emscripten::function("spline", &spline);
  emscripten::function("parents", &parents);
  emscripten::function("joints", &joints);
  emscripten::function("fps", &fps);
  emscripten::function("showFps", &show_fps);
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
