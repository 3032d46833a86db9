#include <catch2/catch.hpp>
#include <cmath>

#include "gemm.h"
#include "parallel.h"
#include "generator.h"
#include "model_file.h"
#include "safetensors.h"
#include "winograd.h"
#include "test_util.h"

namespace {

struct Golden {
  std::string bytes;
  mg::StFile f;
  std::vector<float> get(const std::string& n) const {
    std::vector<float> v;
    const mg::StTensor* t = f.find(n);
    REQUIRE(t != nullptr);
    REQUIRE(mg::safetensors_to_f32(f, *t, &v).ok());
    return v;
  }
};

Golden load_golden(const std::string& rel) {
  Golden g;
  g.bytes = read_src(rel);
  REQUIRE(mg::safetensors_parse(reinterpret_cast<const uint8_t*>(g.bytes.data()), g.bytes.size(), &g.f).ok());
  return g;
}

mg::Model load_model(const std::string& rel, std::string* keep) {
  *keep = read_src(rel);
  mg::Model m;
  mg::Status st = mg::model_load(reinterpret_cast<const uint8_t*>(keep->data()), keep->size(), &m);
  INFO(st.message());
  REQUIRE(st.ok());
  return m;
}

double max_rel_err(const float* a, const std::vector<float>& ref) {
  double scale = 0, worst = 0;
  for (float r : ref) scale = std::max(scale, static_cast<double>(std::fabs(r)));
  for (size_t i = 0; i < ref.size(); ++i) worst = std::max(worst, std::fabs(a[i] - ref[i]) / scale);
  return worst;
}

}  // namespace

TEST_CASE("gemm: packed micro-kernel matches the naive reference", "[gemm]") {
  // As a plain GEMM: B row-major K x N, off[k] = k * N, one row; A in
  // panels of kMR rows and in the few-column form's kMRWide.
  for (int mr : {mg::kMR, mg::kMRWide})
  for (int M : {1, 3, 4, 7, 16, 33, 70})
    for (int N : {1, 5, mg::kNCWide, mg::kNCWide + 1, mg::kNR, mg::kNR + 3, 100})
      for (int K : {1, 2, 15, 64, 300}) {
        INFO("mr " << mr << ", " << M << " x " << K << " x " << N);
        std::vector<float> a(M * K), b(K * N + mg::kGemmSlack), bias(M), c(M * N), ref(M * N);
        for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.37f);
        for (size_t i = 0; i < b.size(); ++i) b[i] = std::cos(i * 0.11f);
        for (int i = 0; i < M; ++i) bias[i] = 0.1f * i;
        mg::PackedA pa;
        mg::gemm_pack_a(M, K, a.data(), &pa, mr);
        REQUIRE(pa.mr == mr);
        std::vector<int> off(K);
        for (int k = 0; k < K; ++k) off[k] = k * N;
        mg::gemm_conv(pa, off.data(), b.data(), 0, 1, N, bias.data(), mg::GemmOut{c.data(), static_cast<size_t>(N), 0});
        mg::gemm_naive(M, N, K, a.data(), b.data(), bias.data(), ref.data());
        for (int i = 0; i < M * N; ++i) REQUIRE(c[i] == Approx(ref[i]).margin(1e-4));
      }
}

TEST_CASE("gemm: an A too big for L2 (the prefetching path) matches the naive reference", "[gemm]") {
  const int M = 300, K = 520, N = 37;  // 624 KB of A, past the 512 KB prefetch threshold; a one-vector tail tile
  for (int mr : {mg::kMR, mg::kMRWide}) {
    INFO("mr " << mr);
    std::vector<float> a(static_cast<size_t>(M) * K), b(static_cast<size_t>(K) * N + mg::kGemmSlack), bias(M), c(M * N), ref(M * N);
    for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.0037f);
    for (size_t i = 0; i < b.size(); ++i) b[i] = std::cos(i * 0.011f);
    for (int i = 0; i < M; ++i) bias[i] = 0.01f * i;
    mg::PackedA pa;
    mg::gemm_pack_a(M, K, a.data(), &pa, mr);
    REQUIRE(pa.data.size() * sizeof(float) > (512u << 10));
    std::vector<int> off(K);
    for (int k = 0; k < K; ++k) off[k] = k * N;
    mg::gemm_conv(pa, off.data(), b.data(), 0, 1, N, bias.data(), mg::GemmOut{c.data(), static_cast<size_t>(N), 0});
    mg::gemm_naive(M, N, K, a.data(), b.data(), bias.data(), ref.data());
    for (int i = 0; i < M * N; ++i) REQUIRE(c[i] == Approx(ref[i]).margin(1e-3));
  }
}

TEST_CASE("gemm: implicit conv form reads shifted rows in place", "[gemm]") {
  // C(m, r, t) = sum_k A(m, k) x[r * x_row + t + off[k]] with scattered
  // offsets, several rows and a strided output, without bias.
  for (int mr : {mg::kMR, mg::kMRWide})
  for (int M : {2, 9, 40})
    for (int rows : {1, 3})
      for (int cols : {3, mg::kNCWide + 2, mg::kNR + 1, 40}) {
        INFO("mr " << mr << ", M " << M << ", rows " << rows << ", cols " << cols);
        const int K = 7, x_row = cols + 11;
        std::vector<int> off(K);
        for (int k = 0; k < K; ++k) off[k] = (k * 37) % 50 + (k % 3) * rows * x_row;
        std::vector<float> a(M * K), x(static_cast<size_t>(3 * rows * x_row + 60 + cols + mg::kGemmSlack));
        for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.71f);
        for (size_t i = 0; i < x.size(); ++i) x[i] = std::cos(i * 0.13f);
        mg::PackedA pa;
        mg::gemm_pack_a(M, K, a.data(), &pa, mr);
        const size_t ld_row = cols + 2, ld_m = rows * ld_row + 5;
        std::vector<float> c(M * ld_m, -7.f);
        mg::gemm_conv(pa, off.data(), x.data(), x_row, rows, cols, nullptr, mg::GemmOut{c.data(), ld_m, ld_row});
        for (int m = 0; m < M; ++m)
          for (int r = 0; r < rows; ++r) {
            for (int t = 0; t < cols; ++t) {
              double s = 0;
              for (int k = 0; k < K; ++k) s += static_cast<double>(a[m * K + k]) * x[r * x_row + t + off[k]];
              REQUIRE(c[m * ld_m + r * ld_row + t] == Approx(s).margin(1e-4));
            }
            REQUIRE(c[m * ld_m + r * ld_row + cols] == -7.f);  // nothing written past the last column
          }
      }
}

TEST_CASE("gemm: a GEMM split over threads gives the single-thread result", "[gemm]") {
  // Big enough to take the threaded path (kGemmThreadFlops), several rows.
  const int M = 40, K = 600, rows = 3;
  for (int mr : {mg::kMR, mg::kMRWide}) {
    const int cols = mr == mg::kMR ? 700 : 4 * mg::kNCWide + 1;
    INFO("mr " << mr << ", cols " << cols);
    REQUIRE(2.0 * M * K * rows * cols >= mg::kGemmThreadFlops);
    std::vector<float> a(static_cast<size_t>(M) * K), x(static_cast<size_t>(K + rows) * cols + mg::kGemmSlack), bias(M);
    for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.013f);
    for (size_t i = 0; i < x.size(); ++i) x[i] = std::cos(i * 0.007f);
    for (int i = 0; i < M; ++i) bias[i] = 0.01f * i;
    mg::PackedA pa;
    mg::gemm_pack_a(M, K, a.data(), &pa, mr);
    std::vector<int> off(K);
    for (int k = 0; k < K; ++k) off[k] = k * cols;
    std::vector<float> c1(static_cast<size_t>(M) * rows * cols), c2(c1.size(), 1.f);
    const mg::GemmOut o1{c1.data(), static_cast<size_t>(rows) * cols, static_cast<size_t>(cols)};
    const mg::GemmOut o2{c2.data(), static_cast<size_t>(rows) * cols, static_cast<size_t>(cols)};
    mg::ThreadPool pool(2);
    mg::gemm_conv(pa, off.data(), x.data(), cols, rows, cols, bias.data(), o1);
    mg::gemm_conv(pa, off.data(), x.data(), cols, rows, cols, bias.data(), o2, &pool);
    for (size_t i = 0; i < c1.size(); ++i) REQUIRE(c1[i] == c2[i]);  // same order of sums per element
    // and it is the product: spot-check against a double sum
    for (int m : {0, 17, M - 1})
      for (int r = 0; r < rows; ++r)
        for (int t : {0, cols / 2, cols - 1}) {
          double s = bias[m];
          for (int k = 0; k < K; ++k) s += static_cast<double>(a[static_cast<size_t>(m) * K + k]) * x[static_cast<size_t>(r) * cols + t + off[k]];
          REQUIRE(c1[(static_cast<size_t>(m) * rows + r) * cols + t] == Approx(s).margin(1e-3));
        }
  }
}

TEST_CASE("winograd: F(m, r) transforms of a row equal the direct correlation", "[winograd]") {
  for (int r : {3, 5, 7})
    for (int m = 1; m + r - 1 <= mg::kWinogradMaxAlpha; ++m) {
      if (m + r - 1 < 4) continue;
      mg::Winograd wg;
      REQUIRE(mg::winograd_make(m, r, &wg).ok());
      const int p = r / 2;
      for (int T : {1, 2, m, 17, 64, 101}) {
        INFO("F(" << m << ", " << r << ") T=" << T);
        // A padded row: valid at [-p, T - 1 + p]; what lies beyond must not matter.
        std::vector<float> row(T + 2 * p + 64, 1e30f), g(r);
        for (int t = 0; t < T + 2 * p; ++t) row[t] = std::sin(0.7f * t) + 0.1f * t;
        for (int k = 0; k < r; ++k) g[k] = std::cos(1.3f * k) - 0.2f;
        const float* x = row.data() + p;
        const int tiles = (T + m - 1) / m;
        const size_t plane = (tiles + 15) / 16 * 16;
        std::vector<float> v(wg.alpha * plane + 64), phase(mg::winograd_phase_floats(tiles, m)), y(T + 1, -7.f);
        mg::winograd_input_row(wg, x, T - 1 + p, tiles, phase.data(), v.data(), plane);
        for (int xi = 0; xi < wg.alpha; ++xi) {
          double u = 0;  // (G g)[xi]
          for (int k = 0; k < r; ++k) u += wg.G[xi * r + k] * g[k];
          for (size_t j = 0; j < plane; ++j) v[xi * plane + j] *= static_cast<float>(u);
        }
        mg::winograd_output_row(wg, v.data(), plane, T, 0.25f, y.data());
        for (int t = 0; t < T; ++t) {
          double ref = 0.25;
          for (int k = 0; k < r; ++k) ref += g[k] * x[t + k - p];
          REQUIRE(y[t] == Approx(ref).margin(2e-4 * (1 + std::fabs(ref))));
        }
        CHECK(y[T] == -7.f);  // nothing written past the row
      }
    }
  mg::Winograd wg;
  CHECK_FALSE(mg::winograd_make(6, 7, &wg).ok());  // 12 taps: over the limit
  CHECK_FALSE(mg::winograd_make(0, 5, &wg).ok());
}

TEST_CASE("generator: Winograd convs equal direct convs on the shipped model (F32 arithmetic)", "[generator][winograd]") {
  std::string keep;
  mg::Model m = load_model("models/default.safetensors", &keep);
  const int T = 192;
  const int rows = m.config.input_rows();  // path rows, and the phase rows of a phase model
  std::vector<float> feat(static_cast<size_t>(rows) * T), w(m.config.style_dim);
  for (int i = 0; i < rows * T; ++i) feat[i] = std::sin(i * 0.1f) * (i < T ? 1.5f : 0.3f);
  for (int k = 0; k < m.config.style_dim; ++k) w[k] = std::cos(k * 0.7f);
  // The eigen backend's output for a pass of t frames planned for plan.
  auto eigen_out = [&](int plan, const std::vector<float>& f, int t) {
    mg::Generator ref;
    REQUIRE(ref.init(m, plan, mg::Backend::Eigen).ok());
    REQUIRE(ref.forward(f.data(), t, w.data()).ok());
    return std::vector<float>(ref.output(), ref.output() + m.config.out_channels() * t);
  };
  const std::vector<float> r = eigen_out(256, feat, T);
  for (int wm : {0, 2, 3, 4, -1})
  for (int threads : {1, 2}) {  // -1: the default choice; 2 threads: the pool's split GEMMs, transforms, AdaIN
    INFO("winograd_m " << wm << ", threads " << threads);
    mg::Generator g;
    REQUIRE(g.init(m, 256, mg::Backend::Portable, threads, wm).ok());
    for (int t : {T, 64}) {  // a shorter pass after a longer one reuses the shared planes
      REQUIRE(g.forward(feat.data(), t, w.data()).ok());
      if (t == T) CHECK(max_rel_err(g.output(), r) <= 1e-5);
    }
    REQUIRE(g.forward(feat.data(), T, w.data()).ok());
    CHECK(max_rel_err(g.output(), r) <= 1e-5);
  }
  // A long pass on one thread runs its Winograd planes in blocks of rows
  // (kWinogradBlockBytes; level 0 here: 27 rows, 16 channels, 4 blocks at
  // F(4, 5)); on two, in one block: the same outputs, and after a shorter pass.
  const int TL = 1536;
  std::vector<float> feat_l(static_cast<size_t>(rows) * TL);
  for (int i = 0; i < rows * TL; ++i) feat_l[i] = std::sin(i * 0.013f) * (i < TL ? 1.5f : 0.3f);
  const int TL2 = TL / 2 + 8;
  const std::vector<float> r_l = eigen_out(TL, feat_l, TL), r_l2 = eigen_out(TL, feat_l, TL2);
  for (int wm : {4, 6})
    for (int threads : {1, 2}) {
      INFO("long pass, winograd_m " << wm << ", threads " << threads);
      mg::Generator g_l;
      REQUIRE(g_l.init(m, TL, mg::Backend::Portable, threads, wm).ok());
      REQUIRE(g_l.winograd_m() == wm);
      for (int t : {TL, TL2}) {  // a shorter pass: smaller planes in the same blocks
        REQUIRE(g_l.forward(feat_l.data(), t, w.data()).ok());
        CHECK(max_rel_err(g_l.output(), t == TL ? r_l : r_l2) <= 1e-5);
      }
      REQUIRE(g_l.forward(feat_l.data(), TL, w.data()).ok());
      CHECK(max_rel_err(g_l.output(), r_l) <= 1e-5);
    }
  // Planned for a short walk, the deepest Winograd GEMMs have few columns
  // (gemm_panel_rows: the kMRWide form where it is used): the same outputs.
  const int TS = 40;
  const std::vector<float> r_s = eigen_out(TS, feat, TS);
  for (int wm : {4, 6})
    for (int threads : {1, 2}) {
      INFO("short plan, winograd_m " << wm << ", threads " << threads);
      mg::Generator g_s;
      REQUIRE(g_s.init(m, TS, mg::Backend::Portable, threads, wm).ok());
      REQUIRE(g_s.forward(feat.data(), TS, w.data()).ok());
      CHECK(max_rel_err(g_s.output(), r_s) <= 1e-5);
    }
}

TEST_CASE("generator: portable and eigen backends match the trainer's golden vectors", "[generator][golden]") {
  std::string keep;
  mg::Model m = load_model("models/tiny.safetensors", &keep);
  Golden g = load_golden("models/tiny.golden.safetensors");
  for (int wm : {0, 2, 4, -1}) {  // portable with direct convs, Winograd F(2, 3), F(4, 3); then eigen
  const mg::Backend b = wm < 0 ? mg::Backend::Eigen : mg::Backend::Portable;
  INFO(mg::backend_name(b) << " winograd_m " << wm);
  mg::Generator gen;
  REQUIRE(gen.init(m, 256, b, 1, wm).ok());
  std::vector<float> z = g.get("case0.z"), w(m.config.style_dim);
  gen.style_w(0, z.data(), w.data());
  std::vector<float> w_ref = g.get("case0.w");
  CHECK(max_rel_err(w.data(), w_ref) <= 1e-5);
  for (int c = 0; c < 2; ++c) {
    std::string p = "case" + std::to_string(c);
    std::vector<float> feat = g.get(p + ".features"), ww = g.get(p + ".w"), ref = g.get(p + ".output");
    const int T = static_cast<int>(feat.size() / m.config.input_rows());
    REQUIRE(gen.forward(feat.data(), T, ww.data()).ok());
    INFO(p << " T=" << T);
    CHECK(max_rel_err(gen.output(), ref) <= 1e-4);
  }
  }
}

TEST_CASE("generator: a w per frame equals one w when constant, agrees across backends, and acts where it changes", "[generator][track]") {
  std::string keep;
  mg::Model m = load_model("models/default.safetensors", &keep);
  const int T = 256, W = m.config.style_dim, C = m.config.out_channels(), rows = m.config.input_rows();
  std::vector<float> feat(static_cast<size_t>(rows) * T), wa(W), wb(W);
  for (int i = 0; i < rows * T; ++i) feat[i] = std::sin(i * 0.1f) * (i < T ? 1.5f : 0.3f);
  mg::Generator style;
  REQUIRE(style.init(m, 64, mg::Backend::Portable, 1).ok());
  std::vector<float> z(m.config.z_dim, 0.f);
  style.style_w(0, z.data(), wa.data());
  style.style_w(5, z.data(), wb.data());
  // Constant: the one-w pass exactly. Varying: w_a, then w_b from frame T / 2 on.
  std::vector<float> flat(static_cast<size_t>(W) * T), step(static_cast<size_t>(W) * T);
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < W; ++k) {
      flat[static_cast<size_t>(t) * W + k] = wa[k];
      step[static_cast<size_t>(t) * W + k] = t < T / 2 ? wa[k] : wb[k];
    }
  auto run = [&](mg::Backend b, const float* w, const float* track) {
    mg::Generator g;
    REQUIRE(g.init(m, T, b, 2).ok());
    REQUIRE(g.forward(feat.data(), T, w, track).ok());
    REQUIRE(g.forward(feat.data(), T, w, track).ok());  // again: the track is set per pass, not accumulated
    return std::vector<float>(g.output(), g.output() + static_cast<size_t>(C) * T);
  };
  std::vector<mg::Backend> backends = {mg::Backend::Portable, mg::Backend::Eigen};
  if (mg::backend_available(mg::Backend::Xnnpack)) backends.push_back(mg::Backend::Xnnpack);
  const std::vector<float> ya = run(mg::Backend::Eigen, wa.data(), nullptr), yb = run(mg::Backend::Eigen, wb.data(), nullptr),
                           ys = run(mg::Backend::Eigen, wa.data(), step.data());
  for (mg::Backend b : backends) {
    INFO(mg::backend_name(b));
    CHECK(max_rel_err(run(b, wb.data(), flat.data()).data(), ya) <= 1e-5);  // w is unused when a track is given
    CHECK(max_rel_err(run(b, wa.data(), step.data()).data(), ys) <= 1e-5);
  }
  // Away from the change each end is nearer the walk of its own w (the deep
  // layers see tens of frames, instance norm the whole pass: not 10x nearer).
  auto dist = [&](const std::vector<float>& p, const std::vector<float>& q, int t0, int t1) {
    double s = 0;
    for (int c = 0; c < C; ++c)
      for (int t = t0; t < t1; ++t) s += std::pow(p[static_cast<size_t>(c) * T + t] - q[static_cast<size_t>(c) * T + t], 2);
    return s;
  };
  CHECK(dist(ys, ya, 0, T / 4) * 2 < dist(ys, yb, 0, T / 4));
  CHECK(dist(ys, yb, 3 * T / 4, T) * 2 < dist(ys, ya, 3 * T / 4, T));
  std::vector<float> bad = flat;
  bad[W * 7 + 3] = NAN;
  mg::Generator g;
  REQUIRE(g.init(m, T, mg::Backend::Portable, 1).ok());
  mg::Status st = g.forward(feat.data(), T, wa.data(), bad.data());
  CHECK_FALSE(st.ok());
  CHECK_THAT(st.message(), Catch::Matchers::Contains("style track"));
}

TEST_CASE("generator: a style per AdaIN layer, the same on every backend; one style everywhere is the one-w pass", "[generator][layers]") {
  std::string keep;
  mg::Model m = load_model("models/default.safetensors", &keep);
  const int T = 128, W = m.config.style_dim, C = m.config.out_channels(), rows = m.config.input_rows(), n = m.config.levels();
  std::vector<float> feat(static_cast<size_t>(rows) * T), wa(W), wb(W), track(static_cast<size_t>(W) * T);
  for (int i = 0; i < rows * T; ++i) feat[i] = std::sin(i * 0.07f) * (i < T ? 1.5f : 0.3f);
  mg::Generator g;
  REQUIRE(g.init(m, T, mg::Backend::Eigen, 1).ok());
  std::vector<float> z(m.config.z_dim, 0.f);
  g.style_w(m.style_index("old"), z.data(), wa.data());
  g.style_w(m.style_index("happy"), z.data(), wb.data());
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < W; ++k) track[static_cast<size_t>(t) * W + k] = t < T / 2 ? wa[k] : wb[k];
  REQUIRE(g.adain_layers() == 3 * n + 1);
  CHECK(g.adain_layer_name(0) == "enc0");
  CHECK(g.adain_layer_name(n) == "enc" + std::to_string(n));
  CHECK(g.adain_layer_name(n + 1) == "up1");
  CHECK(g.adain_layer_name(n + 2) == "dec1");
  CHECK(g.adain_layer_name(3 * n) == "dec" + std::to_string(n));
  CHECK(g.adain_layer_level(n + 2) == 0);
  CHECK(g.adain_layer_level(3 * n) == n - 1);
  CHECK(g.adain_layer_name(3 * n + 1).empty());
  CHECK(g.adain_layer_level(-1) == -1);
  auto run = [&](mg::Backend b, const std::vector<mg::LayerStyle>& layers) {
    mg::Generator q;
    REQUIRE(q.init(m, T, b, 2).ok());
    REQUIRE(q.forward(feat.data(), T, layers.data()).ok());
    return std::vector<float>(q.output(), q.output() + static_cast<size_t>(C) * T);
  };
  auto one = [&](mg::Backend b, const float* w, const float* tr) {
    mg::Generator q;
    REQUIRE(q.init(m, T, b, 2).ok());
    REQUIRE(q.forward(feat.data(), T, w, tr).ok());
    return std::vector<float>(q.output(), q.output() + static_cast<size_t>(C) * T);
  };
  const int A = g.adain_layers();
  const std::vector<mg::LayerStyle> all_a(A, mg::LayerStyle{wa.data(), nullptr}), all_b(A, mg::LayerStyle{wb.data(), nullptr});
  std::vector<mg::LayerStyle> fine_b = all_a, fine_track = all_a;  // levels 0-1 take b (or the track), the deeper ones a
  for (int i = 0; i < A; ++i)
    if (g.adain_layer_level(i) < 2) {
      fine_b[i] = mg::LayerStyle{wb.data(), nullptr};
      fine_track[i] = mg::LayerStyle{wa.data(), track.data()};
    }
  const std::vector<float> ya = one(mg::Backend::Eigen, wa.data(), nullptr), yb = one(mg::Backend::Eigen, wb.data(), nullptr),
                           ymix = run(mg::Backend::Eigen, fine_b), ytr = run(mg::Backend::Eigen, fine_track);
  CHECK(run(mg::Backend::Eigen, all_a) == ya);  // exactly the one-w pass
  CHECK(run(mg::Backend::Eigen, all_b) == yb);
  auto dist = [&](const std::vector<float>& p, const std::vector<float>& q) {
    double s = 0;
    for (size_t i = 0; i < p.size(); ++i) s += std::pow(p[i] - q[i], 2);
    return std::sqrt(s);
  };
  const double ab = dist(ya, yb);
  CHECK(dist(ymix, ya) > 0.1 * ab);  // neither pure style
  CHECK(dist(ymix, yb) > 0.1 * ab);
  CHECK(dist(ytr, ymix) > 0.01 * ab);  // the fine layers' track acts
  std::vector<mg::Backend> backends = {mg::Backend::Portable};
  if (mg::backend_available(mg::Backend::Xnnpack)) backends.push_back(mg::Backend::Xnnpack);
  for (mg::Backend b : backends) {
    INFO(mg::backend_name(b));
    CHECK(max_rel_err(run(b, fine_b).data(), ymix) <= 1e-5);
    CHECK(max_rel_err(run(b, fine_track).data(), ytr) <= 1e-5);
  }
  std::vector<mg::LayerStyle> missing = all_a;
  missing[A - 1].w = nullptr;
  mg::Status st = g.forward(feat.data(), T, missing.data());
  CHECK_THAT(st.message(), Catch::Matchers::Contains("no style vector"));
}

TEST_CASE("generator: a plan too big for memory is refused with a message, before allocating", "[generator]") {
  std::string keep;
  mg::Model m = load_model("models/default.safetensors", &keep);
  mg::Generator gen;
  // The eigen baseline's im2col of dec1 alone is 16 x 15 x 27 x 65536 floats.
  mg::Status st = gen.init(m, 65536, mg::Backend::Eigen);
  REQUIRE_FALSE(st.ok());
  CHECK_THAT(st.message(), Catch::Matchers::Contains("2 GiB"));
  std::vector<float> feat(static_cast<size_t>(m.config.input_rows()) * 64, 0.5f), w(m.config.style_dim, 0.f);
  CHECK_FALSE(gen.forward(feat.data(), 64, w.data()).ok());  // left uninitialised, not half planned
  REQUIRE(gen.init(m, 512, mg::Backend::Eigen).ok());  // and the same generator still plans a normal window
}

TEST_CASE("generator: xnnpack backend matches the trainer's golden vectors", "[generator][golden][xnnpack]") {
  if (!mg::backend_available(mg::Backend::Xnnpack)) {
    WARN("xnnpack backend not built; skipped");
    return;
  }
  std::string keep;
  mg::Model m = load_model("models/tiny.safetensors", &keep);
  Golden g = load_golden("models/tiny.golden.safetensors");
  mg::Generator gen;
  REQUIRE(gen.init(m, 256, mg::Backend::Xnnpack).ok());
  for (int round = 0; round < 2; ++round)  // the second round reuses the set-up operators
    for (int c = 0; c < 2; ++c) {
      std::string p = "case" + std::to_string(c);
      std::vector<float> feat = g.get(p + ".features"), ww = g.get(p + ".w"), ref = g.get(p + ".output");
      const int T = static_cast<int>(feat.size() / m.config.input_rows());
      mg::Status st = gen.forward(feat.data(), T, ww.data());
      INFO(st.message());
      REQUIRE(st.ok());
      INFO(p << " T=" << T);
      CHECK(max_rel_err(gen.output(), ref) <= 1e-4);
    }
}

TEST_CASE("thread pool: every index runs exactly once, job after job", "[parallel]") {
  for (int threads : {1, 2, 3}) {
    INFO(threads << " threads");
    mg::ThreadPool pool(threads);
    std::vector<int> hits(64);
    long wrong = 0;
    for (int job = 0; job < 20000; ++job) {  // back-to-back jobs of many sizes: a late worker must not run a stale chunk
      const int n = job % 41;
      std::fill(hits.begin(), hits.end(), 0);
      pool.parallel_for(n, [&](int begin, int end) {
        for (int i = begin; i < end; ++i) hits[i]++;
        if (mg::ThreadPool::current() < 0 || mg::ThreadPool::current() >= threads) hits[63] += 1000;
      });
      for (int i = 0; i < 64; ++i) wrong += hits[i] != (i < n ? 1 : 0);
    }
    CHECK(wrong == 0);
  }
}

TEST_CASE("generator: the executed MAC count matches the model's for direct convs and shrinks with Winograd", "[generator][winograd]") {
  std::string keep;
  mg::Model m = load_model("models/default.safetensors", &keep);
  mg::Generator eigen, direct, wino;
  REQUIRE(eigen.init(m, 256, mg::Backend::Eigen, 1).ok());
  REQUIRE(direct.init(m, 256, mg::Backend::Portable, 1, 0).ok());
  REQUIRE(wino.init(m, 256, mg::Backend::Portable, 1, 4).ok());
  CHECK(eigen.macs_executed(192) == mg::model_macs_executed(m.config, 192));
  // The portable skip halves run 5 row kinds (3 of them at H = 3), the top
  // and bottom ones without their zero kernel row, where the others run 6
  // (3) tiled rows: per level c * c * K * T * (3 * 6 - (3 * 5 - 2)), at
  // (c, T) = (16, 192), (32, 96), and c * c * K * T * (9 - 7) at (48, 48).
  const int64_t saved = 16 * 16 * 5 * 192 * 5 + 32 * 32 * 5 * 96 * 5 + 48 * 48 * 5 * 48 * 2;
  CHECK(direct.macs_executed(192) == mg::model_macs_executed(m.config, 192) - saved);
  CHECK(wino.macs_executed(192) < direct.macs_executed(192));
  CHECK(wino.macs_executed(192) > direct.macs_executed(192) / 2);
}
