#include "gemm.h"

#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#ifndef __EMSCRIPTEN__
#include <condition_variable>
#include <mutex>
#include <thread>
#endif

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

namespace {

// C columns [q0, q1) panels.
void gemm_panels(const PackedA& A, int N, const float* b_panels, const float* bias, float* c, int ldc, int q0, int q1) {
  const int M = A.M, K = A.K;
  const int mp = (M + kMR - 1) / kMR;
  for (int q = q0; q < q1; ++q) {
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

#ifndef __EMSCRIPTEN__
// A fixed set of workers; each call hands every worker one slice and waits.
class Pool {
 public:
  ~Pool() { stop(); }
  void start(int n) {
    stop();
    done_ = 0;
    for (int i = 0; i < n; ++i) workers_.emplace_back([this, i] { run(i); });
  }
  int size() const { return static_cast<int>(workers_.size()); }
  // fn(ctx, slice) for slices 0..size(); the caller does slice 0. A plain
  // function pointer: nothing is allocated per call.
  void parallel(void (*fn)(void*, int), void* ctx) {
    {
      std::lock_guard<std::mutex> l(m_);
      fn_ = fn;
      ctx_ = ctx;
      done_ = 0;
      ++gen_;
    }
    cv_.notify_all();
    fn(ctx, 0);
    std::unique_lock<std::mutex> l(m_);
    done_cv_.wait(l, [&] { return done_ == size(); });
  }

 private:
  void run(int i) {
    unsigned long seen = 0;
    while (true) {
      void (*fn)(void*, int);
      void* ctx;
      {
        std::unique_lock<std::mutex> l(m_);
        cv_.wait(l, [&] { return quit_ || gen_ != seen; });
        if (quit_) return;
        seen = gen_;
        fn = fn_;
        ctx = ctx_;
      }
      fn(ctx, i + 1);
      {
        std::lock_guard<std::mutex> l(m_);
        ++done_;
      }
      done_cv_.notify_one();
    }
  }
  void stop() {
    {
      std::lock_guard<std::mutex> l(m_);
      quit_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : workers_) t.join();
    workers_.clear();
    quit_ = false;
  }
  std::vector<std::thread> workers_;
  std::mutex m_;
  std::condition_variable cv_, done_cv_;
  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
  unsigned long gen_ = 0;
  int done_ = 0;
  bool quit_ = false;
};
Pool& pool() {
  static Pool p;
  return p;
}
#endif

}  // namespace

void gemm_set_threads(int n) {
#ifndef __EMSCRIPTEN__
  if (n <= 0) n = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  n = std::min(n, 16);
  if (pool().size() != n - 1) pool().start(n - 1);
#else
  (void)n;
#endif
}

int gemm_threads() {
#ifndef __EMSCRIPTEN__
  return pool().size() + 1;
#else
  return 1;
#endif
}

void gemm_run(const PackedA& A, int N, const float* b_panels, const float* bias, float* c, int ldc) {
  const int np = (N + kNR - 1) / kNR;
#ifndef __EMSCRIPTEN__
  const int t = gemm_threads();
  // Threads pay off only for large layers (measured: the default model's are too small).
  if (t > 1 && np >= 2 * t && static_cast<double>(A.M) * A.K * N > 8e6) {
    struct Job {
      const PackedA* A;
      int N, ldc, np, t;
      const float *b, *bias;
      float* c;
    } job{&A, N, ldc, np, t, b_panels, bias, c};
    pool().parallel(
        [](void* p, int s) {
          const Job& j = *static_cast<const Job*>(p);
          gemm_panels(*j.A, j.N, j.b, j.bias, j.c, j.ldc, j.np * s / j.t, j.np * (s + 1) / j.t);
        },
        &job);
    return;
  }
#endif
  gemm_panels(A, N, b_panels, bias, c, ldc, 0, np);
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
