// gemm.h: the portable backend's packed GEMM micro-kernel.
//
//   mg::PackedA a;  mg::gemm_pack_a(M, K, weights, &a);           // once, at load
//   mg::gemm_conv(a, off, x, x_row, rows, cols, bias, {c, ld_m, ld_row});
//       // C[m][r][t] = bias[m] + sum_k A[m][k] * x[r * x_row + t + off[k]]
//
// A (weights) is packed in panels of kMR rows, k-major (kMRWide rows for
// GEMMs of few columns, see gemm_panel_rows). B is never packed or
// copied: it is read in place through a table of offsets, one per k (an
// "implicit" or indirect GEMM, as in XNNPACK's igemm). For a stride-1
// convolution over an activation stored with its padding, off[k] is the
// offset of input channel ci, kernel row dh, kernel column dw, so the kernel
// reads shifted rows of the activation itself and no im2col is built; a plain
// row-major K x N matrix is off[k] = k * N with rows = 1. The kernel keeps a
// kMR x kNR block of C in registers. Written with GCC/Clang vector extensions:
// the same source becomes SSE/AVX/AVX-512 natively and WebAssembly SIMD128
// under Emscripten (-msimd128).
#pragma once

#include <cstddef>
#include <cstring>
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
#ifndef MG_GEMM_MR
#define MG_GEMM_MR (kVL == 16 ? 8 : 4)
#endif
#ifndef MG_GEMM_NV
#define MG_GEMM_NV 2
#endif
// One kVL-float vector of the GCC/Clang vector extensions, and unaligned
// moves of it: the building block of the core's kernels (GEMM, Winograd
// transforms, AdaIN).
typedef float VecF __attribute__((vector_size(kVL * 4)));
inline VecF vec_load(const float* p) {
  VecF v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void vec_store(float* p, VecF v) { std::memcpy(p, &v, sizeof v); }

constexpr int kMR = MG_GEMM_MR;
constexpr int kNV = MG_GEMM_NV;  // vectors per tile row
constexpr int kNR = kNV * kVL;
// gemm_conv reads up to this many floats past the last column it computes
// (the tail of the last tile): inputs need that much slack after their end.
constexpr int kGemmSlack = kNR;

// A GEMM of few columns (the paper config's deepest Winograd GEMMs, 384 x
// 1152 x 12 for a 10 s walk) runs faster the other way round: A in panels
// of kMRWide rows, two vectors of A per k against kNCWide broadcast values
// of B, so that no lane idles on a missing column. Measured with AVX-512,
// one thread: those GEMMs 83 -> 132 GFLOP/s, the paper config's pass
// 43.7-44.7 -> 42.4-42.8 ms (3 alternated runs; 2 threads 28.2-28.4 ->
// 27.5-27.9); longer walks (13 to 60 s) with it up to 24 to 96 columns
// differed by no more than the noise.
constexpr int kMRWide = 2 * kVL;
constexpr int kNCWide = kVL == 16 ? 12 : 6;  // 2 kNCWide accumulators + 3 fit the register file
static_assert(kMRWide != kMR, "the two panel forms must differ");
// The panel rows for a GEMM of at most max_cols columns (gemm_conv's rows x
// cols): kMRWide up to kNCWide columns with AVX-512 (measured), else kMR.
int gemm_panel_rows(int max_cols);

struct PackedA {
  int M = 0, K = 0;
  int mr = kMR;             // rows per panel: kMR or kMRWide
  std::vector<float> data;  // ceil(M / mr) panels of K x mr
};

// a: M x K row-major; mr: kMR or kMRWide (any columns run either way).
void gemm_pack_a(int M, int K, const float* a, PackedA* out, int mr = kMR);

struct GemmOut {
  float* c;    // element (m, r, t) at c[m * ld_m + r * ld_row + t]
  size_t ld_m;
  size_t ld_row;
};
class ThreadPool;

// For r < rows and t < cols: C(m, r, t) = bias[m] (0 when bias is null) +
// sum_k A(m, k) * x[r * x_row + t + off[k]], where off has A.K entries.
// With a pool of more than one thread, the tiles are split over it when the
// GEMM has at least kGemmThreadFlops (native builds; WebAssembly runs one
// thread); the result is the same either way (each element's sums run in
// the same order).
void gemm_conv(const PackedA& a, const int* off, const float* x, size_t x_row, int rows, int cols, const float* bias, GemmOut out,
               ThreadPool* pool = nullptr);
constexpr double kGemmThreadFlops = 2e6;
#if !defined(MG_GEMM_THREADS)
#if defined(__EMSCRIPTEN__) && !defined(__EMSCRIPTEN_PTHREADS__)
#define MG_GEMM_THREADS 0
#else
#define MG_GEMM_THREADS 1
#endif
#endif

// Baseline: Eigen's GEMM on row-major A (M x K) and B (K x N); used by the
// `eigen` backend, which exists to measure the portable kernel against.
void gemm_eigen(int M, int N, int K, const float* a, const float* b, const float* bias, float* c);

// Reference: plain triple loop, for tests.
void gemm_naive(int M, int N, int K, const float* a, const float* b, const float* bias, float* c);

}  // namespace mg
