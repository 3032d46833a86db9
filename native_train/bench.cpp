#include "bench.h"

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bvh.h"
#include "number_text.h"
#include "curve.h"
#include "gemm.h"
#include "generator.h"
#include "io.h"
#include "model_file.h"
#include "style.h"
#include "walk.h"
#ifdef MG_HAVE_TORCH
#include "export.h"
#include "train.h"
#endif

namespace mg {

namespace {

using Clock = std::chrono::steady_clock;

template <class F>
double median_ms(int reps, F&& f) {
  f();  // warm
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

typedef float vf __attribute__((vector_size(kVL * 4)));

}  // namespace

double bench_fma_peak_gflops() {
  // 12 independent accumulators in registers hide the FMA latency; the empty
  // asm keeps each in a register and stops the compiler folding the loop.
  const vf a = (vf){} + 0.999999f, b = (vf){} + 1e-7f;
  vf c0 = a, c1 = a, c2 = a, c3 = a, c4 = a, c5 = a, c6 = a, c7 = a, c8 = a, c9 = a, c10 = a, c11 = a;
  const long iters = 50000000;
  auto t0 = Clock::now();
  for (long k = 0; k < iters; ++k) {
    c0 = c0 * a + b; c1 = c1 * a + b; c2 = c2 * a + b; c3 = c3 * a + b; c4 = c4 * a + b; c5 = c5 * a + b;
    c6 = c6 * a + b; c7 = c7 * a + b; c8 = c8 * a + b; c9 = c9 * a + b; c10 = c10 * a + b; c11 = c11 * a + b;
    __asm__ volatile("" : "+v"(c0), "+v"(c1), "+v"(c2), "+v"(c3), "+v"(c4), "+v"(c5), "+v"(c6), "+v"(c7), "+v"(c8), "+v"(c9), "+v"(c10), "+v"(c11));
  }
  double s = std::chrono::duration<double>(Clock::now() - t0).count();
  vf sum = c0 + c1 + c2 + c3 + c4 + c5 + c6 + c7 + c8 + c9 + c10 + c11;
  if (sum[0] == 12345.f) std::printf(" ");
  return 2.0 * 12 * kVL * iters / s / 1e9;
}

Status bench_run(const BenchOptions& o) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  if (!(o.seconds >= 1 && o.seconds <= 600)) return errorf("--seconds %g is outside [1, 600]", o.seconds);
  if (o.reps < 1 || o.reps > 10000) return errorf("--reps %d is outside [1, 10000]", o.reps);
  // More threads than cores make spinning pools wait on each other without end.
  if (o.threads < 1 || static_cast<unsigned>(o.threads) > hw) return errorf("--threads %d: this machine has %u cores; use 1 to %u", o.threads, hw, hw);
  std::string bytes, golden;
  if (!o.model.empty()) {
    MG_TRY(file_read_safetensors(o.model, &bytes, kMaxModelBytes));
  } else {
#ifdef MG_HAVE_TORCH
    std::string text;
    MG_TRY(file_read(o.config, &text, kMaxConfigBytes));
    RunState st;
    MG_TRY(run_config_parse(text, &st.cfg));
    std::string skel;
    MG_TRY(file_read("data/skeletons/canonical.tsv", &skel, kMaxConfigBytes));
    MG_TRY(skeleton_parse(skel, &st.skeleton));
    for (double& l : st.skeleton.bone_length) l = 0.2;
    st.skeleton.bone_length[0] = 0;
    for (int s = 0; s < 28; ++s) st.styles.push_back("style" + std::to_string(s));
    st.cfg.model.num_joints = st.skeleton.size();
    st.cfg.model.num_styles = 28;
    torch::manual_seed(st.cfg.train.seed);
    st.g = GenNet(st.cfg.model);
    st.pos_mean = torch::zeros({st.cfg.model.out_channels()});
    st.pos_std = torch::ones({st.cfg.model.out_channels()});
    MG_TRY(model_export_bytes(st, false, 16, &bytes, &golden));
#else
    return Status::error("benchmarking a config with random weights needs a build with LibTorch");
#endif
  }
  Model m;
  MG_TRY(model_load(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &m));
  const ModelConfig& c = m.config;
  // One generator pass of a walk this long (the path plus the walker's lead-in and lead-out).
  const int frames = walk_pass_frames(c, static_cast<int>(std::ceil(o.seconds * c.fps)));
  // The whole-walk rows' path, a gentle arc a little shorter than o.seconds
  // at the default speed, resampled before any timing so a limit shows at once.
  CurveOptions co;
  co.fps = c.fps;
  const double len = o.seconds * co.speed * 0.97, h = std::min(1.0, len / 4), half = std::sqrt(len * len / 4 - h * h);
  std::vector<double> xz = {0, 0, half, h, 2 * half, 0};
  CurveSamples cs;
  MG_TRY(curve_resample(xz.data(), 3, co, &cs));
  // Speeds count the MACs each backend executes (Generator::macs_executed:
  // the skip halves of the decoder over 6 tiled rows, see
  // model_macs_executed, or by row kind on the portable direct path;
  // Winograd layers their GEMMs' products), not the graph's nominal MACs.
  std::printf("model %s: %lld parameters, %.1f MMAC per %d-frame pass (%.1f s at %g fps); the core executes %.1f MMAC of them\n",
              c.name.c_str(), static_cast<long long>(model_parameters(c)), model_macs(c, frames) / 1e6, frames, o.seconds, c.fps,
              model_macs_executed(c, frames) / 1e6);
  const double peak1 = bench_fma_peak_gflops();
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  std::printf("fp32 peak (measured FMA loop, %d-wide vectors): %.1f GFLOP/s per core, %.1f GFLOP/s for %u cores\n", kVL, peak1, peak1 * cores, cores);

  std::vector<float> feat(static_cast<size_t>(c.input_rows()) * frames, 0.f);
  for (int t = 0; t < frames; ++t) {
    feat[t] = 0.9f;
    feat[frames + t] = 0.2f * std::sin(t * 0.05f);
    if (c.phase) {  // a gait phase at about 1.8 steps/s
      feat[3 * frames + t] = std::sin(2 * 3.14159265f * 0.06f * t);
      feat[4 * frames + t] = std::cos(2 * 3.14159265f * 0.06f * t);
      feat[5 * frames + t] = 0.6f;
    }
  }
  std::vector<float> w = m.style_mean_w[0];

  // Every contestant runs (twice, see below) once per round, rounds interleaved, so a load
  // change on this shared machine hits all of them alike; medians per row.
  struct Row {
    std::string name;
    std::function<Status()> pass;
    std::vector<double> ms;
    Backend backend = Backend::Auto;
    double nominal = 1;  // 1: the GFLOP/s of this row count the graph's nominal MACs
    bool walk = true;    // also time a whole walk (the default settings of the backend)
    Generator* gen = nullptr;  // the core's rows: also the conv layers alone, in the same rounds
    std::vector<double> conv_ms;
  };
  std::vector<Row> rows;
  std::vector<std::unique_ptr<Generator>> gens;
  for (Backend b : {Backend::Portable, Backend::Xnnpack, Backend::Eigen}) {
    if (!backend_available(b)) continue;
    gens.emplace_back(new Generator);
    Generator* g = gens.back().get();
    MG_TRY(g->init(m, frames, b, o.threads));  // as many threads as LibTorch below (eigen: one)
    std::string name = backend_name(b);
    if (b != Backend::Eigen) name += " (" + std::to_string(o.threads) + (o.threads > 1 ? " threads)" : " thread)");
    rows.push_back({name, [g, &feat, &w, frames] { return g->forward(feat.data(), frames, w.data()); }, {}, b, 0, true, g, {}});
    if (b == Backend::Portable && g->winograd_m() > 0) {  // Winograd: the same without it
      gens.emplace_back(new Generator);
      Generator* d = gens.back().get();
      MG_TRY(d->init(m, frames, b, o.threads, 0));
      rows.push_back({name + ", direct convs", [d, &feat, &w, frames] { return d->forward(feat.data(), frames, w.data()); }, {}, b, 0, false, d, {}});
    }
  }
#ifdef MG_HAVE_TORCH
  // LibTorch forward of the same weights, with its best allocator settings:
  // glibc keeps freed memory instead of trimming it back to the kernel, so
  // its passes do not page-fault their buffers in again each time (the core
  // plans its buffers once and is not affected).
  torch::NoGradGuard ng;
  GenNet net{nullptr};
  torch::Tensor tf, tw;
  if (o.libtorch) {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
    mallopt(M_TOP_PAD, 256 << 20);
    train_set_threads(o.threads);
    net = GenNet(c);
    net->eval();
    for (auto& p : net->named_parameters(true)) {
      const std::vector<float>& v = m.tensor(p.key());
      p.value().copy_(torch::from_blob(const_cast<float*>(v.data()), p.value().sizes()));
    }
    tf = torch::from_blob(feat.data(), {1, c.input_rows(), frames}).clone();
    tw = torch::from_blob(w.data(), {1, c.style_dim}).clone();
    char tname[64];
    std::snprintf(tname, sizeof tname, "libtorch %s (%d thread%s)", TORCH_VERSION, o.threads, o.threads > 1 ? "s" : "");
    rows.push_back({tname, [&] { net->forward(tf, tw); return Status(); }, {}, Backend::Auto, 1, true, nullptr, {}});
  }
#endif
  for (Row& r : rows) MG_TRY(r.pass());  // warm
  for (int i = 0; i < o.reps; ++i)
    for (Row& r : rows) {
      // Let the previous contestant's idle threads (LibTorch's OpenMP team,
      // the pools) stop spinning first: on 2 cores they would take a core
      // from this one for up to a millisecond after their own pass. Then one
      // untimed pass, so that every contestant is timed with its weights and
      // buffers in cache, as when a walk is regenerated while dragging.
      // (A busy wait: sleeping lets this core idle down, which the next
      // pass would pay for.)
      for (auto until = Clock::now() + std::chrono::milliseconds(o.threads > 1 ? 10 : 3); Clock::now() < until;) {
      }
      MG_TRY(r.pass());
      auto t0 = Clock::now();
      MG_TRY(r.pass());
      r.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      if (r.gen) {  // the conv layers alone: a profiled pass, in the same round
        r.gen->profile(true);
        MG_TRY(r.gen->forward(feat.data(), frames, w.data()));
        r.conv_ms.push_back(r.gen->conv_seconds() * 1e3);
        r.gen->profile(false);
      }
    }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };

  std::printf("\n| backend | ms per %.0f s walk (network) | GFLOP/s | of 1-core peak | of %u-core peak | ms per walk (a drifting take, with solve + cleanup) | conv layers only (of 1- / %u-core peak) |\n|---|---|---|---|---|---|---|\n", o.seconds, cores, cores);
  const double gflop_nominal = 2.0 * model_macs(c, frames) / 1e9;
  double portable_ms = 0, best_ms = 1e30, torch_ms = 0;
  for (size_t k = 0; k < rows.size(); ++k) {
    const Row& r = rows[k];
    // Each of the core's backends counts the multiply-adds it executes
    // (portable's Winograd layers: their GEMMs' products).
    const double row_gflop = r.nominal ? gflop_nominal : 2.0 * gens[k]->macs_executed(frames) / 1e9;
    const double ms = median(r.ms), gf = row_gflop / (ms / 1e3);
    std::printf("| %s | %.2f | %.1f | %.0f%% | %.0f%% |", r.name.c_str(), ms, gf, 100 * gf / peak1, 100 * gf / (peak1 * cores));
    if (r.nominal) {
      torch_ms = ms;
      std::printf(" - | - |\n");
      continue;
    }
    const double conv_ms = median(r.conv_ms), cgf = row_gflop / (conv_ms / 1e3);
    if (!r.walk) {
      std::printf(" - | %.2f ms, %.1f GFLOP/s, %.0f%% / %.0f%% |\n", conv_ms, cgf, 100 * cgf / peak1, 100 * cgf / (peak1 * cores));
      continue;
    }
    Walker walker;  // one window for the whole walk, as in the network rows
    MG_TRY(walker.init(m, r.backend, std::max(frames, walk_pass_frames(c, cs.num_frames())), o.threads));
    Walk walk;
    Status err;
    WalkOptions wo;  // as a user's walk: the take drifts (style_track), so every AdaIN layer runs a w per frame
    std::vector<float> first(m.styles.size(), 0.f);
    first[0] = 1;
    style_track(walker.generator(), m, first, 1, 1.0f, cs.num_frames(), &wo.w_track);
    double walk_ms = median_ms(std::max(3, o.reps / 3), [&] {
      Status s = walker.generate(cs, w.data(), wo, &walk);
      if (!s) err = s;
    });
    MG_TRY(err);
    std::printf(" %.2f | %.2f ms, %.1f GFLOP/s, %.0f%% / %.0f%% |\n", walk_ms, conv_ms, cgf, 100 * cgf / peak1, 100 * cgf / (peak1 * cores));
    if (r.backend == Backend::Portable) portable_ms = ms;
    if (r.backend != Backend::Eigen) best_ms = std::min(best_ms, ms);
  }
  std::printf("\nGFLOP/s count the MACs each one executes: the core's backends %.1f MMAC unless said below, LibTorch the graph's %.1f MMAC.\n",
              model_macs_executed(c, frames) / 1e6, model_macs(c, frames) / 1e6);
  for (size_t k = 0; k < rows.size(); ++k) {
    if (rows[k].nominal || gens[k]->macs_executed(frames) == model_macs_executed(c, frames)) continue;
    std::printf("%s executes %.1f MMAC for the same outputs: its direct skip halves run by row kind, without the zero kernel row of the top and bottom rows",
                rows[k].name.c_str(), gens[k]->macs_executed(frames) / 1e6);
    if (gens[k]->winograd_m() > 0)
      std::printf(", and its stride-1 convs with enough input channels as Winograd F(%d, %d) (shared/winograd.h)", gens[k]->winograd_m(), c.kernel);
    std::printf(".\n");
  }
  {  // BVH text of a walk this long at 30 fps: the writer against its printf definition, interleaved
    Walker walker;
    MG_TRY(walker.init(m, Backend::Portable, walk_pass_frames(c, cs.num_frames()), 1));
    Walk walk;
    MG_TRY(walker.generate(cs, w.data(), WalkOptions(), &walk));
    Bvh b;
    MG_TRY(walk_to_bvh(walk, m.skeleton, 30, &b));
    std::vector<double> fast, ref;
    size_t bytes = 0;
    for (int i = 0; i < std::max(3, o.reps / 3); ++i) {
      auto t0 = Clock::now();
      bytes = bvh_write(b).size();
      fast.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      t0 = Clock::now();
      std::string s;
      s.reserve(bytes);
      for (int f = 0; f < b.num_frames; ++f)
        for (int k = 0; k < b.num_channels; ++k) {
          number_append_g_printf(s, b.value(f, k));
          s += ' ';
        }
      ref.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    std::sort(fast.begin(), fast.end());
    std::sort(ref.begin(), ref.end());
    const double fm = fast[fast.size() / 2], rm = ref[ref.size() / 2];
    std::printf("BVH text of the %.0f s walk at 30 fps (%d frames, %.1f MB): %.1f ms; its numbers through snprintf + strtod: %.1f ms (%.1fx)\n",
                o.seconds, b.num_frames, bytes / 1e6, fm, rm, rm / fm);
  }
  if (torch_ms > 0)
    std::printf("LibTorch's settings: glibc keeps freed memory (mallopt: trim threshold INT_MAX, top pad 256 MiB, mmap threshold 32 MiB), "
                "torch::set_num_threads(%d), an untimed pass before each timed one, rows interleaved (conv-only rows too)\n", o.threads);
  if (torch_ms > 0)
    std::printf("ratio to LibTorch forward (same weights, same run, interleaved, ours and LibTorch on %d thread%s): portable %.2fx, fastest backend %.2fx\n", o.threads, o.threads > 1 ? "s" : "", torch_ms / portable_ms,
                torch_ms / best_ms);
  return Status();
}

}  // namespace mg
