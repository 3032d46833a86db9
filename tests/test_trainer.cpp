// Trainer tests (built only with LibTorch).
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>

#include "curve.h"
#include "dataset.h"
#include "distributed.h"
#include "export.h"
#include "gemm.h"
#include "generator.h"
#include "io.h"
#include "model.h"
#include "model_file.h"
#include "train.h"
// LibTorch's glog shim defines CHECK; Catch's must win in this file.
#undef CHECK
#include <catch2/catch.hpp>

#include "test_util.h"

namespace {

std::string tmp_dir(const std::string& name) {
  std::string d = std::string(MG_BINARY_DIR) + "/trainer_" + name;
  std::system(("rm -rf '" + d + "'").c_str());
  return d;
}

std::string tiny_dataset() {
  static std::string path;
  if (!path.empty()) return path;
  mg::Manifest m;
  REQUIRE(mg::manifest_load(src_path("tests/data/manifest_train.tsv"), &m).ok());
  mg::DatasetOptions o;
  o.skeleton_dir = src_path("data/skeletons");
  mg::DatasetBuild b;
  REQUIRE(mg::dataset_build(m, o, &b).ok());
  path = std::string(MG_BINARY_DIR) + "/trainer_dataset.safetensors";
  REQUIRE(mg::file_write_atomic(path, b.bytes).ok());
  return path;
}

// A quiet run of configs/tiny.json on the tiny dataset into a fresh folder.
mg::TrainOptions tiny_run(const std::string& name, long long iters) {
  mg::TrainOptions o;
  o.config_path = src_path("configs/tiny.json");
  o.data_path = tiny_dataset();
  o.quiet = true;
  o.run_dir = tmp_dir(name);
  o.iters = iters;
  return o;
}

std::vector<torch::Tensor> params(const std::string& run) {
  mg::RunState st;
  mg::Status s = mg::run_load(run, &st);
  INFO(s.message());
  REQUIRE(s.ok());
  std::vector<torch::Tensor> v;
  for (auto& p : st.g->parameters()) v.push_back(p.detach().clone());
  for (auto& p : st.d->parameters()) v.push_back(p.detach().clone());
  return v;
}

}  // namespace

TEST_CASE("trainer: generator tensor names are the core's contract", "[trainer]") {
  for (const char* cfg : {"configs/tiny.json", "configs/default.json", "configs/paper.json"}) {
    mg::RunConfig rc;
    REQUIRE(mg::run_config_parse(read_src(cfg), &rc).ok());
    mg::GenNet g(rc.model);
    auto named = g->named_parameters(true);
    std::vector<mg::TensorSpec> specs = mg::model_tensor_specs(rc.model);
    REQUIRE(named.size() == specs.size());
    int64_t total = 0;
    for (size_t i = 0; i < specs.size(); ++i) {
      INFO(cfg << " " << specs[i].name);
      CHECK(named[i].key() == specs[i].name);
      CHECK(named[i].value().sizes().vec() == specs[i].shape);
      total += named[i].value().numel();
    }
    CHECK(total == mg::model_parameters(rc.model));
  }
}

TEST_CASE("trainer: spectral norm's power iteration matches the SVD", "[trainer]") {
  torch::manual_seed(5);
  torch::nn::Module holder;
  auto w = torch::randn({12, 7, 5});
  mg::SpectralNorm sn;
  sn.init(holder, w, "w");
  for (int i = 0; i < 3000; ++i) sn.normalized(w, true);  // converges as (s2/s1)^(2k)
  double sigma = sn.sigma(w).item<double>();
  double ref = torch::linalg::svdvals(w.reshape({12, -1}), c10::nullopt)[0].item<double>();
  CHECK(sigma == Approx(ref).epsilon(1e-4));
  auto wn = sn.normalized(w, false);
  CHECK(torch::linalg::svdvals(wn.reshape({12, -1}), c10::nullopt)[0].item<double>() == Approx(1.0).epsilon(1e-3));
}

TEST_CASE("trainer: tiny config trains 30 steps with finite losses, export round-trips", "[trainer]") {
  mg::TrainOptions o;
  o.config_path = src_path("configs/tiny.json");
  o.data_path = tiny_dataset();
  o.run_dir = tmp_dir("tiny");
  o.quiet = true;
  mg::Status st = mg::train_run(o);
  INFO(st.message());
  REQUIRE(st.ok());
  std::string log;
  REQUIRE(mg::file_read(o.run_dir + "/log.csv", &log, mg::kMaxTextBytes).ok());
  int rows = 0;
  size_t pos = log.find('\n');
  while ((pos = log.find('\n', pos + 1)) != std::string::npos) ++rows;
  CHECK(rows == 6);  // every 5 of 30 iterations
  CHECK(log.find("nan") == std::string::npos);
  CHECK(log.find("inf") == std::string::npos);
  std::string svg;
  CHECK(mg::file_read(o.run_dir + "/loss.svg", &svg, mg::kMaxTextBytes).ok());
  CHECK(svg.find("<polyline") != std::string::npos);

  mg::RunState rs;
  REQUIRE(mg::run_load(o.run_dir, &rs).ok());
  CHECK(rs.iter == 30);
  std::string weights, golden;
  REQUIRE(mg::model_export_bytes(rs, false, 64, &weights, &golden).ok());
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(weights.data()), weights.size(), &m).ok());
  CHECK((m.styles == std::vector<std::string>{"happy", "sad"}));
  // Load the file back into a trainer module: same forward as the original.
  torch::NoGradGuard ng;
  mg::GenNet back(m.config);
  back->eval();
  for (auto& p : back->named_parameters(true)) {
    const std::vector<float>& v = m.tensor(p.key());
    p.value().copy_(torch::from_blob(const_cast<float*>(v.data()), p.value().sizes()));
  }
  auto f = torch::randn({1, 3, 64}), w = torch::randn({1, m.config.style_dim});
  CHECK(torch::allclose(back->forward(f, w), rs.g->forward(f, w)));
  std::string w16, g16;
  REQUIRE(mg::model_export_bytes(rs, true, 64, &w16, &g16).ok());
  CHECK(w16.size() < weights.size());
  mg::Model m16;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(w16.data()), w16.size(), &m16).ok());
  CHECK(m16.f16);
}

TEST_CASE("generator: a model wide enough for Winograd picks its tile by the planned frames and equals the eigen baseline", "[trainer][winograd]") {
  // Random weights (0 iterations) of a model whose decoder convs have 64
  // input channels: the portable backend runs them in Winograd form natively.
  const std::string cfg = tmp_dir("wide") + ".json";
  REQUIRE(mg::file_write_atomic(cfg, R"({"model": {"name": "wide", "widths": [64, 64, 64], "joint_up": [3, 3], "kernel": 5, "style_dim": 8,
    "z_dim": 4, "embed_dim": 8, "mlp_layers": 2, "window": 32, "fps": 15},
    "train": {"batch": 2, "iters": 0, "disc_widths": [8, 8, 8, 8], "checkpoint_minutes": 60, "speed_factors": [1.0], "threads": 1,
    "seed": 5, "license": "test model"}})").ok());
  mg::TrainOptions o = tiny_run("wide", 0);
  o.config_path = cfg;
  REQUIRE(mg::train_run(o).ok());
  mg::RunState rs;
  REQUIRE(mg::run_load(o.run_dir, &rs).ok());
  std::string weights, golden;
  REQUIRE(mg::model_export_bytes(rs, false, 16, &weights, &golden).ok());
  mg::Model m;
  REQUIRE(mg::model_load(reinterpret_cast<const uint8_t*>(weights.data()), weights.size(), &m).ok());
  const int rows = m.config.input_rows();
  std::vector<float> w(m.config.style_dim);
  for (int k = 0; k < m.config.style_dim; ++k) w[k] = std::cos(k * 0.7f);
  for (int planned : {192, 256}) {
    // F(6, 5) on AVX-512 for a pass planned at other than a power of two frames, else F(4, 5).
    const int expect_m = mg::kVL == 16 && planned == 192 ? 6 : 4;
    std::vector<float> feat(static_cast<size_t>(rows) * planned);
    for (size_t i = 0; i < feat.size(); ++i) feat[i] = std::sin(i * 0.1f) * (i < static_cast<size_t>(planned) ? 1.5f : 0.3f);
    mg::Generator ref, g;
    REQUIRE(ref.init(m, planned, mg::Backend::Eigen).ok());
    REQUIRE(g.init(m, planned, mg::Backend::Portable, 1).ok());
    INFO("planned " << planned);
    CHECK(g.winograd_m() == expect_m);
    for (int t : {planned, 64}) {  // the full pass, then a shorter one in the same plan
      REQUIRE(ref.forward(feat.data(), t, w.data()).ok());
      REQUIRE(g.forward(feat.data(), t, w.data()).ok());
      const float* a = g.output();
      const float* b = ref.output();
      double scale = 0, worst = 0;
      const int n = m.config.out_channels() * t;
      for (int i = 0; i < n; ++i) scale = std::max(scale, static_cast<double>(std::fabs(b[i])));
      for (int i = 0; i < n; ++i) worst = std::max(worst, std::fabs(a[i] - b[i]) / scale);
      INFO("frames " << t << ": worst error " << worst << " of the output's largest value");
      CHECK(worst <= 2e-5);
    }
  }
}

TEST_CASE("trainer: resume after an interruption continues exactly", "[trainer]") {
  const std::string data = tiny_dataset();
  mg::TrainOptions a;
  a.config_path = src_path("configs/tiny.json");
  a.data_path = data;
  a.quiet = true;
  a.run_dir = tmp_dir("resume_a");
  a.iters = 12;
  REQUIRE(mg::train_run(a).ok());  // "interrupted" at 12
  a.resume = true;
  a.iters = 20;
  REQUIRE(mg::train_run(a).ok());  // resumed to 20
  mg::TrainOptions b = a;
  b.resume = false;
  b.run_dir = tmp_dir("resume_b");
  REQUIRE(mg::train_run(b).ok());  // straight to 20
  auto pa = params(a.run_dir), pb = params(b.run_dir);
  REQUIRE(pa.size() == pb.size());
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i] - pb[i]).abs().max().item<double>());
  INFO("max parameter difference " << worst);
  CHECK(worst < 1e-5);
  std::string la, lb;
  REQUIRE(mg::file_read(a.run_dir + "/log.csv", &la, mg::kMaxTextBytes).ok());
  REQUIRE(mg::file_read(b.run_dir + "/log.csv", &lb, mg::kMaxTextBytes).ok());
  // The losses logged at iteration 20 (the columns after the iteration and the wall-clock seconds).
  auto losses_at_20 = [](const std::string& log) {
    std::string line = log.substr(log.rfind("\n20,") + 1);
    line = line.substr(0, line.find('\n'));
    return line.substr(line.find(',', line.find(',') + 1));
  };
  CHECK(losses_at_20(la) == losses_at_20(lb));
}

TEST_CASE("trainer: --from starts a second stage with new training settings, same model", "[trainer]") {
  const std::string data = tiny_dataset();
  mg::TrainOptions a;
  a.config_path = src_path("configs/tiny.json");
  a.data_path = data;
  a.quiet = true;
  a.run_dir = tmp_dir("stage_a");
  a.iters = 10;
  REQUIRE(mg::train_run(a).ok());
  // Stage 2: the tiny config plus the diversity term, to 16 iterations.
  std::string text;
  REQUIRE(mg::file_read(a.config_path, &text, mg::kMaxTextBytes).ok());
  const std::string key = "\"train\": {";
  REQUIRE(text.find(key) != std::string::npos);
  text.replace(text.find(key), key.size(), key + "\"w_div\": 1.0, \"div_cap\": 0.2, ");
  const std::string cdir = tmp_dir("stage_cfg");
  REQUIRE(std::system(("mkdir -p '" + cdir + "'").c_str()) == 0);
  const std::string cfg2 = cdir + "/tiny_div.json";
  REQUIRE(mg::file_write_atomic(cfg2, text).ok());
  mg::TrainOptions b = a;
  b.config_path = cfg2;
  b.from = a.run_dir;
  b.run_dir = tmp_dir("stage_b");
  b.iters = 16;
  REQUIRE(mg::train_run(b).ok());
  mg::RunState st;
  REQUIRE(mg::run_load(b.run_dir, &st).ok());
  CHECK(st.iter == 16);
  CHECK(st.cfg.train.w_div == 1.0);
  std::string log;
  REQUIRE(mg::file_read(b.run_dir + "/log.csv", &log, mg::kMaxTextBytes).ok());
  CHECK(log.find("\n10,") != std::string::npos);  // stage 1's rows carried over
  CHECK(log.find("\n16,") != std::string::npos);
  // A different model section is refused with a message.
  std::string other;
  REQUIRE(mg::file_read(src_path("configs/default.json"), &other, mg::kMaxTextBytes).ok());
  const std::string cfg3 = cdir + "/default.json";
  REQUIRE(mg::file_write_atomic(cfg3, other).ok());
  mg::TrainOptions c = b;
  c.config_path = cfg3;
  c.run_dir = tmp_dir("stage_c");
  mg::Status st3 = mg::train_run(c);
  REQUIRE_FALSE(st3.ok());
  CHECK_THAT(st3.message(), Catch::Matchers::Contains("model section differs"));
}

namespace {

const std::string kCommon = " train --config '" + src_path("configs/tiny.json") + "' --batch 8 ";

std::string train_cmd(const std::string& env, const std::string& out, const std::string& extra, const std::string& iters = "20") {
  return "OPENBLAS_NUM_THREADS=1 " + env + " timeout 120 '" + std::string(MG_BIN) + "'" + kCommon + "--iters " + iters + " --data '" + tiny_dataset() +
         "' --out '" + out + "' " + extra;
}

// |update(run) - update(one process, combined batch)| / |update|. Adam turns
// float-rounding noise in near-zero gradients into full-size steps, so the
// whole update is compared, not single weights.
double update_difference(const std::string& run) {
  // Per process (CTest runs these test cases in parallel processes), removed when it exits.
  struct Runs {
    std::string one, init;
    ~Runs() {
      if (!one.empty()) std::system(("rm -rf '" + one + "' '" + init + "'").c_str());
    }
  };
  static Runs runs;
  std::string &one = runs.one, &init = runs.init;
  if (one.empty()) {
    one = tmp_dir("dist_one_" + std::to_string(getpid()));
    init = tmp_dir("dist_init_" + std::to_string(getpid()));
    REQUIRE(std::system((train_cmd("", one, "") + " > /dev/null 2>&1").c_str()) == 0);
    REQUIRE(std::system((train_cmd("", init, "", "0") + " > /dev/null 2>&1").c_str()) == 0);
  }
  auto p0 = params(init), pa = params(one), pb = params(run);
  REQUIRE(pa.size() == pb.size());
  double diff = 0, upd = 0;
  for (size_t i = 0; i < pa.size(); ++i) {
    diff += (pa[i] - pb[i]).pow(2).sum().item<double>();
    upd += (pa[i] - p0[i]).pow(2).sum().item<double>();
  }
  REQUIRE(upd > 0);
  return std::sqrt(diff / upd);
}

int test_port(int k) { return 20000 + static_cast<int>((getpid() * 7 + k * 131) % 20000); }

// Runs `a` in the background and `b` in the foreground; both exit codes.
std::pair<int, int> run_pair(const std::string& a, const std::string& b) {
  const std::string rc = std::string(MG_BINARY_DIR) + "/trainer_pair_rc";
  std::remove(rc.c_str());
  int fg = std::system(("({ " + a + "; } > /dev/null 2>&1; echo $? > '" + rc + "') & { " + b + "; } > /dev/null 2>&1; st=$?; wait; exit $st").c_str());
  std::string text;
  mg::file_read(rc, &text, 100);
  return {std::atoi(text.c_str()), WEXITSTATUS(fg)};
}

// Both ranks of `run` ended well, and its update is that of one process.
void check_ranks_match_one(const std::string& run, std::pair<int, int> rc) {
  CHECK(rc.first == 0);
  REQUIRE(rc.second == 0);
  const double rel = update_difference(run);
  INFO("|update(ranks) - update(1 process)| / |update| = " << rel);
  CHECK(rel < 0.05);
}

}  // namespace

TEST_CASE("trainer: 2 processes on localhost match 1 process with the combined batch", "[trainer][distributed]") {
  const std::string two = tmp_dir("dist_two"), port = std::to_string(test_port(1));
  const std::string cmd = train_cmd("", two, "--world-size 2 --master-port " + port);
  check_ranks_match_one(two, run_pair(cmd + " --rank 1", cmd + " --rank 0"));
}

TEST_CASE("trainer: a run of 2 ranks resumes as 1 process and ends where one process would", "[trainer][distributed]") {
  const std::string run = tmp_dir("dist_resume"), port = std::to_string(test_port(7));
  const std::string cmd = train_cmd("", run, "--world-size 2 --master-port " + port, "10");
  auto [r1, r0] = run_pair(cmd + " --rank 1", cmd + " --rank 0");
  CHECK(r1 == 0);
  REQUIRE(r0 == 0);
  REQUIRE(std::system(("OPENBLAS_NUM_THREADS=1 timeout 120 '" + std::string(MG_BIN) + "' train --resume --iters 20 --out '" + run +
                       "' --data '" + tiny_dataset() + "' > /dev/null 2>&1").c_str()) == 0);
  const double rel = update_difference(run);
  INFO("relative update difference " << rel);
  CHECK(rel < 0.05);
}

TEST_CASE("trainer: ranks from the environment meet at MASTER_ADDR 127.0.0.2", "[trainer][distributed]") {
  // Nothing in the test sets --master-addr: both ranks take it from the
  // environment. (rank 0's store listens on every local address, so only the
  // namespace test below proves that no rank dials 127.0.0.1 regardless.)
  const std::string two = tmp_dir("dist_env"), env = "MASTER_ADDR=127.0.0.2 MASTER_PORT=" + std::to_string(test_port(2)) + " WORLD_SIZE=2";
  const std::string log = two + ".log";
  auto [r1, r0] = run_pair(train_cmd(env + " RANK=1", two, ""), train_cmd(env + " RANK=0", two, "2> '" + log + "'"));
  CHECK(r1 == 0);
  REQUIRE(r0 == 0);
  std::string err;
  mg::file_read(log, &err, 1 << 20);
  INFO(err);
  CHECK(err.find("train: world size 2, rank 0, master 127.0.0.2:") != std::string::npos);
  const double rel = update_difference(two);
  INFO("relative update difference " << rel);
  CHECK(rel < 0.05);
}

TEST_CASE("trainer: torchrun launches mg train as 2 ranks that match 1 process", "[trainer][distributed]") {
  if (std::system("/usr/bin/python3 -c 'import torch.distributed.run' > /dev/null 2>&1") != 0) {
    WARN("skipped: /usr/bin/python3 with torch.distributed.run (python3-torch) is not installed");
    return;
  }
  const std::string run = tmp_dir("dist_torchrun"), logs = tmp_dir("dist_torchrun_logs");
  // Debian's torch 1.13 under Python 3.11 crashes with the default --redirects 0.
  const std::string cmd = "OPENBLAS_NUM_THREADS=1 timeout 120 /usr/bin/python3 -m torch.distributed.run --no_python --nproc_per_node 2 "
                          "--redirects 1 --tee 2 --log_dir '" + logs + "' --master_addr 127.0.0.1 --master_port " + std::to_string(test_port(3)) +
                          " '" + std::string(MG_BIN) + "'" + kCommon + "--iters 20 --data '" + tiny_dataset() + "' --out '" + run + "' > '" + logs + ".out' 2>&1";
  const int rc = std::system(cmd.c_str());
  std::string out;
  mg::file_read(logs + ".out", &out, 1 << 20);
  INFO(out);
  REQUIRE(rc == 0);
  CHECK(out.find("world size 2, rank 0, master 127.0.0.1:") != std::string::npos);
  const double rel = update_difference(run);
  INFO("relative update difference " << rel);
  CHECK(rel < 0.05);
}

TEST_CASE("trainer: ranks in two network namespaces meet over a veth pair", "[trainer][distributed]") {
  const std::string tag = std::to_string(getpid() % 100000), a = "mgA" + tag, b = "mgB" + tag, va = "mgva" + tag, vb = "mgvb" + tag;
  auto sh = [](const std::string& c) { return std::system((c + " > /dev/null 2>&1").c_str()); };
  if (geteuid() != 0 || sh("ip netns add " + a) != 0) {
    WARN("skipped: needs root and `ip netns` (the loopback tests above still run)");
    return;
  }
  struct Cleanup {
    std::function<void()> f;
    ~Cleanup() { f(); }
  } cleanup{[&] { sh("ip netns del " + a + "; ip netns del " + b); }};
  REQUIRE(sh("ip netns add " + b) == 0);
  REQUIRE(sh("ip link add " + va + " type veth peer name " + vb) == 0);
  REQUIRE(sh("ip link set " + va + " netns " + a + " && ip link set " + vb + " netns " + b) == 0);
  REQUIRE(sh("ip -n " + a + " addr add 10.213.7.1/24 dev " + va + " && ip -n " + a + " link set " + va + " up && ip -n " + a + " link set lo up") == 0);
  REQUIRE(sh("ip -n " + b + " addr add 10.213.7.2/24 dev " + vb + " && ip -n " + b + " link set " + vb + " up && ip -n " + b + " link set lo up") == 0);
  // Rank 1's namespace has its own loopback: rank 0's store is only at 10.213.7.1.
  const std::string two = tmp_dir("dist_netns"), env = "MASTER_ADDR=10.213.7.1 MASTER_PORT=" + std::to_string(test_port(4)) + " WORLD_SIZE=2";
  check_ranks_match_one(two, run_pair("ip netns exec " + b + " env " + train_cmd(env + " RANK=1", two, "--dist-timeout 30"),
                                      "ip netns exec " + a + " env " + train_cmd(env + " RANK=0", two, "--dist-timeout 30")));
}

TEST_CASE("trainer: a rank that dies or never comes stops the others with an error", "[trainer][distributed]") {
  const std::string run = tmp_dir("dist_dead"), port = std::to_string(test_port(5));
  const std::string cmd = "'" + std::string(MG_BIN) + "' train --config '" + src_path("configs/tiny.json") + "' --data '" +
                          tiny_dataset() + "' --iters 100000000 --batch 8 --world-size 2 --master-port " + port + " --dist-timeout 20 --out '";
  const std::string log = run + ".log", killed_at = run + ".killed";
  // Rank 1 is killed mid-run: once rank 0's progress shows iterations (at
  // most 60 s; a fixed 3 s was before the ranks met on a loaded machine),
  // noting the time of the kill. (mg execs mg-torch in the same process, so
  // $p is the training process.)
  std::remove(log.c_str());
  auto [r1, r0] = run_pair("{ OPENBLAS_NUM_THREADS=1 " + cmd + run + "_1' --rank 1 & p=$!; for i in $(seq 600); do grep -q 'it/s' '" + log +
                               "' 2>/dev/null && break; sleep 0.1; done; date +%s.%N > '" + killed_at + "'; kill -9 $p; wait $p; }",
                           "OPENBLAS_NUM_THREADS=1 timeout 100 " + cmd + run + "' --rank 0 2> '" + log + "'");
  const double ended = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::string err, kill_text;
  mg::file_read(log, &err, 1 << 20);
  mg::file_read(killed_at, &kill_text, 64);
  INFO(err);
  CHECK(r0 == 1);  // an error, not the 124 of timeout
  CHECK(ended - std::atof(kill_text.c_str()) < 25);  // within the 20 s timeout of the peer's death
  CHECK(err.find("rank 0: iteration") != std::string::npos);
  CHECK(err.find("a peer stopped") != std::string::npos);
  // A peer that never arrives: rank 0 alone gives up after the timeout.
  // While it waits, its SIGPIPE is ignored: a write to a dead peer's socket must fail into that
  // error, not kill the rank (exit 141, which the kill above can race into).
  const auto t1 = std::chrono::steady_clock::now();
  const std::string ign = run + ".sigign";
  const int rc = std::system(("OPENBLAS_NUM_THREADS=1 '" + std::string(MG_BIN) + "' train --config '" + src_path("configs/tiny.json") + "' --data '" + tiny_dataset() +
                              "' --iters 5 --world-size 2 --rank 0 --master-port " + std::to_string(test_port(6)) + " --dist-timeout 3 --out '" + run +
                              "_alone' 2> '" + log + "' & p=$!; rm -f '" + ign + "'; for i in $(seq 1200); do st=$(cat /proc/$p/status 2>/dev/null) || break; " +
                              "echo \"$st\" | grep -q '^State:.*zombie' && break; v=$(echo \"$st\" | sed -n 's/^SigIgn:\\s*//p'); if [ $((0x$v & 4096)) -ne 0 ]; then echo pipe > '" + ign + "'; fi; sleep 0.05; done; wait $p")
                                 .c_str());
  std::string ignored;
  mg::file_read(ign, &ignored, 64);
  CHECK(ignored == "pipe\n");
  mg::file_read(log, &err, 1 << 20);
  INFO(err);
  CHECK(WEXITSTATUS(rc) == 1);
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() < 20);
  CHECK(err.find("rendezvous at 127.0.0.1:") != std::string::npos);
}

TEST_CASE("trainer: world size, rank and master come from torchrun's or SLURM's environment", "[trainer][distributed]") {
  const char* vars[] = {"RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT", "SLURM_PROCID", "SLURM_NTASKS", "SLURM_LOCALID",
                        "SLURM_JOB_NODELIST", "TORCHELASTIC_USE_AGENT_STORE", "GLOO_SOCKET_IFNAME"};
  auto clear = [&] {
    for (const char* v : vars) unsetenv(v);
  };
  clear();
  mg::DistOptions o;
  REQUIRE(mg::dist_options_resolve(mg::DistCli(), &o).ok());
  CHECK(o.world_size == 1);
  CHECK(o.rank == 0);
  CHECK(o.master_addr == "127.0.0.1");
  CHECK(o.master_port == 29500);
  setenv("RANK", "3", 1);
  setenv("WORLD_SIZE", "4", 1);
  setenv("MASTER_ADDR", "10.1.2.3", 1);
  setenv("MASTER_PORT", "1234", 1);
  setenv("TORCHELASTIC_USE_AGENT_STORE", "True", 1);
  REQUIRE(mg::dist_options_resolve(mg::DistCli(), &o).ok());
  CHECK(o.rank == 3);
  CHECK(o.world_size == 4);
  CHECK(o.master_addr == "10.1.2.3");
  CHECK(o.master_port == 1234);
  CHECK(o.agent_store);
  mg::DistCli cli;
  cli.rank = 1;
  cli.master_addr = "10.9.9.9";
  REQUIRE(mg::dist_options_resolve(cli, &o).ok());  // the command line wins
  CHECK(o.rank == 1);
  CHECK(o.master_addr == "10.9.9.9");
  cli.rank = 4;
  mg::Status st = mg::dist_options_resolve(cli, &o);
  CHECK(st.message().find("rank 4 is outside a world of 4") != std::string::npos);
  setenv("RANK", "x1", 1);
  CHECK(mg::dist_options_resolve(mg::DistCli(), &o).message().find("RANK") != std::string::npos);
  clear();
  setenv("RANK", "0", 1);
  CHECK(mg::dist_options_resolve(mg::DistCli(), &o).message().find("not WORLD_SIZE") != std::string::npos);
  clear();
  setenv("SLURM_PROCID", "5", 1);
  setenv("SLURM_NTASKS", "8", 1);
  setenv("SLURM_JOB_NODELIST", "gpu[07-08,11],login1", 1);
  REQUIRE(mg::dist_options_resolve(mg::DistCli(), &o).ok());
  CHECK(o.rank == 5);
  CHECK(o.world_size == 8);
  CHECK(o.master_addr == "gpu07");
  CHECK(o.source == "SLURM environment");
  clear();
  CHECK(mg::slurm_first_host("node1") == "node1");
  CHECK(mg::slurm_first_host("a,b") == "a");
  CHECK(mg::slurm_first_host("n[3-5]") == "n3");
  std::string local;
  REQUIRE(mg::local_address_towards("127.0.0.2", 29500, &local).ok());
  CHECK(local.rfind("127.", 0) == 0);
  CHECK_FALSE(mg::local_address_towards("no-such-host.invalid", 1, &local).ok());
}

// Random yaw augmentation is built in: poses and inputs live in the path's
// frame, so a clip turned by any yaw gives the same training windows.
TEST_CASE("trainer: training windows are invariant to the clip's yaw", "[trainer]") {
  std::string bytes;
  REQUIRE(mg::file_read(tiny_dataset(), &bytes, mg::kMaxTextBytes).ok());
  mg::Dataset d, r;
  REQUIRE(mg::dataset_parse(bytes, &d).ok());
  r = d;
  const double yaw = 2.1, c = std::cos(yaw), s = std::sin(yaw);
  const size_t N = d.root.size() / 3, J = d.num_joints();
  for (size_t f = 0; f < N; ++f) {
    float* rt = &r.root[3 * f];
    const float x = rt[0], z = rt[2];
    rt[0] = static_cast<float>(c * x + s * z);
    rt[2] = static_cast<float>(-s * x + c * z);
    for (size_t j = 0; j < J; ++j) {
      float* p = &r.positions[(f * J + j) * 3];
      const float px = p[0], pz = p[2];
      p[0] = static_cast<float>(c * px + s * pz);
      p[2] = static_cast<float>(-s * px + c * pz);
    }
  }
  for (size_t k = 0; k < d.clips.size(); ++k) {
    mg::TrainData::Entry a, b;
    mg::clip_to_path_frame(d, d.clips[k], 1.25, 6, &a);
    mg::clip_to_path_frame(r, r.clips[k], 1.25, 6, &b);
    REQUIRE(a.frames == b.frames);
    double worst = 0;
    for (size_t i = 0; i < a.pose.size(); ++i) worst = std::max(worst, static_cast<double>(std::fabs(a.pose[i] - b.pose[i])));
    for (size_t i = 0; i < a.feat.size(); ++i) worst = std::max(worst, static_cast<double>(std::fabs(a.feat[i] - b.feat[i])));
    CHECK(worst < 1e-4);
  }
}

// Issue 14 (16): 4 flipped bytes at 60 % of checkpoint.pt resumed silently;
// 64 loaded and then diverged; `mg export` of the damaged run succeeded.
TEST_CASE("trainer: a damaged checkpoint is refused by resume and export", "[trainer][hostile]") {
  mg::TrainOptions a = tiny_run("damaged", 4);
  REQUIRE(mg::train_run(a).ok());
  const std::string ck = a.run_dir + "/checkpoint.pt";
  std::string good;
  REQUIRE(mg::file_read(ck, &good, mg::kMaxDatasetBytes).ok());
  CHECK(good.compare(0, 16, "mg-checkpoint 1 ") == 0);
  for (size_t flips : {size_t(4), size_t(64)}) {
    std::string bad = good;
    for (size_t k = 0; k < flips; ++k) bad[bad.size() * 6 / 10 + k] = static_cast<char>(bad[bad.size() * 6 / 10 + k] ^ 0x10);
    REQUIRE(mg::file_write_atomic(ck, bad).ok());
    mg::TrainOptions r = a;
    r.resume = true;
    r.iters = 6;
    mg::Status st = mg::train_run(r);
    INFO(flips << " flipped: " << st.message());
    CHECK_THAT(st.message(), Catch::Contains("damaged") && Catch::Contains("checksum"));
    mg::ExportOptions e;
    e.run_dir = a.run_dir;
    e.out = a.run_dir + "/export.safetensors";
    CHECK_THAT(mg::model_export(e).message(), Catch::Contains("damaged"));
  }
  REQUIRE(mg::file_write_atomic(ck, good.substr(0, good.size() - 100)).ok());
  mg::RunState rs;
  CHECK_THAT(mg::run_load(a.run_dir, &rs).message(), Catch::Contains("truncated"));
  REQUIRE(mg::file_write_atomic(ck, good).ok());
  CHECK(mg::run_load(a.run_dir, &rs).ok());
}

// Issue 14 (8, 9): --batch bypassed the config's range (2e9 reached 15 GB);
// the bench's training step aborted on a negative batch.
TEST_CASE("trainer: batch sizes outside [1, 4096] are refused before anything is allocated", "[trainer][hostile]") {
  mg::TrainOptions o = tiny_run("batch", -1);
  o.batch = 2000000000;
  CHECK_THAT(mg::train_run(o).message(), Catch::Contains("outside [1, 4096]"));
  mg::Skeleton skel;
  REQUIRE(mg::skeleton_parse(read_src("data/skeletons/canonical.tsv"), &skel).ok());
  double ms = 0;
  for (int b : {-4, 0, 4097})
    CHECK_THAT(mg::train_bench_step(read_src("configs/tiny.json"), skel, b, 1, 4, &ms).message(), Catch::Contains("--batch"));
  mg::RunConfig rc;
  std::string cfg = read_src("configs/tiny.json");
  REQUIRE(cfg.find("\"seed\": 3") != std::string::npos);
  cfg.replace(cfg.find("\"seed\": 3"), 9, "\"seed\": 1e300");
  CHECK_THAT(mg::run_config_parse(cfg, &rc).message(), Catch::Contains("'seed'"));
}

// The stance-weighted foot loss (TrainConfig::foot_stance) on the two real
// takes: their phase says which foot is down, their planted toes barely
// move; the same takes with the toes dragged along with the body, or the
// feet stood on tiptoe, cost far more.
TEST_CASE("trainer: stance table from real takes, and the foot loss sees dragged and tiptoe feet", "[trainer]") {
  std::string bytes;
  REQUIRE(mg::file_read(tiny_dataset(), &bytes, mg::kMaxTextBytes).ok());
  mg::Dataset d;
  REQUIRE(mg::dataset_parse(bytes, &d).ok());
  mg::TrainConfig tc;
  tc.speed_factors = {1.0};
  const mg::TrainData td = mg::train_data_build(d, tc, 16, false);
  const int S = static_cast<int>(d.styles.size()), B = mg::kStanceBins;
  const std::vector<float> table = mg::train_stance_table(td, d.skeleton, d.fps, S);
  REQUIRE(table.size() == static_cast<size_t>(S * 2 * B));
  for (int s = 0; s < S; ++s)
    for (int b : {2, 3, 4}) {  // a fifth of a cycle after each foot is furthest ahead, it is down and the other up
      INFO(d.styles[s] << " bin " << b);
      CHECK(table[(s * 2 + 0) * B + b] > 0.9f);
      CHECK(table[(s * 2 + 1) * B + b] < 0.1f);
      CHECK(table[(s * 2 + 1) * B + b + B / 2] > 0.9f);
      CHECK(table[(s * 2 + 0) * B + b + B / 2] < 0.1f);
    }
  auto stance = torch::from_blob(const_cast<float*>(table.data()), {S, 2, B}, torch::kFloat);
  const mg::GaitJoints gj = mg::gait_joints(d.skeleton);
  const int J = d.num_joints();
  auto mean = torch::zeros({3 * J}), stdv = torch::ones({3 * J});
  for (const mg::TrainData::Entry& e : td.entries) {
    const int T = e.frames;
    auto pose = torch::from_blob(const_cast<float*>(e.pose.data()), {T, 3 * J}).t().unsqueeze(0).clone();
    auto feat = torch::cat({torch::from_blob(const_cast<float*>(e.feat.data()), {T, mg::kPathFeatures}).t(),
                            torch::from_blob(const_cast<float*>(e.phase.data()), {T, mg::kPhaseFeatures}).t()}, 0).unsqueeze(0);
    auto style = torch::full({1}, e.style, torch::kLong);
    const double real = mg::foot_loss(pose, feat, mean, stdv, d.skeleton, d.fps, style, stance).item<double>();
    auto dragged = pose.clone(), tiptoe = pose.clone();
    for (int k = 0; k < 2; ++k) {
      const int toe = gj.toe[k], ankle = gj.ankle[k];
      dragged.slice(1, 3 * toe, 3 * toe + 3).copy_(pose.slice(1, 3 * toe, 3 * toe + 3).select(2, 0).unsqueeze(2).expand({1, 3, T}));
      auto foot = pose.slice(1, 3 * ankle, 3 * ankle + 3) - pose.slice(1, 3 * toe, 3 * toe + 3);
      auto up = torch::zeros_like(foot);
      up.select(1, 1).copy_((foot * foot).sum(1).sqrt());
      tiptoe.slice(1, 3 * ankle, 3 * ankle + 3).copy_(pose.slice(1, 3 * toe, 3 * toe + 3) + up);  // ankle straight above the toe
    }
    const double drag = mg::foot_loss(dragged, feat, mean, stdv, d.skeleton, d.fps, style, stance).item<double>();
    const double point = mg::foot_loss(tiptoe, feat, mean, stdv, d.skeleton, d.fps, style, stance).item<double>();
    INFO(d.styles[e.style] << ": real " << real << " dragged " << drag << " tiptoe " << point);
    CHECK(real < 0.15);  // happy 0.09, sad 0.03
    CHECK(drag > real + 0.3);
    CHECK(point > real + 0.01);
    // The hover term: a planted toe raised 4 cm (still on the ground plane)
    // costs it; the real walk, which lifts and lands its toes moving, hardly.
    auto raised = pose.clone();
    for (int k = 0; k < 2; ++k) {
      auto y = raised.select(1, 3 * gj.toe[k] + 1);
      y.copy_(torch::where(y < 0.02, y + 0.04, y));
    }
    auto hover = [&](const torch::Tensor& p) {
      return mg::foot_loss(p, feat, mean, stdv, d.skeleton, d.fps, style, stance, 1, 30).item<double>() -
             mg::foot_loss(p, feat, mean, stdv, d.skeleton, d.fps, style, stance, 1, 0).item<double>();
    };
    const double h_real = hover(pose), h_raised = hover(raised);
    INFO("hover term: real " << h_real << ", toes raised in place " << h_raised);
    CHECK(h_real < 0.3);  // happy 0.13 (its takes hover in 1.1 % of toe frames)
    CHECK(h_raised > 10 * std::max(h_real, 0.01));
  }
}
