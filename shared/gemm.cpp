#include "gemm.h"

#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "parallel.h"

namespace mg {

typedef VecF vf;

int gemm_panel_rows(int max_cols) { return kVL == 16 && max_cols <= kNCWide ? kMRWide : kMR; }

void gemm_pack_a(int M, int K, const float* a, PackedA* out, int mr) {
  out->M = M;
  out->K = K;
  out->mr = mr == kMRWide ? kMRWide : kMR;
  mr = out->mr;
  const int panels = (M + mr - 1) / mr;
  out->data.assign(static_cast<size_t>(panels) * K * mr, 0.f);
  for (int p = 0; p < panels; ++p)
    for (int k = 0; k < K; ++k)
      for (int r = 0; r < mr; ++r) {
        int m = p * mr + r;
        out->data[(static_cast<size_t>(p) * K + k) * mr + r] = m < M ? a[static_cast<size_t>(m) * K + k] : 0.f;
      }
}

// A larger than this streams from beyond L2 on every pass (the paper-size
// model's deep layers: 1 to 12 MB each), faster with a software prefetch
// kPrefetchAhead floats ahead of the panel being read (measured: paper
// config 10 % faster on one thread; no change on the default model, whose
// A matrices stay in cache, hence the threshold).
constexpr size_t kPrefetchBytes = 512 << 10;
constexpr int kPrefetchAhead = 1024;
template <bool PF>
static inline void prefetch_a(const float* a, int k) {
  if (PF && (k & 1) == 0) __builtin_prefetch(a + kPrefetchAhead, 0, 2);  // every other k: one per 64-byte line at kMR = 8
}

// One kMR x (NV kVL) block: acc += A_panel * B over K, B row k at x + off[k].
template <int NV, bool PF>
static inline void kernel(int K, const float* __restrict a, const float* __restrict x, const int* __restrict off, vf acc[kMR][NV]) {
  for (int k = 0; k < K; ++k, a += kMR) {
    prefetch_a<PF>(a, k);
    const float* b = x + off[k];
    vf bv[NV];
    for (int v = 0; v < NV; ++v) bv[v] = vec_load(b + v * kVL);
    for (int r = 0; r < kMR; ++r) {
      vf av = a[r] - (vf){};  // broadcast
      for (int v = 0; v < NV; ++v) acc[r][v] += av * bv[v];
    }
  }
}

// The same over a packed B panel: row k at b + k * NV * kVL.
#ifndef MG_GEMM_KC
#define MG_GEMM_KC 256  // K block
#endif
// Pack B when M has at least this many kMR-row panels. With AVX-512, 8
// (64 rows) against 4: the default model's pass 3-5 % quicker on two
// machines (Intel and AMD), the paper config's no different.
#ifndef MG_GEMM_PACK_PANELS
#define MG_GEMM_PACK_PANELS (kVL == 16 ? 8 : 4)
#endif
constexpr int kPackPanels = MG_GEMM_PACK_PANELS;

template <int NV, bool PF>
static inline void kernel_packed(int K, const float* __restrict a, const float* __restrict b, vf acc[kMR][NV]) {
  for (int k = 0; k < K; ++k, a += kMR, b += NV * kVL) {
    prefetch_a<PF>(a, k);
    vf bv[NV];
    for (int v = 0; v < NV; ++v) bv[v] = vec_load(b + v * kVL);
    for (int r = 0; r < kMR; ++r) {
      vf av = a[r] - (vf){};  // broadcast
      for (int v = 0; v < NV; ++v) acc[r][v] += av * bv[v];
    }
  }
}

// The wide form's block: kMRWide rows x kNCWide columns, acc[n] the rows
// of column n, B's value k of column n at x[off[k] + n].
template <bool PF>
static inline void kernel_wide(int K, const float* __restrict a, const float* __restrict x, const int* __restrict off,
                               vf acc[kNCWide][2]) {
  for (int k = 0; k < K; ++k, a += kMRWide) {
    if (PF) {
      __builtin_prefetch(a + kPrefetchAhead, 0, 2);
      if (kMRWide * 4 > 64) __builtin_prefetch(a + kPrefetchAhead + kMRWide / 2, 0, 2);  // a k-row past one line
    }
    const vf a0 = vec_load(a), a1 = vec_load(a + kVL);
    const float* b = x + off[k];
    for (int n = 0; n < kNCWide; ++n) {
      const vf bv = b[n] - (vf){};  // broadcast
      acc[n][0] += a0 * bv;
      acc[n][1] += a1 * bv;
    }
  }
}

namespace {

// The first n < kVL floats of a vector, to and from memory: masked moves
// where the ISA has them (AVX-512), else through a stack copy.
inline vf load_part(const float* p, int n) {
#if defined(__AVX512F__)
  return (vf)_mm512_maskz_loadu_ps(static_cast<__mmask16>((1u << n) - 1), p);
#else
  float t[kVL] = {};
  std::memcpy(t, p, sizeof(float) * n);
  return vec_load(t);
#endif
}
inline void store_part(float* p, vf v, int n) {
#if defined(__AVX512F__)
  _mm512_mask_storeu_ps(p, static_cast<__mmask16>((1u << n) - 1), (__m512)v);
#else
  float t[kVL];
  vec_store(t, v);
  std::memcpy(p, t, sizeof(float) * n);
#endif
}

// One tile (NV x kVL columns from xb, w <= NV kVL of them wanted) of one
// K block [k0, k0 + kc), A panels [p_begin, p_end): C rows at c + m ld_m.
template <int NV>
void tile(const PackedA& A, const int* off, const float* xb, int k0, int kc, const float* bias, float* c, size_t ld_m, int w, int p_begin,
          int p_end, float* panel) {
  constexpr int NR = NV * kVL;
  const int M = A.M, K = A.K;
  const bool first = k0 == 0;
  // With many A panels per tile, gather the tile's B rows into one
  // contiguous panel first: the rows of a conv input lie far apart (one
  // page or more each), the panel is read once per A panel.
  const bool pack = p_end - p_begin >= kPackPanels, pf = A.data.size() * sizeof(float) > kPrefetchBytes;
  if (pack)
    for (int k = 0; k < kc; ++k)
      for (int v = 0; v < NV; ++v) vec_store(panel + static_cast<size_t>(k) * NR + v * kVL, vec_load(xb + off[k0 + k] + v * kVL));
  for (int p = p_begin; p < p_end; ++p) {
    vf acc[kMR][NV];
    for (int i = 0; i < kMR; ++i) {
      const int m = p * kMR + i;
      const float* src = c + static_cast<size_t>(m) * ld_m;
      for (int v = 0; v < NV; ++v) {
        const int n = std::min(kVL, w - v * kVL);
        if (first || m >= M) acc[i][v] = ((first && bias && m < M) ? bias[m] : 0.f) - (vf){};
        else if (n == kVL) acc[i][v] = vec_load(src + v * kVL);
        else acc[i][v] = n > 0 ? load_part(src + v * kVL, n) : (vf){};
      }
    }
    const float* ap = A.data.data() + (static_cast<size_t>(p) * K + k0) * kMR;
    if (pf) {
      if (pack) kernel_packed<NV, true>(kc, ap, panel, acc);
      else kernel<NV, true>(kc, ap, xb, off + k0, acc);
    } else {
      if (pack) kernel_packed<NV, false>(kc, ap, panel, acc);
      else kernel<NV, false>(kc, ap, xb, off + k0, acc);
    }
    for (int i = 0; i < kMR && p * kMR + i < M; ++i) {
      float* dst = c + static_cast<size_t>(p * kMR + i) * ld_m;
      for (int v = 0; v < NV; ++v) {
        const int n = std::min(kVL, w - v * kVL);
        if (n == kVL) vec_store(dst + v * kVL, acc[i][v]);
        else if (n > 0) store_part(dst + v * kVL, acc[i][v], n);
      }
    }
  }
}

// Tiles [tile_begin, tile_end) of the (row, NV x kVL-column) tiles of
// gemm_conv, A panels [p_begin, p_end) of each. NV = kNV normally; a GEMM
// narrower than that runs with NV = 1 (half-empty tiles cost as much as
// full ones), and so does a row's last tile when it needs one vector only.
template <int NV>
void conv_tiles(const PackedA& A, const int* off, const float* x, size_t x_row, int cols, const float* bias, GemmOut out, int tile_begin,
                int tile_end, int p_begin, int p_end) {
  // K is cut into blocks of kKC so that one tile's B rows (kKC x NR floats)
  // stay in L1 while every A panel streams past them; C holds the partial
  // sums between blocks (GotoBLAS-style blocking, on the implicit B).
  constexpr int kKC = MG_GEMM_KC, NR = NV * kVL;
  alignas(64) float panel[kKC * NR];
  const int K = A.K, tiles_per_row = (cols + NR - 1) / NR;
  for (int k0 = 0; k0 < K; k0 += kKC) {
    const int kc = std::min(kKC, K - k0);
    for (int t = tile_begin; t < tile_end; ++t) {
      const int r = t / tiles_per_row, t0 = t % tiles_per_row * NR, w = std::min(NR, cols - t0);
      const float* xb = x + r * x_row + t0;
      float* c = out.c + r * out.ld_row + t0;
      if (NV > 1 && w <= kVL) tile<1>(A, off, xb, k0, kc, bias, c, out.ld_m, w, p_begin, p_end, panel);
      else tile<NV>(A, off, xb, k0, kc, bias, c, out.ld_m, w, p_begin, p_end, panel);
    }
  }
}

template <int NV>
void gemm_run(const PackedA& A, const int* off, const float* x, size_t x_row, int rows, int cols, const float* bias, GemmOut out,
              ThreadPool* pool) {
  constexpr int NR = NV * kVL;
  const int tiles = rows * ((cols + NR - 1) / NR);
  const double flops = 2.0 * A.M * A.K * rows * cols;
  const int panels = (A.M + kMR - 1) / kMR;
  if (pool && pool->threads() > 1 && flops >= kGemmThreadFlops) {
    // Split the output tiles; a GEMM with few of them (a stride-2 conv on a
    // short input, a ConvT) splits its A panels instead.
    if (tiles >= 2 * pool->threads()) {
      pool->parallel_for(tiles, [&](int begin, int end) { conv_tiles<NV>(A, off, x, x_row, cols, bias, out, begin, end, 0, panels); });
      return;
    }
    if (panels >= 2) {
      pool->parallel_for(panels, [&](int begin, int end) { conv_tiles<NV>(A, off, x, x_row, cols, bias, out, 0, tiles, begin, end); });
      return;
    }
  }
  conv_tiles<NV>(A, off, x, x_row, cols, bias, out, 0, tiles, 0, panels);
}

// gemm_conv with A in kMRWide-row panels: blocks (panel p, row r, kNCWide
// columns from c0), item i = (p rows + r) chunks + chunk, over all of K at
// once; a panel's blocks one after another, so that it streams in once and
// stays in L2 for the rest. The last chunk of a row reads B up to
// kNCWide - 1 floats past cols (within kGemmSlack).
void wide_blocks(const PackedA& A, const int* off, const float* x, size_t x_row, int rows, int cols, const float* bias, GemmOut out,
                 int begin, int end) {
  const int M = A.M, K = A.K, chunks = (cols + kNCWide - 1) / kNCWide;
  const bool pf = A.data.size() * sizeof(float) > kPrefetchBytes;
  for (int i = begin; i < end; ++i) {
    const int p = i / (rows * chunks), r = i / chunks % rows, c0 = i % chunks * kNCWide, w = std::min(kNCWide, cols - c0);
    alignas(64) float t[kNCWide][kMRWide];
    for (int j = 0; j < kMRWide; ++j) t[0][j] = bias && p * kMRWide + j < M ? bias[p * kMRWide + j] : 0.f;
    vf acc[kNCWide][2];
    for (int n = 0; n < kNCWide; ++n) {
      acc[n][0] = vec_load(t[0]);
      acc[n][1] = vec_load(t[0] + kVL);
    }
    const float* ap = A.data.data() + static_cast<size_t>(p) * K * kMRWide;
    const float* xb = x + r * x_row + c0;
    if (pf) kernel_wide<true>(K, ap, xb, off, acc);
    else kernel_wide<false>(K, ap, xb, off, acc);
    for (int n = 0; n < kNCWide; ++n) {
      vec_store(t[n], acc[n][0]);
      vec_store(t[n] + kVL, acc[n][1]);
    }
    float* c = out.c + r * out.ld_row + c0;
    for (int j = 0; j < kMRWide && p * kMRWide + j < M; ++j) {
      float* dst = c + static_cast<size_t>(p * kMRWide + j) * out.ld_m;
      for (int n = 0; n < w; ++n) dst[n] = t[n][j];
    }
  }
}

void gemm_wide(const PackedA& A, const int* off, const float* x, size_t x_row, int rows, int cols, const float* bias, GemmOut out,
               ThreadPool* pool) {
  const int items = rows * ((cols + kNCWide - 1) / kNCWide) * ((A.M + kMRWide - 1) / kMRWide);
  const double flops = 2.0 * A.M * A.K * rows * cols;
  if (pool && pool->threads() > 1 && flops >= kGemmThreadFlops && items >= 2)
    pool->parallel_for(items, [&](int begin, int end) { wide_blocks(A, off, x, x_row, rows, cols, bias, out, begin, end); });
  else
    wide_blocks(A, off, x, x_row, rows, cols, bias, out, 0, items);
}

}  // namespace

void gemm_conv(const PackedA& A, const int* off, const float* x, size_t x_row, int rows, int cols, const float* bias, GemmOut out,
               ThreadPool* pool) {
  if (A.mr == kMRWide) return gemm_wide(A, off, x, x_row, rows, cols, bias, out, pool);
  if (kNV > 1 && cols <= kVL) return gemm_run<1>(A, off, x, x_row, rows, cols, bias, out, pool);
  gemm_run<kNV>(A, off, x, x_row, rows, cols, bias, out, pool);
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
