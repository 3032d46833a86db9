// mg: the native command line: data build | data info | generate | bench |
// train | export | eval. Built twice from this file: `mg` without LibTorch
// (generate, data, bench of the core: fast to start) and, where LibTorch is
// installed, `mg-torch` with it; `mg` hands train, export, eval and the
// LibTorch baseline of bench to `mg-torch` (execv, same arguments).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstring>

#include <cmath>
#include <nlohmann/json.hpp>

#include "bench.h"
#include "bvh.h"
#include "cmu_manifest.h"
#include "curve.h"
#include "dataset.h"
#include "dist_options.h"
#include "style.h"
#include "walk.h"
#include "io.h"
#include "progress.h"
#ifdef MG_HAVE_TORCH
#include "eval.h"
#include "export.h"
#include "train.h"
#endif

namespace {

int fail(const mg::Status& st) {
  std::fprintf(stderr, "mg: error: %s\n", st.message().c_str());
  return 1;
}

#ifndef MG_HAVE_TORCH
// The LibTorch build of this CLI beside this binary, or "" when there is none.
std::string torch_tool() {
#ifdef MG_TORCH_TOOL
  char self[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return "";
  self[n] = 0;
  std::string path = std::string(self, n);
  path = path.substr(0, path.find_last_of('/') + 1) + MG_TORCH_TOOL;
  return ::access(path.c_str(), X_OK) == 0 ? path : "";
#else
  return "";
#endif
}

// Runs the same command line in mg-torch (returns only on failure).
int run_in_torch_tool(int argc, char** argv, const char* what) {
  const std::string tool = torch_tool();
  if (tool.empty())
    return fail(mg::errorf("%s needs LibTorch: install libtorch-dev (scripts/deps.sh) and rebuild, which also builds mg-torch beside mg", what));
  std::vector<char*> args(argv, argv + argc);
  args[0] = const_cast<char*>(tool.c_str());
  args.push_back(nullptr);
  ::execv(tool.c_str(), args.data());
  return fail(mg::errorf("cannot run %s: %s", tool.c_str(), std::strerror(errno)));
}
#endif

// CLI11's Range lets NaN through (it tests v < lo || v > hi); these do not,
// and they refuse an empty value instead of reading it as 0.
CLI::Validator number_in(double lo, double hi) {
  char desc[64];
  std::snprintf(desc, sizeof desc, "in [%g, %g]", lo, hi);
  return CLI::Validator(
      [lo, hi, d = std::string(desc)](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (s.empty() || *end || !(v >= lo && v <= hi)) return "expected a number " + d + ", not " + mg::quote(s, 40);
        return "";
      },
      desc);
}
CLI::Validator whole_in(long long lo, long long hi) {
  char desc[64];
  std::snprintf(desc, sizeof desc, "a whole number in [%lld, %lld]", lo, hi);
  return CLI::Validator(
      [lo, hi, d = std::string(desc)](std::string& s) -> std::string {
        size_t i = !s.empty() && s[0] == '-' ? 1 : 0;
        bool digits = s.size() > i && s.size() - i <= 19 && s.find_first_not_of("0123456789", i) == std::string::npos;
        long long v = digits ? std::strtoll(s.c_str(), nullptr, 10) : 0;
        if (!digits || v < lo || v > hi) return "expected " + d + ", not " + mg::quote(s, 40);
        return "";
      },
      desc);
}

int cmd_data_build(const std::string& manifest, const std::string& out, const std::string& skel_dir, double fps, const std::string& retarget) {
  mg::Manifest m;
  mg::Status st = mg::manifest_load(manifest, &m);
  if (!st) return fail(st);
  mg::DatasetOptions opt;
  opt.fps = fps;
  opt.skeleton_dir = skel_dir;
  opt.retarget = retarget == "on" ? mg::Retarget::On : retarget == "off" ? mg::Retarget::Off : mg::Retarget::Auto;
  mg::Progress bar("data build", static_cast<long long>(m.rows.size()));
  mg::DatasetBuild b;
  st = mg::dataset_build(m, opt, &b, [&](int done, int, const std::string& file) {
    size_t s = file.find_last_of('/');
    bar.update(done, s == std::string::npos ? file : file.substr(s + 1));
  });
  if (!st) return fail(st);
  bar.finish();
  st = mg::file_write_atomic(out, b.bytes);
  if (!st) return fail(st);
  std::printf("%s", mg::dataset_summary_table(b.summary).c_str());
  std::printf("\nby source (%s):\n%s", b.retargeted ? "every clip retargeted onto the median bone lengths" : "as captured, one joint map",
              mg::dataset_source_table(b.sources).c_str());
  std::printf("wrote %s: %d clips, %lld frames at %g fps, %.1f MB, in %.1f s\n", out.c_str(), b.clips, b.frames, fps,
              b.bytes.size() / 1e6, bar.elapsed_s());
  return 0;
}

int cmd_data_cmu_manifest(const std::string& trials_path, const mg::CmuManifestOptions& base, const std::string& out) {
  std::string text;
  mg::Status st = mg::file_read(trials_path, &text, mg::kMaxTextBytes);
  if (!st) return fail(st);
  std::vector<mg::CmuTrial> trials;
  st = mg::cmu_trials_parse(text, &trials);
  if (!st) return fail(mg::Status::error(trials_path + ": " + st.message()));
  mg::CmuManifestOptions o = base;
  o.out_dir = mg::path_dirname(out);
  mg::CmuManifest m;
  st = mg::cmu_manifest_make(trials, o, &m);
  if (!st) return fail(st);
  st = mg::file_write_atomic(out, m.tsv);
  if (!st) return fail(st);
  std::printf("%s", m.report().c_str());
  std::vector<std::string> all, found;
  for (const mg::CmuTrial& t : trials)
    if (mg::cmu_paper_style(t)) all.push_back(t.label);
  for (const mg::CmuManifest::Row& r : m.rows) found.push_back(r.style);
  std::sort(all.begin(), all.end());
  std::sort(found.begin(), found.end());
  std::printf("wrote %s: %zu of the paper's %zu walking styles in %zu trials (%zu not found, %zu refused)\n", out.c_str(),
              static_cast<size_t>(std::unique(found.begin(), found.end()) - found.begin()), static_cast<size_t>(std::unique(all.begin(), all.end()) - all.begin()),
              m.rows.size(), m.missing.size(), m.refused.size());
  return 0;
}

int cmd_data_info(const std::string& path) {
  std::string bytes;
  mg::Status st = mg::file_read_safetensors(path, &bytes, mg::kMaxDatasetBytes);
  if (!st) return fail(st);
  mg::Dataset d;
  st = mg::dataset_parse(bytes, &d);
  if (!st) return fail(st);
  std::vector<mg::StyleSummary> rows(d.styles.size());
  for (size_t s = 0; s < d.styles.size(); ++s) rows[s].style = d.styles[s];
  for (const mg::Clip& c : d.clips) {
    mg::StyleSummary& r = rows[c.style];
    (c.test ? r.test_clips : r.train_clips)++;
    r.frames += c.frames;
    r.seconds += (c.frames - 1) / d.fps;
  }
  std::printf("%s: %zu joints, %zu styles, %zu clips at %g fps\n%s", path.c_str(), d.skeleton.names.size(), d.styles.size(),
              d.clips.size(), d.fps, mg::dataset_summary_table(rows).c_str());
  return 0;
}

struct GenerateArgs {
  std::string model = "models/default.safetensors", style = "normal", path = "0,0;4,0", path_file, out = "walk.bvh", backend = "auto";
  double speed = 0, fps = 30, strength = 1.0;  // speed 0: the mix's natural speed
  uint32_t seed = 1;
  bool list_styles = false, no_cleanup = false, timings = false;
};

mg::Status parse_path(const std::string& text, std::vector<double>* xz) {
  xz->clear();
  size_t i = 0;
  while (i < text.size()) {
    size_t semi = text.find(';', i);
    std::string pt = text.substr(i, semi == std::string::npos ? std::string::npos : semi - i);
    i = semi == std::string::npos ? text.size() : semi + 1;
    if (pt.find_first_not_of(" \t") == std::string::npos) continue;
    double x, z;
    char extra;
    if (std::sscanf(pt.c_str(), " %lf , %lf %c", &x, &z, &extra) != 2 || !std::isfinite(x) || !std::isfinite(z))
      return mg::errorf("--path: '%s' is not 'x,z' (metres; points separated by ';')", pt.c_str());
    xz->push_back(x);
    xz->push_back(z);
  }
  return mg::Status();
}

mg::Status read_path_file(const std::string& path, std::vector<double>* xz) {
  std::string text;
  MG_TRY(mg::file_read(path, &text, mg::kMaxTextBytes));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    const size_t at = std::min<size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const size_t line_start = text.rfind('\n', at == 0 ? 0 : at - 1);
    const long line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n');
    const size_t col = at - (line_start == std::string::npos ? 0 : line_start + 1) + 1;
    return mg::errorf("%s: not valid JSON: it breaks at line %ld, column %zu (byte %zu)", mg::quote(path, 200).c_str(), line, col, at + 1);
  }
  if (j.is_object() && j.contains("points")) j = j["points"];
  if (!j.is_array()) return mg::Status::error(path + ": expected a JSON list of [x, z] points (or {\"points\": [...]})");
  xz->clear();
  for (const auto& p : j) {
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      return mg::Status::error(path + ": every point must be [x, z] in metres");
    xz->push_back(p[0].get<double>());
    xz->push_back(p[1].get<double>());
  }
  return mg::Status();
}

int cmd_generate(const GenerateArgs& a) {
  using Clock = std::chrono::steady_clock;
  std::vector<std::pair<const char*, Clock::time_point>> marks = {{"", Clock::now()}};
  auto mark = [&](const char* stage) { marks.push_back({stage, Clock::now()}); };
  std::string bytes;
  mg::Status st = mg::file_read_safetensors(a.model, &bytes, mg::kMaxModelBytes);
  if (!st) return fail(st);
  mg::Model model;
  st = mg::model_load(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &model);
  if (!st) return fail(mg::Status::error(a.model + ": " + st.message()));
  mark("model read and load");
  if (a.list_styles) {  // name, then its natural speed and cadence and its sources where the model stores them
    const bool gait = model.gait.size() == model.styles.size(), sources = model.style_sources.size() == model.styles.size();
    for (size_t s = 0; s < model.styles.size(); ++s) {
      std::printf("%-16s", model.styles[s].c_str());
      if (gait) std::printf(" %.2f m/s  %.2f steps/s", model.gait[s].speed, model.gait[s].cadence);
      if (sources) std::printf("  %s", model.style_sources[s].c_str());
      std::printf("\n");
    }
    return 0;
  }
  mg::Backend backend;
  if (!(st = mg::backend_parse(a.backend, &backend))) return fail(st);
  std::vector<double> xz;
  st = a.path_file.empty() ? parse_path(a.path, &xz) : read_path_file(a.path_file, &xz);
  if (!st) return fail(st);
  mg::StyleSpec style;
  if (!(st = mg::style_spec_parse(model, a.style, &style))) return fail(st);
  mg::WalkOptions wo;
  wo.foot_cleanup = !a.no_cleanup;
  const bool natural = mg::style_gait(model, style, a.seed, static_cast<float>(a.strength), &wo.gait);
  mg::CurveOptions co;
  co.speed = mg::style_walk_speed(a.speed, natural, wo.gait);
  co.fps = model.config.fps;
  mg::CurveSamples curve;
  if (!(st = mg::curve_resample(xz.data(), xz.size() / 2, co, &curve))) return fail(st);
  mg::Walker walker;  // buffers planned for this path (one window up to 512 frames: the same walk as a 512 plan)
  mark("path");
  if (!(st = walker.init(model, backend, std::min(512, mg::walk_pass_frames(model.config, curve.num_frames()))))) return fail(st);
  mark("buffer planning");
  std::vector<float> w;
  mg::style_walk(walker.generator(), model, style, a.seed, static_cast<float>(a.strength), curve.num_frames(), &w, &wo);
  mg::Walk walk;
  if (!(st = walker.generate(curve, w.data(), wo, &walk))) return fail(st);
  mark("generation");
  std::string out;
  const bool json = a.out.size() > 5 && a.out.compare(a.out.size() - 5, 5, ".json") == 0;
  mg::WalkFrames shown;  // as written: JSON and BVH at --fps
  if (!(st = mg::walk_resample(walk, model.skeleton, a.fps, &shown))) return fail(st);
  out = json ? mg::walk_to_json(shown, model.skeleton) : mg::bvh_write(mg::walk_frames_to_bvh(shown, model.skeleton));
  mark(json ? "resampling and JSON text" : "resampling and BVH text");
  if (!(st = mg::file_write_atomic(a.out, out))) return fail(st);
  mark("write");
  std::printf("wrote %s: %d frames at %g fps (%.1f s along a %.1f m path), style %s, seed %u, backend %s\n", a.out.c_str(), shown.frames, shown.fps,
              (walk.frames - 1) / model.config.fps, curve.length, mg::style_spec_format(model, style).c_str(), a.seed,
              mg::backend_name(walker.generator().backend()));
  std::printf("speed %.2f m/s (%s)", co.speed, a.speed > 0 ? "--speed" : natural ? "the mix's natural speed" : "default; the model stores no natural speed");
  if (model.config.phase) std::printf(", cadence %.2f steps/s", mg::gait_plan_cadence(wo.gait, co.speed));
  if (wo.take.lean != 0 || wo.take.swing_gain != 1) std::printf(", take: lean %+.1f degrees, arm swing x %.2f", wo.take.lean, wo.take.swing_gain);
  if (walk.swing_held > 0) std::printf(" (x %.2f as walked: its hands held to the fastest real take's acceleration)", walk.swing_held);
  if (walk.knee_gain > 1) std::printf(", swinging knees bent x %.2f (faster than the %.2f m/s the style was trained up to)", walk.knee_gain, wo.gait.gait.speed_top);
  std::printf("\n");
  if (a.timings) {
    std::printf("timings:");
    for (size_t i = 1; i < marks.size(); ++i)
      std::printf(" %s %.1f ms%s", marks[i].first, std::chrono::duration<double, std::milli>(marks[i].second - marks[i - 1].second).count(),
                  i + 1 < marks.size() ? "," : "\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"mg: style-controllable walking motion (MotionGAN) - data, training, generation"};
  app.require_subcommand(1);

  CLI::App* data = app.add_subcommand("data", "build and inspect training datasets");
  data->require_subcommand(1);
  std::string manifest = "data/manifest.tsv", out = "build/dataset.safetensors", skel_dir;
  double fps = 15;
  CLI::App* build = data->add_subcommand("build", "read the BVH files of a manifest into one dataset file");
  build->add_option("--manifest", manifest, "manifest TSV (file, style, skeleton, split, first, last)")->capture_default_str();
  build->add_option("--out", out, "dataset file to write (safetensors)")->capture_default_str();
  build->add_option("--skeletons", skel_dir, "folder of canonical.tsv and joint maps (default: <manifest dir>/skeletons)");
  build->add_option("--fps", fps, "frame rate of the dataset")->capture_default_str()->check(number_in(1, 240));
  std::string retarget = "auto";
  build->add_option("--retarget", retarget, "onto the median bone lengths over clips: auto (when the manifest mixes joint maps), on, off")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "on", "off"}));
  std::string cmu_trials = "data/cmu/WANTED_STYLE_TRIALS.tsv", cmu_out;
  mg::CmuManifestOptions cmu;
  cmu.skeleton_dir = "data/skeletons";
  CLI::App* cmu_cmd = data->add_subcommand("cmu-manifest", "write a manifest of the paper's CMU walking styles from fetched BVH (scripts/fetch_cmu_styles.sh)");
  cmu_cmd->add_option("--dir", cmu.dir, "folder holding the CMU BVH files (SS_TT.bvh, searched recursively)")->required();
  cmu_cmd->add_option("--trials", cmu_trials, "the paper's trials and styles")->capture_default_str();
  cmu_cmd->add_option("--skeletons", cmu.skeleton_dir, "folder of canonical.tsv and joint maps")->capture_default_str();
  cmu_cmd->add_option("--out", cmu_out, "manifest to write (default: <dir>/manifest.tsv)");
  cmu_cmd->add_option("--test-share", cmu.test_share, "the last part of each trial held out as test")->capture_default_str()->check(number_in(0, 0.9));
  std::string info_path;
  CLI::App* info = data->add_subcommand("info", "print a dataset's summary table");
  info->add_option("dataset", info_path, "dataset file")->required();
#ifdef MG_HAVE_TORCH
  mg::GaitRestampOptions gro;
#else
  struct { std::string data_path, config_path, model_in, out; double drift = -1; } gro;
#endif
  CLI::App* gait_cmd = data->add_subcommand("gait", "print a dataset's gait per style (speed, cadence, how takes differ); with --model, write the take spreads into a copy of a weight file");
  gait_cmd->add_option("--data", gro.data_path, "dataset file from `mg data build`")->required();
  gait_cmd->add_option("--config", gro.config_path, "the training config whose path settings to use (default: the trainer's defaults)");
  CLI::Option* gait_model = gait_cmd->add_option("--model", gro.model_in, "weight file to copy with the dataset's take spreads (its own speeds and cadences kept; its styles must be the dataset's)");
  gait_cmd->add_option("--out", gro.out, "the weight file to write")->needs(gait_model);
  gait_cmd->add_option("--drift", gro.drift, "also write the model's style drift, how far a take wanders along a walk (0-3; unset: the file's own, else the core's 0.7)")
      ->check(number_in(0, mg::kMaxStyleDrift))
      ->needs(gait_model);

#ifdef MG_HAVE_TORCH
  mg::TrainOptions topt;
#else
  struct { std::string config_path, data_path, run_dir, from; long long iters = -1; bool resume = false; int batch = -1, threads = -1; } topt;
#endif
  mg::DistCli dcli;
  CLI::App* train = app.add_subcommand("train", "train a MotionGAN model (LibTorch, CPU)");
  train->add_option("--config", topt.config_path, "model + training config (configs/*.json)");
  train->add_option("--data", topt.data_path, "dataset file from `mg data build`")->required();
  train->add_option("--out", topt.run_dir, "run folder (checkpoint, log.csv, loss.svg)")->required();
  train->add_option("--iters", topt.iters, "total iterations (overrides the config)")->check(whole_in(0, 10000000000LL));
  train->add_flag("--resume", topt.resume, "continue the run in --out from its checkpoint");
  train->add_option("--from", topt.from, "start --out from this run's checkpoint with --config's training settings (same model)");
  train->add_option("--batch", topt.batch, "batch size (overrides the config; with --world-size, the combined batch)")->check(whole_in(1, 4096));
  train->add_option("--threads", topt.threads, "LibTorch threads of this process (overrides the config)")->check(whole_in(1, 256));
  train->add_option("--world-size", dcli.world_size, "data-parallel processes (c10d + Gloo; default: WORLD_SIZE, else SLURM_NTASKS, else 1)")
      ->check(whole_in(1, 4096));
  train->add_option("--rank", dcli.rank, "this process's rank, 0 writes the run folder (default: RANK, else SLURM_PROCID, else 0)")->check(whole_in(0, 4095));
  train->add_option("--master-addr", dcli.master_addr, "rank 0's address (default: MASTER_ADDR, else SLURM's first node, else 127.0.0.1)");
  train->add_option("--master-port,--port", dcli.master_port, "rendezvous port (default: MASTER_PORT, else 29500)")->check(whole_in(1, 65535));
  train->add_option("--dist-timeout", dcli.timeout_s, "seconds to wait for the rendezvous and for any peer in a step (default 300)")
      ->check(number_in(1, 86400));

#ifdef MG_HAVE_TORCH
  mg::ExportOptions eopt;
#else
  struct { std::string run_dir, out, golden; bool f16 = false; } eopt;
#endif
  CLI::App* exp = app.add_subcommand("export", "write a run's generator as a weight file (+ golden test vectors)");
  exp->add_option("run", eopt.run_dir, "run folder of `mg train`")->required();
  exp->add_option("--out", eopt.out, "weight file to write (.safetensors)")->required();
  exp->add_option("--golden", eopt.golden, "golden vectors file (default: <out>.golden.safetensors)");
  exp->add_flag("--f16", eopt.f16, "store weights as F16 (half the size)");

  GenerateArgs ga;
  CLI::App* gen = app.add_subcommand("generate", "generate a walk along a path in a style (or a mix) -> BVH or JSON");
  gen->add_option("--model", ga.model, "weight file")->capture_default_str();
  gen->add_option("--style", ga.style, "style, weights or arithmetic: \"happy\", \"happy:0.8,sad:0.2\", \"old - normal + proud\"; by layer: \"coarse=old;fine=happy[;split=2]\" (docs/results: Layer mixing)")->capture_default_str();
  CLI::Option* path_opt = gen->add_option("--path", ga.path, "control points in metres on the ground: \"x,z;x,z;...\"")->capture_default_str();
  gen->add_option("--path-file", ga.path_file, "JSON file of [[x, z], ...] control points (instead of --path)")->excludes(path_opt);
  gen->add_option("--speed", ga.speed, "walking speed along the path, m/s (default: the style mix's natural speed)")->check(number_in(0.2, 5.0));
  gen->add_option("--seed", ga.seed, "noise seed (0: each style's mean)")->capture_default_str()->check(whole_in(0, 4294967295LL));
  gen->add_option("--strength", ga.strength, "style strength (1 = as trained)")->capture_default_str()->check(number_in(-3.0, 3.0));
  gen->add_option("--fps", ga.fps, "frame rate of the BVH or JSON (15 as generated, 30, 60)")->capture_default_str()->check(number_in(mg::kMinOutputFps, mg::kMaxOutputFps));
  gen->add_option("--backend", ga.backend, "auto (portable), portable or xnnpack")->capture_default_str();
  gen->add_option("--out", ga.out, "output .bvh or .json")->capture_default_str();
  gen->add_flag("--no-cleanup", ga.no_cleanup, "skip the foot-contact cleanup");
  gen->add_flag("--list-styles", ga.list_styles, "print the model's styles and exit");
  gen->add_flag("--timings", ga.timings, "print the time of each stage (set-up, generation, text, write)");

#ifdef MG_HAVE_TORCH
  mg::EvalOptions vo;
#else
  struct { std::string model, data, out; int classifier_iters = 0, seeds = 0, window = 0; bool quick = false; } vo;
#endif
  vo.model = "models/default.safetensors";
  vo.out = "docs/results";
  CLI::App* ev = app.add_subcommand("eval", "evaluate a model: style classifier, trajectory, bones, foot skate, w-space analyses");
  ev->add_option("--model", vo.model, "weight file")->capture_default_str();
  ev->add_option("--data", vo.data, "dataset file from `mg data build` (its test split is used)")->required();
  ev->add_option("--out", vo.out, "report folder (README.md + PNG plots)")->capture_default_str();
  ev->add_option("--classifier-iters", vo.classifier_iters, "training steps of the style classifier")->capture_default_str();
  ev->add_option("--seeds", vo.seeds, "noise seeds per style and curve")->capture_default_str();
  ev->add_flag("--quick", vo.quick, "smoke run (CI): few steps, one seed, six test clips");

  mg::BenchOptions bo;
  CLI::App* bench = app.add_subcommand("bench", "generator speed per backend vs measured peak and LibTorch");
  bench->add_option("--model", bo.model, "weight file (default: models/default.safetensors unless --config)");
  bench->add_option("--config", bo.config, "benchmark a config with random weights instead (e.g. configs/paper.json)");
  bench->add_option("--seconds", bo.seconds, "walk length in seconds")->capture_default_str()->check(number_in(1, 600));
  bench->add_option("--reps", bo.reps, "timed repetitions (median reported)")->capture_default_str()->check(whole_in(1, 10000));
  bench->add_option("--threads", bo.threads, "threads for LibTorch and the core's backends alike (the eigen baseline uses one; at most the machine's cores)")->capture_default_str()->check(whole_in(1, 256));

  bool train_step = false, no_libtorch = false;
  bench->add_flag("--no-libtorch", no_libtorch, "only the core's backends, in this process (no LibTorch baseline row)");
  int step_batch = 32;
  bench->add_flag("--train-step", train_step, "time one training iteration of --config instead (C++ side of the Python comparison)");
  bench->add_option("--batch", step_batch, "batch for --train-step")->capture_default_str()->check(whole_in(1, 4096));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    // One line, and not megabytes of an argument echoed back.
    std::fprintf(stderr, "mg: error: %s\nRun with --help for more information.\n", mg::Status::error(e.what()).message().c_str());
    return 2;  // a usage error, as getopt programs exit
  }
  if (ev->parsed()) {
#ifdef MG_HAVE_TORCH
    mg::Status st = mg::eval_run(vo);
    return st ? 0 : fail(st);
#else
    return run_in_torch_tool(argc, argv, "mg eval");
#endif
  }
  if (bench->parsed() && train_step) {
#ifdef MG_HAVE_TORCH
    std::string text, skel_text;
    mg::Skeleton skel;
    mg::Status st = mg::file_read(bo.config.empty() ? "configs/default.json" : bo.config, &text, mg::kMaxConfigBytes);
    if (st) st = mg::file_read("data/skeletons/canonical.tsv", &skel_text, mg::kMaxConfigBytes);
    if (st) st = mg::skeleton_parse(skel_text, &skel);
    double ms = 0;
    if (st) st = mg::train_bench_step(text, skel, step_batch, bo.reps, 16, &ms);
    if (!st) return fail(st);
    std::printf("C++ (LibTorch %s) training step, batch %d: %.1f ms (median of %d)\n", TORCH_VERSION, step_batch, ms, bo.reps);
    return 0;
#else
    return run_in_torch_tool(argc, argv, "mg bench --train-step");
#endif
  }
  if (bench->parsed()) {
#ifndef MG_HAVE_TORCH
    // The LibTorch baseline row, and a config's random weights, come from mg-torch.
    if (!bo.config.empty()) return run_in_torch_tool(argc, argv, "mg bench --config (random weights from the trainer)");
    if (!no_libtorch && !torch_tool().empty()) return run_in_torch_tool(argc, argv, "mg bench");
#else
    bo.libtorch = !no_libtorch;  // mg passes --config here (random weights), --no-libtorch or not
#endif
    if (bo.model.empty() && bo.config.empty()) bo.model = "models/default.safetensors";
    mg::Status st = mg::bench_run(bo);
    return st ? 0 : fail(st);
  }
  if (gen->parsed()) return cmd_generate(ga);
  if (exp->parsed()) {
#ifdef MG_HAVE_TORCH
    mg::Status st = mg::model_export(eopt);
    return st ? 0 : fail(st);
#else
    return run_in_torch_tool(argc, argv, "mg export");
#endif
  }
  if (train->parsed()) {
#ifdef MG_HAVE_TORCH
    if (!topt.resume && topt.config_path.empty()) return fail(mg::Status::error("--config is required unless --resume"));
    if (!topt.from.empty() && (topt.resume || topt.config_path.empty()))
      return fail(mg::Status::error("--from needs --config and cannot go with --resume"));
    mg::Status st = mg::dist_options_resolve(dcli, &topt.dist);
    if (st) st = mg::train_run(topt);
    return st ? 0 : fail(st);
#else
    return run_in_torch_tool(argc, argv, "mg train");
#endif
  }
  if (gait_cmd->parsed()) {
#ifdef MG_HAVE_TORCH
    if (!gro.model_in.empty() && gro.out.empty()) return fail(mg::Status::error("--model needs --out (the weight file to write)"));
    mg::Status st = mg::model_gait_restamp(gro);
    return st ? 0 : fail(st);
#else
    return run_in_torch_tool(argc, argv, "mg data gait");
#endif
  }
  if (build->parsed()) return cmd_data_build(manifest, out, skel_dir, fps, retarget);
  if (info->parsed()) return cmd_data_info(info_path);
  if (cmu_cmd->parsed()) return cmd_data_cmu_manifest(cmu_trials, cmu, cmu_out.empty() ? mg::path_join(cmu.dir, "manifest.tsv") : cmu_out);
  return 0;
}
