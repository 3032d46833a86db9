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

void gemm_pack_b(int K, int N, const float* b, int ldb, float* panels) {
  const int np = (N + kNR - 1) / kNR;
  for (int p = 0; p < np; ++p) {
    const int n0 = p * kNR, w = std::min(kNR, N - n0);
    float* dst = panels + static_cast<size_t>(p) * K * kNR;
    for (int k = 0; k < K; ++k, dst += kNR) {
      const float* src = b + static_cast<size_t>(k) * ldb + n0;
      if (w == kNR) {
        std::memcpy(dst, src, sizeof(float) * kNR);
      } else {
        std::memcpy(dst, src, sizeof(float) * w);
        std::memset(dst + w, 0, sizeof(float) * (kNR - w));
      }
    }
  }
}

// One kMR x kNR block: acc += A_panel * B_panel over K.
static inline void kernel(int K, const float* __restrict a, const float* __restrict b, vf acc[kMR][2]) {
  for (int k = 0; k < K; ++k, a += kMR, b += kNR) {
    vf b0 = load(b), b1 = load(b + kVL);
    for (int r = 0; r < kMR; ++r) {
      vf av = a[r] - (vf){};  // broadcast
      acc[r][0] += av * b0;
      acc[r][1] += av * b1;
    }
  }
}

void gemm_run(const PackedA& A, int N, const float* b_panels, const float* bias, float* c, int ldc) {
  const int M = A.M, K = A.K;
  const int mp = (M + kMR - 1) / kMR, np = (N + kNR - 1) / kNR;
  for (int q = 0; q < np; ++q) {
    const float* bp = b_panels + static_cast<size_t>(q) * K * kNR;
    const int n0 = q * kNR, w = std::min(kNR, N - n0);
    for (int p = 0; p < mp; ++p) {
      vf acc[kMR][2];
      for (int r = 0; r < kMR; ++r) {
        float bv = (bias && p * kMR + r < M) ? bias[p * kMR + r] : 0.f;
        acc[r][0] = bv - (vf){};
        acc[r][1] = acc[r][0];
      }
      kernel(K, A.data.data() + static_cast<size_t>(p) * K * kMR, bp, acc);
      for (int r = 0; r < kMR && p * kMR + r < M; ++r) {
        float* dst = c + static_cast<size_t>(p * kMR + r) * ldc + n0;
        if (w == kNR) {
          store(dst, acc[r][0]);
          store(dst + kVL, acc[r][1]);
        } else {
          float tmp[kNR];
          store(tmp, acc[r][0]);
          store(tmp + kVL, acc[r][1]);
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
