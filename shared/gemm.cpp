#include "gemm.h"

#include <Eigen/Core>
#include <algorithm>
#include <cstring>

namespace mg {

typedef float vf __attribute__((vector_size(kVL * 4)));

static inline vf load(const float* p) {
  vf v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
static inline void store(float* p, vf v) { std::memcpy(p, &v, sizeof v); }

void gemm_pack_a(int M, int K, const float* a, PackedA* out) {
  out->M = M;
  out->K = K;
  const int panels = (M + kMR - 1) / kMR;
  out->data.assign(static_cast<size_t>(panels) * K * kMR, 0.f);
  for (int p = 0; p < panels; ++p)
    for (int k = 0; k < K; ++k)
      for (int r = 0; r < kMR; ++r) {
        int m = p * kMR + r;
        out->data[(static_cast<size_t>(p) * K + k) * kMR + r] = m < M ? a[static_cast<size_t>(m) * K + k] : 0.f;
      }
}

// One kMR x kNR block: acc += A_panel * B over K, B row k at x + off[k].
static inline void kernel(int K, const float* __restrict a, const float* __restrict x, const int* __restrict off, vf acc[kMR][kNV]) {
  for (int k = 0; k < K; ++k, a += kMR) {
    const float* b = x + off[k];
    vf bv[kNV];
    for (int v = 0; v < kNV; ++v) bv[v] = load(b + v * kVL);
    for (int r = 0; r < kMR; ++r) {
      vf av = a[r] - (vf){};  // broadcast
      for (int v = 0; v < kNV; ++v) acc[r][v] += av * bv[v];
    }
  }
}

void gemm_conv(const PackedA& A, const int* off, const float* x, size_t x_row, int rows, int cols, const float* bias, GemmOut out) {
  const int M = A.M, K = A.K, mp = (M + kMR - 1) / kMR;
  for (int r = 0; r < rows; ++r)
    for (int t0 = 0; t0 < cols; t0 += kNR) {
      const float* xb = x + r * x_row + t0;
      const int w = std::min(kNR, cols - t0);
      for (int p = 0; p < mp; ++p) {
        vf acc[kMR][kNV];
        for (int i = 0; i < kMR; ++i) {
          const int m = p * kMR + i;
          const vf b = ((bias && m < M) ? bias[m] : 0.f) - (vf){};
          for (int v = 0; v < kNV; ++v) acc[i][v] = b;
        }
        kernel(K, A.data.data() + static_cast<size_t>(p) * K * kMR, xb, off, acc);
        for (int i = 0; i < kMR && p * kMR + i < M; ++i) {
          float* dst = out.c + static_cast<size_t>(p * kMR + i) * out.ld_m + r * out.ld_row + t0;
          if (w == kNR) {
            for (int v = 0; v < kNV; ++v) store(dst + v * kVL, acc[i][v]);
          } else {
            float tmp[kNR];
            for (int v = 0; v < kNV; ++v) store(tmp + v * kVL, acc[i][v]);
            std::memcpy(dst, tmp, sizeof(float) * w);
          }
        }
      }
    }
}

void gemm_eigen(int M, int N, int K, const float* a, const float* b, const float* bias, float* c) {
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const Mat> A(a, M, K), B(b, K, N);
  Eigen::Map<Mat> C(c, M, N);
  C.noalias() = A * B;
  if (bias)
    for (int m = 0; m < M; ++m) C.row(m).array() += bias[m];
}

void gemm_naive(int M, int N, int K, const float* a, const float* b, const float* bias, float* c) {
  for (int m = 0; m < M; ++m)
    for (int n = 0; n < N; ++n) {
      double s = bias ? bias[m] : 0.0;
      for (int k = 0; k < K; ++k) s += static_cast<double>(a[static_cast<size_t>(m) * K + k]) * b[static_cast<size_t>(k) * N + n];
      c[static_cast<size_t>(m) * N + n] = static_cast<float>(s);
    }
}

}  // namespace mg
