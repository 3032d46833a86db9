// gemm.h: the portable backend's packed GEMM micro-kernel.
//
//   mg::PackedA a;  mg::gemm_pack_a(M, K, weights, &a);          // once, at load
//   float* panels = ...; mg::gemm_pack_b(K, N, src, ld, panels); // per call, into a planned buffer
//   mg::gemm_run(a, N, panels, bias, C, ldc);                    // C[M x N] = A B + bias
//
// A (weights) is packed in panels of kMR rows, k-major; B in panels of kNR
// columns, k-major and zero-padded, so the kernel streams both contiguously
// and keeps a kMR x kNR block of C in registers. Written with GCC/Clang vector
// extensions: the same source becomes SSE/AVX/AVX-512 natively and
// WebAssembly SIMD128 under Emscripten (-msimd128).
#pragma once

#include <cstddef>
#include <vector>

namespace mg {

#if defined(__AVX512F__)
constexpr int kVL = 16;
#elif defined(__AVX__)
constexpr int kVL = 8;
#else
constexpr int kVL = 4;  // SSE2, NEON, WebAssembly SIMD128
#endif
// Rows per micro-tile: 2 x kMR accumulators must fit the register file with
// room for B and a broadcast (32 zmm with AVX-512; 16 xmm/ymm otherwise).
constexpr int kMR = kVL == 16 ? 8 : 4;
constexpr int kNR = 2 * kVL;

struct PackedA {
  int M = 0, K = 0;
  std::vector<float> data;  // ceil(M / kMR) panels of K x kMR
};

void gemm_pack_a(int M, int K, const float* a, PackedA* out);  // a: M x K row-major
inline size_t gemm_b_size(int K, int N) { return static_cast<size_t>((N + kNR - 1) / kNR) * K * kNR; }
void gemm_pack_b(int K, int N, const float* b, int ldb, float* panels);  // b: K x N row-major
// C (M x N, row stride ldc) = A * B (+ bias[m] when bias is not null).
void gemm_run(const PackedA& a, int N, const float* b_panels, const float* bias, float* c, int ldc);

// Baseline: Eigen's GEMM on row-major A (M x K) and B (K x N); used by the
// `eigen` backend, which exists to measure the portable kernel against.
void gemm_eigen(int M, int N, int K, const float* a, const float* b, const float* bias, float* c);

// Reference: plain triple loop, for tests.
void gemm_naive(int M, int N, int K, const float* a, const float* b, const float* bias, float* c);

}  // namespace mg
