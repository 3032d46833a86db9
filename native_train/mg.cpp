// mg: the native command line. Subcommands: data build | data info.
// (generate, train, export, eval and bench join as their parts land.)
#include <CLI/CLI.hpp>
#include <cstdio>

#include "dataset.h"
#include "io.h"
#include "progress.h"
#ifdef MG_HAVE_TORCH
#include "export.h"
#include "train.h"
#endif

namespace {

int fail(const mg::Status& st) {
  std::fprintf(stderr, "mg: error: %s\n", st.message().c_str());
  return 1;
}

int cmd_data_build(const std::string& manifest, const std::string& out, const std::string& skel_dir, double fps) {
  mg::Manifest m;
  mg::Status st = mg::manifest_load(manifest, &m);
  if (!st) return fail(st);
  mg::DatasetOptions opt;
  opt.fps = fps;
  opt.skeleton_dir = skel_dir;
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
  std::printf("wrote %s: %d clips, %lld frames at %g fps, %.1f MB, in %.1f s\n", out.c_str(), b.clips, b.frames, fps,
              b.bytes.size() / 1e6, bar.elapsed_s());
  return 0;
}

int cmd_data_info(const std::string& path) {
  std::string bytes;
  mg::Status st = mg::file_read(path, &bytes);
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
  build->add_option("--fps", fps, "frame rate of the dataset")->capture_default_str()->check(CLI::Range(1.0, 240.0));
  std::string info_path;
  CLI::App* info = data->add_subcommand("info", "print a dataset's summary table");
  info->add_option("dataset", info_path, "dataset file")->required();

  mg::TrainOptions topt;
  CLI::App* train = app.add_subcommand("train", "train a MotionGAN model (LibTorch, CPU)");
  train->add_option("--config", topt.config_path, "model + training config (configs/*.json)");
  train->add_option("--data", topt.data_path, "dataset file from `mg data build`")->required();
  train->add_option("--out", topt.run_dir, "run folder (checkpoint, log.csv, loss.svg)")->required();
  train->add_option("--iters", topt.iters, "total iterations (overrides the config)");
  train->add_flag("--resume", topt.resume, "continue the run in --out from its checkpoint");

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

  CLI11_PARSE(app, argc, argv);
  if (exp->parsed()) {
#ifdef MG_HAVE_TORCH
    mg::Status st = mg::model_export(eopt);
    return st ? 0 : fail(st);
#else
    return fail(mg::Status::error("this mg was built without LibTorch; install libtorch-dev (scripts/deps.sh) and rebuild"));
#endif
  }
  if (train->parsed()) {
#ifdef MG_HAVE_TORCH
    if (!topt.resume && topt.config_path.empty()) return fail(mg::Status::error("--config is required unless --resume"));
    mg::Status st = mg::train_run(topt);
    return st ? 0 : fail(st);
#else
    return fail(mg::Status::error("this mg was built without LibTorch; install libtorch-dev (scripts/deps.sh) and rebuild"));
#endif
  }
  if (build->parsed()) return cmd_data_build(manifest, out, skel_dir, fps);
  if (info->parsed()) return cmd_data_info(info_path);
  return 0;
}
