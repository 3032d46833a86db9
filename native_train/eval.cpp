#include "eval.h"

#include <torch/torch.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "curve.h"
#include "dataset.h"
#include "io.h"
#include "model_file.h"
#include "style.h"
#include "train.h"
#include "walk.h"

namespace mg {

namespace F = torch::nn::functional;

namespace {

// ---- the independent style classifier (real data only) --------------------
struct ClassifierImpl : torch::nn::Module {
  ClassifierImpl(int in, int styles) {
    c1 = register_module("c1", torch::nn::Conv1d(torch::nn::Conv1dOptions(in, 64, 5).stride(2).padding(2)));
    c2 = register_module("c2", torch::nn::Conv1d(torch::nn::Conv1dOptions(64, 128, 5).stride(2).padding(2)));
    c3 = register_module("c3", torch::nn::Conv1d(torch::nn::Conv1dOptions(128, 128, 5).stride(2).padding(2)));
    fc = register_module("fc", torch::nn::Linear(128, styles));
  }
  torch::Tensor features(torch::Tensor x) {
    x = F::leaky_relu(c1->forward(x), F::LeakyReLUFuncOptions().negative_slope(0.2));
    x = F::leaky_relu(c2->forward(x), F::LeakyReLUFuncOptions().negative_slope(0.2));
    x = F::leaky_relu(c3->forward(x), F::LeakyReLUFuncOptions().negative_slope(0.2));
    return x.mean(2);
  }
  torch::Tensor forward(torch::Tensor x) { return fc->forward(features(x)); }
  torch::nn::Conv1d c1{nullptr}, c2{nullptr}, c3{nullptr};
  torch::nn::Linear fc{nullptr};
};
TORCH_MODULE(Classifier);

// A motion as the evaluator sees it: world positions on a path.
struct Clipish {
  int style = 0, frames = 0;
  std::vector<Vec3> world, path;  // frames x J, frames
};

// Path-frame poses, normalised, as windows [N, 3J, W] (stride W/4).
torch::Tensor windows(const Clipish& c, int J, int W, const std::vector<float>& mean, const std::vector<float>& std) {
  std::vector<double> heading;
  path_headings(c.path.data(), c.frames, &heading);
  std::vector<torch::Tensor> out;
  for (int s = 0; s + W <= c.frames; s += std::max(1, W / 4)) {
    auto t = torch::empty({3 * J, W});
    auto a = t.accessor<float, 2>();
    for (int f = 0; f < W; ++f)
      for (int j = 0; j < J; ++j) {
        Vec3 l = path_to_local(c.world[static_cast<size_t>(s + f) * J + j], c.path[s + f], heading[s + f]);
        const double v[3] = {l.x, l.y, l.z};
        for (int k = 0; k < 3; ++k) a[3 * j + k][f] = static_cast<float>((v[k] - mean[3 * j + k]) / std[3 * j + k]);
      }
    out.push_back(t);
  }
  if (out.empty()) return torch::empty({0, 3 * J, W});
  return torch::stack(out);
}

// Horizontal toe speed while planted (toe below 5 cm and slower than 0.45 m/s), cm/s.
double foot_skate(const Clipish& c, const Skeleton& sk, double fps) {
  double sum = 0;
  long n = 0;
  const int J = sk.size();
  for (const char* name : {"LeftToe", "RightToe"}) {
    const int t = sk.find(name);
    if (t < 0) continue;
    for (int f = 1; f < c.frames; ++f) {
      Vec3 a = c.world[static_cast<size_t>(f - 1) * J + t], b = c.world[static_cast<size_t>(f) * J + t];
      double v = std::hypot(b.x - a.x, b.z - a.z) * fps;
      if (std::max(a.y, b.y) < 0.05 && v < 0.45) {
        sum += v * 100;
        ++n;
      }
    }
  }
  return n ? sum / n : 0;
}

// Mean over frames of the root's distance to the nearest path sample within +-1 s.
double trajectory_error(const Clipish& c, int J, double fps) {
  const int r = static_cast<int>(fps);
  double sum = 0;
  for (int f = 0; f < c.frames; ++f) {
    Vec3 h = c.world[static_cast<size_t>(f) * J];
    double best = 1e9;
    for (int g = std::max(0, f - r); g < std::min(c.frames, f + r + 1); ++g) best = std::min(best, std::hypot(h.x - c.path[g].x, h.z - c.path[g].z));
    sum += best;
  }
  return sum / std::max(1, c.frames);
}

double bone_error_pct(const std::vector<Vec3>& world, int frames, const Skeleton& sk) {
  const int J = sk.size();
  double sum = 0;
  long n = 0;
  for (int f = 0; f < frames; ++f)
    for (int j = 1; j < J; ++j) {
      double L = sk.bone_length[j];
      if (L <= 0) continue;
      sum += std::fabs(norm(world[static_cast<size_t>(f) * J + j] - world[static_cast<size_t>(f) * J + sk.parents[j]]) - L) / L;
      ++n;
    }
  return n ? 100 * sum / n : 0;
}

// Frechet distance between Gaussians fitted to two feature sets [N, D].
double frechet(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.size(0) < 2 || b.size(0) < 2) return NAN;
  using M = Eigen::MatrixXd;
  auto stats = [](const torch::Tensor& x, Eigen::VectorXd* mu, M* cov) {
    auto xd = x.to(torch::kDouble).contiguous();
    const int64_t n = xd.size(0), d = xd.size(1);
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(xd.data_ptr<double>(), n, d);
    *mu = X.colwise().mean();
    M c = X.rowwise() - mu->transpose();
    *cov = c.transpose() * c / double(n - 1);
  };
  Eigen::VectorXd m1, m2;
  M s1, s2;
  stats(a, &m1, &s1);
  stats(b, &m2, &s2);
  Eigen::SelfAdjointEigenSolver<M> e1(s1);
  M r1 = e1.eigenvectors() * e1.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() * e1.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<M> e2(r1 * s2 * r1);
  double tr_sqrt = e2.eigenvalues().cwiseMax(0).cwiseSqrt().sum();
  return (m1 - m2).squaredNorm() + s1.trace() + s2.trace() - 2 * tr_sqrt;
}

std::string fmt(double v, int prec = 2) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

Status run_gnuplot(const std::string& script) {
  FILE* p = popen("gnuplot 2>&1", "w");
  if (!p) return Status::error("cannot run gnuplot (install gnuplot-nox: scripts/deps.sh)");
  std::fwrite(script.data(), 1, script.size(), p);
  if (pclose(p) != 0) return Status::error("gnuplot failed");
  return Status();
}

}  // namespace

Status eval_run(const EvalOptions& o) {
  torch::manual_seed(7);
  train_set_threads(2);
  std::string bytes, mbytes;
  MG_TRY(file_read(o.data, &bytes));
  Dataset d;
  MG_TRY(dataset_parse(bytes, &d));
  MG_TRY(file_read(o.model, &mbytes));
  Model m;
  MG_TRY(model_load(reinterpret_cast<const uint8_t*>(mbytes.data()), mbytes.size(), &m));
  if (m.styles != d.styles) return Status::error("the model's styles differ from the dataset's; evaluate a model on its own data");
  const int J = d.num_joints(), S = static_cast<int>(d.styles.size()), W = o.window;
  const int iters = o.quick ? 60 : o.classifier_iters, seeds = o.quick ? 1 : o.seeds;
  TrainConfig tc;
  std::printf("eval: %s on %s: %d styles, window %d frames\n", o.model.c_str(), o.data.c_str(), S, W);

  // Real clips: training windows (all speed factors) for the classifier,
  // test clips (as captured) for everything else; the trainer's own builder.
  TrainData td_train = train_data_build(d, tc, W, false);
  TrainConfig tc_test = tc;
  tc_test.speed_factors = {1.0};
  TrainData td_test = train_data_build(d, tc_test, W, true);
  std::vector<float> mean, stdv;
  train_pose_stats(td_train, &mean, &stdv);
  std::vector<Clipish> train, test;
  for (const TrainData::Entry& e : td_train.entries) train.push_back({e.style, e.frames, e.world, e.path});
  for (const TrainData::Entry& e : td_test.entries) test.push_back({e.style, e.frames, e.world, e.path});
  if (test.empty()) return errorf("no test clip is at least %d frames long", W);
  if (o.quick && test.size() > 6) test.resize(6);
  std::vector<torch::Tensor> tw(S);
  for (const Clipish& c : train) {
    auto w = windows(c, J, W, mean, stdv);
    tw[c.style] = tw[c.style].defined() ? torch::cat({tw[c.style], w}) : w;
  }

  // Train the classifier, style-balanced.
  Classifier clf(3 * J, S);
  torch::optim::Adam opt(clf->parameters(), torch::optim::AdamOptions(1e-3));
  std::mt19937 rng(11);
  for (int it = 0; it < iters; ++it) {
    std::vector<torch::Tensor> xs;
    std::vector<int64_t> ys;
    for (int b = 0; b < 64; ++b) {
      int s = static_cast<int>(rng() % S);
      if (!tw[s].defined() || tw[s].size(0) == 0) continue;
      xs.push_back(tw[s][static_cast<int64_t>(rng() % tw[s].size(0))]);
      ys.push_back(s);
    }
    auto x = torch::stack(xs) + 0.02 * torch::randn({static_cast<int64_t>(xs.size()), 3 * J, W});
    auto loss = F::cross_entropy(clf->forward(x), torch::tensor(ys));
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  clf->eval();
  torch::NoGradGuard ng;

  // Classify a motion: mean softmax over its windows; features for the Frechet distance.
  auto classify = [&](const Clipish& c, torch::Tensor* feats) {
    auto w = windows(c, J, W, mean, stdv);
    if (w.size(0) == 0) return torch::Tensor();
    auto f = clf->features(w);
    if (feats) *feats = feats->defined() ? torch::cat({*feats, f}) : f;
    return F::softmax(clf->fc->forward(f), F::SoftmaxFuncOptions(1)).mean(0);
  };

  struct Tally {
    std::vector<std::vector<int>> confusion;
    std::vector<int> correct, total;
    double traj = 0, bone = 0, skate = 0, skate_clean = 0;
    int n = 0;
    torch::Tensor feats;
    std::vector<torch::Tensor> feats_style;
    explicit Tally(int S) : confusion(S, std::vector<int>(S, 0)), correct(S, 0), total(S, 0), feats_style(S) {}
    void add(int want, const torch::Tensor& p) {
      int got = static_cast<int>(p.argmax().item<int64_t>());
      confusion[want][got]++;
      total[want]++;
      if (got == want) correct[want]++;
    }
    double acc() const {
      int c = 0, t = 0;
      for (size_t i = 0; i < correct.size(); ++i) { c += correct[i]; t += total[i]; }
      return t ? 100.0 * c / t : NAN;
    }
  };
  Tally real(S), gen(S), shuf(S);
  for (const Clipish& c : test) {
    torch::Tensor f;
    auto p = classify(c, &f);
    if (!p.defined()) continue;
    real.add(c.style, p);
    real.feats = real.feats.defined() ? torch::cat({real.feats, f}) : f;
    real.feats_style[c.style] = real.feats_style[c.style].defined() ? torch::cat({real.feats_style[c.style], f}) : f;
    real.traj += trajectory_error(c, J, d.fps);
    real.bone += bone_error_pct(c.world, c.frames, d.skeleton);
    real.skate += foot_skate(c, d.skeleton, d.fps);
    real.n++;
  }

  // Generated: every test curve with every style (and the shuffled baseline).
  Walker walker;
  MG_TRY(walker.init(m));
  Walker walker_nc;  // same model, cleanup off, for the before/after skate
  std::mt19937 srng(5);
  auto generate = [&](const Clipish& c, const std::vector<float>& mix, uint32_t seed, bool cleanup, Walk* out) -> Status {
    CurveSamples cs;
    cs.position = c.path;
    cs.velocity.resize(c.path.size());
    std::vector<float> w(m.config.style_dim);
    style_w(walker.generator(), m, mix, seed, 1.0f, w.data());
    WalkOptions wo;
    wo.foot_cleanup = cleanup;
    return walker.generate(cs, w.data(), wo, out);
  };
  double diversity = 0;
  int div_n = 0;
  for (const Clipish& c : test) {
    for (int s = 0; s < S; ++s) {
      std::vector<float> mix(S, 0.f);
      mix[s] = 1;
      std::vector<Walk> per_seed;
      for (int k = 1; k <= seeds; ++k) {
        Walk wk, raw;
        MG_TRY(generate(c, mix, static_cast<uint32_t>(k), true, &wk));
        MG_TRY(generate(c, mix, static_cast<uint32_t>(k), false, &raw));
        Clipish g{s, wk.frames, wk.positions, c.path}, gr{s, raw.frames, raw.positions, c.path};
        torch::Tensor f;
        auto p = classify(g, &f);
        if (!p.defined()) continue;
        gen.add(s, p);
        gen.feats = gen.feats.defined() ? torch::cat({gen.feats, f}) : f;
        gen.feats_style[s] = gen.feats_style[s].defined() ? torch::cat({gen.feats_style[s], f}) : f;
        gen.traj += trajectory_error(g, J, d.fps);
        gen.bone += bone_error_pct(wk.raw, wk.frames, m.skeleton);
        gen.skate += foot_skate(gr, m.skeleton, d.fps);
        gen.skate_clean += foot_skate(g, m.skeleton, d.fps);
        gen.n++;
        per_seed.push_back(std::move(wk));
        // Shuffled baseline: a random style in, the wanted style as the label.
        std::vector<float> other(S, 0.f);
        other[srng() % S] = 1;
        Walk ws;
        MG_TRY(generate(c, other, static_cast<uint32_t>(k), true, &ws));
        Clipish gs{s, ws.frames, ws.positions, c.path};
        auto ps = classify(gs, nullptr);
        if (ps.defined()) shuf.add(s, ps);
      }
      for (size_t a = 0; a < per_seed.size(); ++a)
        for (size_t b = a + 1; b < per_seed.size(); ++b) {
          double sum = 0;
          for (size_t i = 0; i < per_seed[a].positions.size(); ++i) sum += norm(per_seed[a].positions[i] - per_seed[b].positions[i]);
          diversity += sum / per_seed[a].positions.size();
          ++div_n;
        }
    }
  }

  // ---- the paper's analyses -------------------------------------------------
  // Nearest styles in w-space (Euclidean between mean w).
  std::vector<std::vector<int>> nearest(S);
  for (int a = 0; a < S; ++a) {
    std::vector<std::pair<double, int>> dist;
    for (int b = 0; b < S; ++b) {
      if (a == b) continue;
      double s2 = 0;
      for (int k = 0; k < m.config.style_dim; ++k) s2 += std::pow(m.style_mean_w[a][k] - m.style_mean_w[b][k], 2);
      dist.push_back({std::sqrt(s2), b});
    }
    std::sort(dist.begin(), dist.end());
    for (int k = 0; k < 3 && k < static_cast<int>(dist.size()); ++k) nearest[a].push_back(dist[k].second);
  }
  // PCA of the mean w.
  auto Wm = torch::empty({S, m.config.style_dim});
  for (int s = 0; s < S; ++s) Wm[s] = torch::tensor(m.style_mean_w[s]);
  auto Wc = Wm - Wm.mean(0, true);
  auto svd = torch::linalg::svd(Wc, false, c10::nullopt);
  auto proj = torch::matmul(Wc, std::get<2>(svd).slice(0, 0, 2).t());
  auto sv = std::get<1>(svd);
  const double var2 = (sv.slice(0, 0, 2).pow(2).sum() / sv.pow(2).sum()).item<double>();
  // Interpolation between the two styles farthest apart in w, and one arithmetic example.
  int ia = 0, ib = 1;
  double far = -1;
  for (int a = 0; a < S; ++a)
    for (int b = a + 1; b < S; ++b) {
      double s2 = (Wm[a] - Wm[b]).pow(2).sum().item<double>();
      if (s2 > far) { far = s2; ia = a; ib = b; }
    }
  const Clipish& probe = test.front();
  std::vector<std::string> interp_rows;
  const float ratios[5][2] = {{0.8f, 0.2f}, {0.6f, 0.4f}, {0.5f, 0.5f}, {0.4f, 0.6f}, {0.2f, 0.8f}};  // 4:1 .. 1:4
  for (const auto& ab : ratios) {
    std::vector<float> mix(S, 0.f);
    mix[ia] = ab[0];
    mix[ib] = ab[1];
    Walk wk;
    MG_TRY(generate(probe, mix, 1, true, &wk));
    auto p = classify(Clipish{0, wk.frames, wk.positions, probe.path}, nullptr);
    char buf[200];
    std::snprintf(buf, sizeof buf, "| %.1f : %.1f | %.2f | %.2f | %s |", mix[ia], mix[ib], p[ia].item<double>(), p[ib].item<double>(),
                  d.styles[p.argmax().item<int64_t>()].c_str());
    interp_rows.push_back(buf);
  }
  std::string arith_text;
  {
    const char* A = m.style_index("old") >= 0 ? "old - normal + proud" : nullptr;
    std::string expr = A ? A : d.styles[0] + " - " + d.styles[1 % S] + " + " + d.styles[2 % S];
    std::vector<float> mix;
    MG_TRY(style_parse(m, expr, &mix));
    Walk wk;
    MG_TRY(generate(probe, mix, 1, true, &wk));
    auto p = classify(Clipish{0, wk.frames, wk.positions, probe.path}, nullptr);
    auto top = p.topk(3);
    arith_text = "`" + expr + "`: the classifier says ";
    for (int k = 0; k < 3; ++k)
      arith_text += (k ? ", " : "") + d.styles[std::get<1>(top)[k].item<int64_t>()] + " " + fmt(std::get<0>(top)[k].item<double>());
  }

  // ---- report ------------------------------------------------------------------
  std::system(("mkdir -p '" + o.out + "'").c_str());
  {  // PCA plot
    std::string dat = o.out + "/pca.dat", scr;
    std::string rows;
    for (int s = 0; s < S; ++s) rows += fmt(proj[s][0].item<double>(), 4) + " " + fmt(proj[s][1].item<double>(), 4) + " " + d.styles[s] + "\n";
    MG_TRY(file_write_atomic(dat, rows));
    scr = "set terminal pngcairo size 800,600\nset output '" + o.out + "/pca.png'\nset title 'Style vectors w (mean per style), PCA'\n"
          "set xlabel 'PC1'\nset ylabel 'PC2'\nunset key\nplot '" + dat + "' using 1:2 with points pt 7 ps 1.5, '' using 1:2:3 with labels offset 1,1\n";
    MG_TRY(run_gnuplot(scr));
    std::remove(dat.c_str());
  }
  {  // confusion matrix of generated clips
    std::string dat = o.out + "/confusion.dat", rows;
    for (int a = 0; a < S; ++a)
      for (int b = 0; b < S; ++b) rows += std::to_string(b) + " " + std::to_string(a) + " " + std::to_string(gen.total[a] ? double(gen.confusion[a][b]) / gen.total[a] : 0.0) + "\n";
    MG_TRY(file_write_atomic(dat, rows));
    std::string tics;
    for (int s = 0; s < S; ++s) tics += (s ? ", \"" : "\"") + d.styles[s] + "\" " + std::to_string(s);
    std::string scr = "set terminal pngcairo size 900,800\nset output '" + o.out + "/confusion.png'\nset title 'Generated clips: requested style (rows) vs classified (columns)'\n"
                      "set xtics (" + tics + ") rotate by 60 right\nset ytics (" + tics + ")\nset yrange [] reverse\nset cbrange [0:1]\n"
                      "plot '" + dat + "' using 1:2:3 with image notitle\n";
    MG_TRY(run_gnuplot(scr));
    std::remove(dat.c_str());
  }
  std::string r;
  r += "# Evaluation of `" + o.model + "`\n\nProduced by `mg eval --model " + o.model + " --data " + o.data + " --out " + o.out + "`" +
       (o.quick ? " --quick (CI smoke run: numbers are not meaningful)" : "") + ". Model: " + m.config.name + ", " +
       std::to_string(m.iterations) + " training iterations, " + std::to_string(S) + " styles. Test data: " + std::to_string(test.size()) +
       " held-out clips (the manifest's `test` split) at " + fmt(d.fps, 0) + " fps.\n\n";
  r += "## Definitions\n"
       "- **Style classifier**: a 3-layer 1-D conv net on path-frame poses (" + std::to_string(W) + "-frame windows, stride " +
       std::to_string(W / 4) + "), trained only on real training clips (" + std::to_string(iters) + " Adam steps, style-balanced), separate from the GAN's discriminator. A clip's class is the argmax of its mean window softmax.\n"
       "- **Generated clips**: every test clip's smoothed root path, walked in every style, " + std::to_string(seeds) + " noise seed(s) each.\n"
       "- **Shuffled baseline**: the same, but the model gets a random style while the requested one is the label.\n"
       "- **Trajectory error**: mean over frames of the distance (m) from the root (Hips, on the ground) to the nearest path sample within 1 s.\n"
       "- **Bone error**: mean |bone length - skeleton bone length| / skeleton bone length, in %, on the network's raw positions (before the rigid-skeleton solve).\n"
       "- **Foot skate**: mean horizontal toe speed (cm/s) over frames where a toe is below 5 cm and slower than 0.45 m/s.\n"
       "- **Frechet distance**: between Gaussians fitted to classifier features (128-d) of real test windows and generated windows.\n"
       "- **Diversity**: mean distance (m) between joint positions of walks with different seeds, same style and path.\n\n";
  r += "## Headline\n\n| | real test clips | model | shuffled-style baseline |\n|---|---|---|---|\n";
  r += "| style accuracy (%) | " + fmt(real.acc(), 1) + " | " + fmt(gen.acc(), 1) + " | " + fmt(shuf.acc(), 1) + " |\n";
  r += "| trajectory error (m) | " + fmt(real.traj / std::max(1, real.n), 3) + " | " + fmt(gen.traj / std::max(1, gen.n), 3) + " | - |\n";
  r += "| bone error (%) | " + fmt(real.bone / std::max(1, real.n), 2) + " | " + fmt(gen.bone / std::max(1, gen.n), 2) + " | - |\n";
  r += "| foot skate (cm/s) | " + fmt(real.skate / std::max(1, real.n), 1) + " | " + fmt(gen.skate / std::max(1, gen.n), 1) + " raw, " +
       fmt(gen.skate_clean / std::max(1, gen.n), 1) + " after cleanup | - |\n";
  r += "| Frechet distance (features) | 0 | " + fmt(frechet(real.feats, gen.feats), 2) + " | - |\n";
  r += "| diversity over seeds (m) | - | " + (div_n ? fmt(diversity / div_n, 3) : std::string("-")) + " | - |\n\n";
  r += "## Per style\n\n| style | real acc (%) | generated acc (%) | shuffled acc (%) | Frechet | nearest in w |\n|---|---|---|---|---|---|\n";
  for (int s = 0; s < S; ++s) {
    auto pct = [](const Tally& t, int s) { return t.total[s] ? fmt(100.0 * t.correct[s] / t.total[s], 0) : std::string("-"); };
    std::string near;
    for (int k : nearest[s]) near += (near.empty() ? "" : ", ") + d.styles[k];
    double fd = real.feats_style[s].defined() && gen.feats_style[s].defined() ? frechet(real.feats_style[s], gen.feats_style[s]) : NAN;
    r += "| " + d.styles[s] + " | " + pct(real, s) + " | " + pct(gen, s) + " | " + pct(shuf, s) + " | " + (std::isfinite(fd) ? fmt(fd, 1) : "-") + " | " + near + " |\n";
  }
  r += "\nPer-style Frechet distances use few windows (one or two test clips per style) and are noisy.\n\n";
  r += "## Confusion matrix (generated clips)\n\n![confusion](confusion.png)\n\n";
  r += "## Style map: PCA of the mean w per style\n\n![pca](pca.png)\n\nThe first two components hold " + fmt(100 * var2, 0) + " % of the variance.\n\n";
  r += "## Interpolation: " + d.styles[ia] + " to " + d.styles[ib] + " (the pair farthest apart in w)\n\n| " + d.styles[ia] + " : " + d.styles[ib] +
       " | p(" + d.styles[ia] + ") | p(" + d.styles[ib] + ") | top class |\n|---|---|---|---|\n";
  for (const std::string& row : interp_rows) r += row + "\n";
  r += "\n## Arithmetic\n\n" + arith_text + ".\n";
  MG_TRY(file_write_atomic(o.out + "/README.md", r));
  std::printf("eval: style accuracy real %.1f %%, generated %.1f %%, shuffled %.1f %%; trajectory %.3f m; bone %.2f %%; skate %.1f -> %.1f cm/s (real %.1f)\n",
              real.acc(), gen.acc(), shuf.acc(), gen.traj / std::max(1, gen.n), gen.bone / std::max(1, gen.n), gen.skate / std::max(1, gen.n),
              gen.skate_clean / std::max(1, gen.n), real.skate / std::max(1, real.n));
  std::printf("eval: wrote %s/README.md, confusion.png, pca.png\n", o.out.c_str());
  return Status();
}

}  // namespace mg
