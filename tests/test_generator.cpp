#include <catch2/catch.hpp>
#include <cmath>

#include "gemm.h"
#include "generator.h"
#include "model_file.h"
#include "safetensors.h"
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
  // As a plain GEMM: B row-major K x N, off[k] = k * N, one row.
  for (int M : {1, 3, 4, 7, 16, 33})
    for (int N : {1, 5, mg::kNR, mg::kNR + 3, 100})
      for (int K : {1, 2, 15, 64, 300}) {
        std::vector<float> a(M * K), b(K * N + mg::kGemmSlack), bias(M), c(M * N), ref(M * N);
        for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.37f);
        for (size_t i = 0; i < b.size(); ++i) b[i] = std::cos(i * 0.11f);
        for (int i = 0; i < M; ++i) bias[i] = 0.1f * i;
        mg::PackedA pa;
        mg::gemm_pack_a(M, K, a.data(), &pa);
        std::vector<int> off(K);
        for (int k = 0; k < K; ++k) off[k] = k * N;
        mg::gemm_conv(pa, off.data(), b.data(), 0, 1, N, bias.data(), mg::GemmOut{c.data(), static_cast<size_t>(N), 0});
        mg::gemm_naive(M, N, K, a.data(), b.data(), bias.data(), ref.data());
        for (int i = 0; i < M * N; ++i) REQUIRE(c[i] == Approx(ref[i]).margin(1e-4));
      }
}

TEST_CASE("gemm: implicit conv form reads shifted rows in place", "[gemm]") {
  // C(m, r, t) = sum_k A(m, k) x[r * x_row + t + off[k]] with scattered
  // offsets, several rows and a strided output, without bias.
  for (int M : {2, 9})
    for (int rows : {1, 3})
      for (int cols : {3, mg::kNR + 1, 40}) {
        const int K = 7, x_row = cols + 11;
        std::vector<int> off(K);
        for (int k = 0; k < K; ++k) off[k] = (k * 37) % 50 + (k % 3) * rows * x_row;
        std::vector<float> a(M * K), x(static_cast<size_t>(3 * rows * x_row + 60 + cols + mg::kGemmSlack));
        for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.71f);
        for (size_t i = 0; i < x.size(); ++i) x[i] = std::cos(i * 0.13f);
        mg::PackedA pa;
        mg::gemm_pack_a(M, K, a.data(), &pa);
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
  const int M = 40, K = 600, rows = 3, cols = 700;
  REQUIRE(2.0 * M * K * rows * cols >= mg::kGemmThreadFlops);
  std::vector<float> a(static_cast<size_t>(M) * K), x(static_cast<size_t>(K + rows) * cols + mg::kGemmSlack), bias(M);
  for (size_t i = 0; i < a.size(); ++i) a[i] = std::sin(i * 0.013f);
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::cos(i * 0.007f);
  for (int i = 0; i < M; ++i) bias[i] = 0.01f * i;
  mg::PackedA pa;
  mg::gemm_pack_a(M, K, a.data(), &pa);
  std::vector<int> off(K);
  for (int k = 0; k < K; ++k) off[k] = k * cols;
  std::vector<float> c1(static_cast<size_t>(M) * rows * cols), c2(c1.size(), 1.f);
  const mg::GemmOut o1{c1.data(), static_cast<size_t>(rows) * cols, static_cast<size_t>(cols)};
  const mg::GemmOut o2{c2.data(), static_cast<size_t>(rows) * cols, static_cast<size_t>(cols)};
  mg::gemm_conv(pa, off.data(), x.data(), cols, rows, cols, bias.data(), o1, 1);
  mg::gemm_conv(pa, off.data(), x.data(), cols, rows, cols, bias.data(), o2, 2);
  for (size_t i = 0; i < c1.size(); ++i) REQUIRE(c1[i] == c2[i]);  // same order of sums per element
  // and it is the product: spot-check against a double sum
  for (int m : {0, 17, M - 1})
    for (int r = 0; r < rows; ++r)
      for (int t : {0, 333, cols - 1}) {
        double s = bias[m];
        for (int k = 0; k < K; ++k) s += static_cast<double>(a[static_cast<size_t>(m) * K + k]) * x[static_cast<size_t>(r) * cols + t + off[k]];
        REQUIRE(c1[(static_cast<size_t>(m) * rows + r) * cols + t] == Approx(s).margin(1e-3));
      }
}

TEST_CASE("generator: portable and eigen backends match the trainer's golden vectors", "[generator][golden]") {
  std::string keep;
  mg::Model m = load_model("models/tiny.safetensors", &keep);
  Golden g = load_golden("models/tiny.golden.safetensors");
  for (mg::Backend b : {mg::Backend::Portable, mg::Backend::Eigen}) {
  INFO(mg::backend_name(b));
  mg::Generator gen;
  REQUIRE(gen.init(m, 256, b).ok());
  std::vector<float> z = g.get("case0.z"), w(m.config.style_dim);
  gen.style_w(0, z.data(), w.data());
  std::vector<float> w_ref = g.get("case0.w");
  CHECK(max_rel_err(w.data(), w_ref) <= 1e-5);
  for (int c = 0; c < 2; ++c) {
    std::string p = "case" + std::to_string(c);
    std::vector<float> feat = g.get(p + ".features"), ww = g.get(p + ".w"), ref = g.get(p + ".output");
    const int T = static_cast<int>(feat.size() / 3);
    REQUIRE(gen.forward(feat.data(), T, ww.data()).ok());
    INFO(p << " T=" << T);
    CHECK(max_rel_err(gen.output(), ref) <= 1e-4);
  }
  }
}

TEST_CASE("generator: a plan too big for memory is refused with a message, before allocating", "[generator]") {
  std::string keep;
  mg::Model m = load_model("models/default.safetensors", &keep);
  mg::Generator gen;
  // The eigen baseline's im2col of dec1 alone is 16 x 15 x 27 x 65536 floats.
  mg::Status st = gen.init(m, 65536, mg::Backend::Eigen);
  REQUIRE_FALSE(st.ok());
  CHECK_THAT(st.message(), Catch::Matchers::Contains("2 GiB"));
  std::vector<float> feat(3 * 64, 0.5f), w(m.config.style_dim, 0.f);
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
      const int T = static_cast<int>(feat.size() / 3);
      mg::Status st = gen.forward(feat.data(), T, ww.data());
      INFO(st.message());
      REQUIRE(st.ok());
      INFO(p << " T=" << T);
      CHECK(max_rel_err(gen.output(), ref) <= 1e-4);
    }
}
