#include "generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>

#include "gemm.h"
#include "parallel.h"
#include "winograd.h"

#if MG_HAVE_XNNPACK
#include <pthreadpool.h>
#include <xnnpack.h>
#endif

namespace mg {

const char* backend_name(Backend b) {
  switch (b) {
    case Backend::Auto: return "auto";
    case Backend::Portable: return "portable";
    case Backend::Xnnpack: return "xnnpack";
    case Backend::Eigen: return "eigen";
  }
  return "?";
}

bool backend_available(Backend b) {
#if MG_HAVE_XNNPACK
  (void)b;
  return true;
#else
  return b != Backend::Xnnpack;
#endif
}

Status backend_parse(const std::string& name, Backend* out) {
  if (name == "auto") *out = Backend::Auto;
  else if (name == "portable") *out = Backend::Portable;
  else if (name == "xnnpack") *out = Backend::Xnnpack;
  else if (name == "eigen") *out = Backend::Eigen;
  else return errorf("unknown backend '%s' (auto, portable, xnnpack, eigen)", name.c_str());
  if (!backend_available(*out)) return errorf("backend '%s' is not built into this binary", name.c_str());
  return Status();
}

namespace {

enum class Kind { Conv, ConvT, Out };

struct Layer {
  Kind kind;
  int cin, cout, kh, kw, stride_t, up;
  int h_in, h_out;
  std::vector<float> w;      // PyTorch layout ([cout][cin][kh][kw]; ConvT [cin][cout][kh][kw])
  PackedA a;                 // portable: Conv/Out [cout][cin*kh*kw]; ConvT [cout*kh*kw][cin]
  std::vector<float> a_plain;  // eigen baseline: the same A row-major
  std::vector<float> bias;   // [cout]; empty: none
  std::vector<float> aff_w, aff_b;  // AdaIN affine [2*cout][W], [2*cout]; empty: no AdaIN
  std::vector<float> gamma_beta;    // [2*cout] for the current w
  // A w per frame (forward's w_frames): [2*cout][T >> level] for this pass,
  // the layer's output running at T >> level frames; track_frames 0: none.
  int level = 0, track_frames = 0;
  std::vector<float> gb_track;
  PackedA aff_a;  // aff_w packed, for the affine of a w per frame
  // Portable, stride-1 convs in Winograd form (see conv_winograd): one
  // packed A per tap position; the most tiles per row it was planned for.
  std::vector<PackedA> wa;
  int wtiles = 0;
  const Winograd* wg = nullptr;  // the F(m, K) it runs in
  // Portable, a direct skip half (see skip_direct): A over kernel rows 1-2
  // (the top output row, whose row above is zero) and 0-1 (the bottom one).
  PackedA a_top, a_bot;
  // Portable ConvT (see conv_t): A of the even and odd output frames,
  // [(cout, kh)][(cin, 2 taps)], and the bias of each of its rows; in
  // Winograd form, wa holds phase q's A at q alpha + xi instead.
  PackedA a_phase[2];
  std::vector<float> bias_rows;
  std::string name;  // its tensors' prefix: enc0, up1, dec1, ...
};

// AdaIN folded into one affine per channel: y = x * scale + shift, from the
// channel's statistics and the style's gamma, beta. Both layouts use it.
inline void adain_affine(const Layer& L, int c, double mean, double var, float eps, float* scale, float* shift) {
  *scale = L.gamma_beta[c] / std::sqrt(static_cast<float>(var) + eps);
  *shift = L.gamma_beta[L.cout + c] - static_cast<float>(mean) * *scale;
}
inline float leaky(float t, float slope) { return t >= 0 ? t : t * slope; }

inline int reflect(int t, int T) {
  if (T == 1) return 0;
  while (t < 0 || t >= T) t = t < 0 ? -t : 2 * T - 2 - t;
  return t;
}

// The decoder's skip input is the encoder feature map (3 rows) tiled along
// the joint axis H, and a conv with kernel height 3 and zero padding sees
// only 5 distinct row neighbourhoods in it: the top row, the three interior
// phases and the bottom row. So the skip half of dec{i} is computed (by the
// Winograd, eigen and xnnpack paths) over a 6-row tiling (rows s0 s1 s2 s0
// s1 s2) and output row h takes row skip_row(h, H) of that: exact, and
// 27 / 6 times less work at H = 27.
inline int skip_rows(int H) { return model_skip_rows(H); }
inline int skip_row(int h, int H) {
  if (H <= 6) return h;
  if (h == 0) return 0;
  if (h == H - 1) return 5;
  return h % 3 == 0 ? 3 : h % 3;
}

// The portable backend's direct skip half reads the 3 encoder rows in
// place instead (no tiling copy), one GEMM per distinct neighbourhood: the
// top row (kernel rows 1-2 on encoder rows 0, 1), the interior phases (row
// h, 1 <= h <= H - 2, as skip kind 1 + (h - 1) % 3) and the bottom row
// (kernel rows 0-1): 4 1/3 rows of full-kernel work at H >= 5, not 6.
inline int skip_kinds(int H) { return 2 + std::min(3, H - 2); }
inline int skip_kind(int h, int H) { return h == 0 ? 0 : h == H - 1 ? skip_kinds(H) - 1 : 1 + (h - 1) % 3; }

// Input channels [from, from + count) of a PyTorch Conv2d weight [cout][cin][kh][kw].
std::vector<float> slice_in(const std::vector<float>& w, int cout, int cin, int khw, int from, int count) {
  std::vector<float> o(static_cast<size_t>(cout) * count * khw);
  for (int co = 0; co < cout; ++co)
    std::memcpy(&o[static_cast<size_t>(co) * count * khw], &w[(static_cast<size_t>(co) * cin + from) * khw], sizeof(float) * count * khw);
  return o;
}

// A feature map [C][H][T] stored with its padding: every channel has a zero
// row above and below (the conv's zero padding on H) and every row p
// reflected frames at both ends (the reflect padding in time), so a stride-1
// conv reads its input in place. Row stride R = T + 2p.
struct Act {
  float* d = nullptr;
  int C = 0, H = 0, T = 0, p = 0;
  bool zero_t = false;  // time padding zeros, not reflected: the input of a ConvT
  size_t R() const { return static_cast<size_t>(T) + 2 * p; }
  float* row(int c, int h) const { return d + (static_cast<size_t>(c) * (H + 2) + h + 1) * R() + p; }  // h in [-1, H]
  static size_t floats(int C, int H, int T, int p) { return static_cast<size_t>(C) * (H + 2) * (T + 2 * p) + kGemmSlack + 2 * p; }
};

typedef VecF vf;

// AdaIN's statistics of one channel, gathered row by row where its values
// are written (the pass that writes them, not one more over the map): sums
// shifted by a value near the mean (the channel's first), which keeps the
// variance exact to float rounding.
struct ChannelSums {
  float x0;
  vf s = {}, q = {};
  float ss = 0, qs = 0;
  explicit ChannelSums(float shift) : x0(shift) {}
  void add(const float* v, int T) { sum_into(nullptr, v, nullptr, T); }
  // dst[t] = a[t] + b[t] (b null: a[t]; dst null: not stored), added to the sums.
  void sum_into(float* dst, const float* a, const float* b, int T) {
    const int tv = T / kVL * kVL;
    for (int t = 0; t < tv; t += kVL) {
      vf v = vec_load(a + t);
      if (b) v += vec_load(b + t);
      if (dst) vec_store(dst + t, v);
      const vf d = v - x0;
      s += d;
      q += d * d;
    }
    for (int t = tv; t < T; ++t) {
      const float v = b ? a[t] + b[t] : a[t];
      if (dst) dst[t] = v;
      const float d = v - x0;
      ss += d;
      qs += d * d;
    }
  }
  // Mean and variance of the n values added, into mv[0], mv[1].
  void finish(double n, double* mv) const {
    double a = ss, b = qs;
    for (int k = 0; k < kVL; ++k) {
      a += s[k];
      b += q[k];
    }
    const double m1 = a / n;
    mv[0] = x0 + m1;
    mv[1] = std::max(0.0, b / n - m1 * m1);
  }
};

// Zero rows and reflected (zero_t: zero) ends of every row, after the
// interior is written.
void fill_pads(const Act& a, int c_begin = 0, int c_end = -1) {
  for (int c = c_begin; c < (c_end < 0 ? a.C : c_end); ++c) {
    std::fill(a.row(c, -1) - a.p, a.row(c, -1) - a.p + a.R(), 0.f);
    std::fill(a.row(c, a.H) - a.p, a.row(c, a.H) - a.p + a.R(), 0.f);
    for (int h = 0; h < a.H; ++h) {
      float* r = a.row(c, h);
      for (int t = 1; t <= a.p; ++t) {
        r[-t] = a.zero_t ? 0.f : r[reflect(-t, a.T)];
        r[a.T - 1 + t] = a.zero_t ? 0.f : r[reflect(a.T - 1 + t, a.T)];
      }
    }
  }
}

}  // namespace

// Below this many input channels the transforms and the smaller GEMMs cost
// what the saved multiplications give; natively, below 64 channels, also
// on layers planned for fewer than kWinogradShortFrames frames. Natively
// (AVX-512, F(6, 5)), the default model's pass (1 thread / 2 threads, ms):
// from 64 channels (none of its stride-1 convs) 0.805 / 0.525 at 184
// frames, 1.054 / 0.649 at 256, 0.315 / 0.241 at 64; from 32 channels,
// 0.759-0.763 / 0.489-0.491, 0.973 / 0.598, and 0.350 / 0.249 at 64; so
// with the 48-frame rule (its 48-channel level, 46 frames at 184, then
// direct), 0.773 / 0.492, 0.969 / 0.596, 0.314 / 0.239. From 16
// channels: 0.778 / 0.494 at 184. The paper config's (96 to 384) 1.3 to 1.4 times
// faster. In WebAssembly (4 x 8 tiles) the default model's network pass
// takes 4.3 to 5.1 ms with it from 16 channels, 5.5 to 5.7 ms without. An
// explicit winograd_m applies it from 4 channels on (the tests).
#ifndef MG_WINOGRAD_MIN_CIN
#if defined(__EMSCRIPTEN__)
#define MG_WINOGRAD_MIN_CIN 16
#else
#define MG_WINOGRAD_MIN_CIN 32
#endif
#endif
#ifndef MG_WINOGRAD_SHORT_FRAMES
#if defined(__EMSCRIPTEN__)
#define MG_WINOGRAD_SHORT_FRAMES 0
#else
#define MG_WINOGRAD_SHORT_FRAMES 48
#endif
#endif
constexpr int kWinogradMinCin = MG_WINOGRAD_MIN_CIN, kWinogradMinCinForced = 4;
constexpr int kWinogradShortCin = 64, kWinogradShortFrames = MG_WINOGRAD_SHORT_FRAMES;
// The ConvTs' phases as F(kWinogradMT, 2) from this many input channels
// (winograd_conv_t). Measured natively, one thread, alternated runs: the
// paper config's pass (ConvTs from 192 to 512 channels) 41.5-42.8 -> 39.6-
// 40.3 ms with F(6, 2) (F(4, 2), F(8, 2), F(9, 2) no quicker); the default
// model's with its 64-channel up3 0.85-0.87 -> 0.90-0.92 ms, hence 128.
#ifndef MG_WINOGRAD_MIN_CIN_T
#define MG_WINOGRAD_MIN_CIN_T 128
#endif
#ifndef MG_WINOGRAD_M_T
#define MG_WINOGRAD_M_T 6
#endif
constexpr int kWinogradMinCinT = MG_WINOGRAD_MIN_CIN_T, kWinogradMT = MG_WINOGRAD_M_T;
// The wider tile winograd_layer may choose for the default (winograd_m -1):
// measured with AVX-512 only.
constexpr int kWinogradWideM = 6;
constexpr bool kWinogradWide = kVL == 16;

struct Generator::Impl {
  const Model* model = nullptr;
  ModelConfig cfg;
  Backend backend = Backend::Portable;
  int threads = 1;
  std::unique_ptr<ThreadPool> pool;  // portable: more than one thread
  // Runs f(begin, end) over [0, n) on the pool when the loop has at least
  // this much work (floats touched) to repay a dispatch, else inline.
  template <class F>
  void par(int n, double work, F&& f) const {
    if (pool && work >= 16384) pool->parallel_for(n, f);
    else f(0, n);
  }
  int wino_m = 0;   // requested Winograd tile (portable backend)
  bool wino_forced = false;  // asked for explicitly: on every layer it can serve
  int max_frames = 0;
  std::vector<Layer> enc, up, dec, skip;  // up/dec/skip indexed by level 1..n (0 unused); skip: dec's skip half
  std::vector<Layer*> adain_order;  // the layers with AdaIN in Generator::adain_layers() order: enc0 .. enc{n}, then up{i}, dec{i}
  Layer out;
  // Planned buffers (padded activations, see Act).
  std::vector<float> input_buf;
  std::vector<std::vector<float>> enc_buf, up_buf, skip_buf, dec_buf;
  std::vector<float> input, result, scratch, cols, skip_sum;
  std::vector<LayerStyle> one_style;  // [AdaIN layers]: forward with one style for every layer
  std::vector<float> w_level;  // a w per frame: w averaged per level, [W][T >> l] each
  mutable std::vector<float> track_scratch;  // AdaIN's scale and shift per frame
  std::vector<int> off;
  std::vector<double> stats;  // [cout][2]: AdaIN's mean and variance, from the pass that writes a map
  Winograd wg;       // wg.m == 0: direct convs
  Winograd wg_wide;  // F(6, K) where it fits, chosen per layer (winograd_layer); m 0: none
  Winograd wg_t;     // F(m, 2) for the ConvTs' phases (winograd_conv_t); m 0: none
  std::vector<float> wino_v, wino_u, wino_phase;
  bool profiling = false;
  double conv_s = 0;
  // Adds the time of f() to conv_s when profiling.
  template <class F>
  auto timed(F&& f) {
    if (!profiling) return f();
    auto a = std::chrono::steady_clock::now();
    auto r = f();
    conv_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    return r;
  }
#if MG_HAVE_XNNPACK
  // XNNPACK backend: NHWC buffers (H = joint axis, W = time), one operator per
  // conv layer, set up again only when T changes.
  struct Xnn {
    pthreadpool_t pool = nullptr;
    std::vector<xnn_operator_t> enc_op, up_op, dec_op, skip_op;
    xnn_operator_t out_op = nullptr;
    std::vector<std::vector<float>> enc_in, enc_out, up_out, dec_in, dec_out, skip_in, skip_out;  // padded inputs / outputs
    std::vector<float> out_nhwc;
    int setup_T = -1;
    ~Xnn() {
      for (auto* v : {&enc_op, &up_op, &dec_op, &skip_op})
        for (xnn_operator_t op : *v)
          if (op) xnn_delete_operator(op);
      if (out_op) xnn_delete_operator(out_op);
      if (pool) pthreadpool_destroy(pool);
    }
  };
  std::unique_ptr<Xnn> xnn;
  Status xnn_init(int threads);
  Status xnn_run(int T);
  void adain_nhwc(const Layer& L, float* y, int pixels);
#endif

  Layer make_layer(const std::string& prefix, Kind kind, int cin, int cout, int kh, int kw, int stride_t, int up, int h_in, int h_out,
                   std::vector<float> w, std::vector<float> bias, bool adain) const;
  Status build(const Model& m, int frames);
  template <class F>
  void each_adain_layer(F&& f) {  // f(layer, index) over adain_order
    for (size_t k = 0; k < adain_order.size(); ++k) f(*adain_order[k], static_cast<int>(k));
  }
  int adain_count() const { return static_cast<int>(adain_order.size()); }
  void set_style(const LayerStyle* layers, int T);
  Act act(std::vector<float>& buf, int C, int H, int T) const { return Act{buf.data(), C, H, T, cfg.kernel / 2}; }
  void im2col(const Layer& L, const Act& x, int To, float* col);
  void conv(const Layer& L, const Act& x, GemmOut y, double* stats = nullptr);
  void winograd_layer(Layer& L, int max_t) const;
  void conv_winograd(const Layer& L, const Act& x, GemmOut y);
  void winograd_gemms(const Layer& L, int q, const float* v, size_t pv, int cols, size_t pu);
  void winograd_conv_t(Layer& L, int max_tin) const;
  void conv_t(const Layer& L, const Act& x, const Act& y, double* stats);
  bool skip_direct(const Layer& S) const { return backend == Backend::Portable && S.wa.empty(); }
  void skip_conv(const Layer& S, const Act& e, int H, float* out);
  void adain(const Layer& L, const Act& y, const double* stats = nullptr) const;
  void run(int T);
};

Layer Generator::Impl::make_layer(const std::string& prefix, Kind kind, int cin, int cout, int kh, int kw, int stride_t, int up, int h_in,
                                  int h_out, std::vector<float> w, std::vector<float> bias, bool with_adain) const {
  Layer L{kind, cin, cout, kh, kw, stride_t, up, h_in, h_out, std::move(w), {}, {}, std::move(bias), {}, {}, {}, 0, 0, {}, {}, {}, 0, nullptr, {}, {}, {}, {}, prefix};
  if (backend == Backend::Portable && kind == Kind::ConvT) {
    // Output frame 2t takes taps kw = 1 (input frame t) and 3 (t - 1), frame
    // 2t + 1 taps 2 (t) and 0 (t + 1): A_q[(co, kh)][(ci, j)] = w[ci][co][kh][tap_q,j].
    const int taps[2][2] = {{1, 3}, {2, 0}}, rows = cout * kh;
    for (int q = 0; q < 2; ++q) {
      std::vector<float> a(static_cast<size_t>(rows) * cin * 2);
      for (int r = 0; r < rows; ++r)
        for (int ci = 0; ci < cin; ++ci)
          for (int j = 0; j < 2; ++j) a[(static_cast<size_t>(r) * cin + ci) * 2 + j] = L.w[(static_cast<size_t>(ci) * rows + r) * kw + taps[q][j]];
      gemm_pack_a(rows, cin * 2, a.data(), &L.a_phase[q]);
    }
    for (int r = 0; r < rows; ++r) L.bias_rows.push_back(L.bias[r / kh]);
  } else if (backend == Backend::Portable || backend == Backend::Eigen) {
    std::vector<float> a;
    int rows = cout, depth = cin * kh * kw;
    if (kind == Kind::ConvT) {  // PyTorch [cin][cout][kh][kw] -> A[(cout, kh, kw)][cin]
      rows = cout * kh * kw;
      depth = cin;
      a.resize(static_cast<size_t>(rows) * cin);
      for (int ci = 0; ci < cin; ++ci)
        for (int r = 0; r < rows; ++r) a[static_cast<size_t>(r) * cin + ci] = L.w[static_cast<size_t>(ci) * rows + r];
    } else {
      a = L.w;  // [cout][cin][kh][kw] is already row-major M x K
    }
    if (backend == Backend::Portable) gemm_pack_a(rows, depth, a.data(), &L.a);
    else L.a_plain = std::move(a);
  }
  if (with_adain) {
    L.aff_w = model->tensor(prefix + ".affine.weight");
    L.aff_b = model->tensor(prefix + ".affine.bias");
    L.gamma_beta.resize(2 * static_cast<size_t>(cout));
    gemm_pack_a(2 * cout, cfg.style_dim, L.aff_w.data(), &L.aff_a);
  }
  return L;
}

Status Generator::Impl::build(const Model& m, int frames) {
  model = &m;
  cfg = m.config;
  const int n = cfg.levels(), K = cfg.kernel, p = K / 2;
  if (frames < cfg.time_multiple() * 2 || frames % cfg.time_multiple() != 0)
    return errorf("max_frames %d must be a multiple of %d and at least %d", frames, cfg.time_multiple(), 2 * cfg.time_multiple());
  if (frames > (1 << 16)) return errorf("max_frames %d is above the limit of 65536", frames);
  max_frames = frames;
  auto conv_w = [&](const std::string& pre) { return m.tensor(pre + ".conv.weight"); };
  auto conv_b = [&](const std::string& pre) { return m.tensor(pre + ".conv.bias"); };
  enc.clear();
  up.assign(n + 1, Layer{});
  dec.assign(n + 1, Layer{});
  skip.assign(n + 1, Layer{});
  for (int i = 0; i <= n; ++i) {
    const std::string pre = "enc" + std::to_string(i);
    enc.push_back(make_layer(pre, Kind::Conv, i == 0 ? cfg.input_channels() : cfg.widths[i - 1], cfg.widths[i], 3, K, i == 0 ? 1 : 2, 1, 3, 3, conv_w(pre),
                             conv_b(pre), true));
    enc.back().level = i;
  }
  for (int i = n; i >= 1; --i) {
    const int hin = cfg.joint_axis(i), hout = cfg.joint_axis(i - 1), c = cfg.widths[i - 1], u = cfg.joint_up[i - 1];
    const std::string pu = "up" + std::to_string(i), pd = "dec" + std::to_string(i);
    up[i] = make_layer(pu, Kind::ConvT, cfg.widths[i], c, u, 4, 2, u, hin, hout, conv_w(pu), conv_b(pu), true);
    // dec{i} over concat(up, skip): the up half with bias and AdaIN, the skip half on its own rows.
    const std::vector<float>& wd = m.tensor(pd + ".conv.weight");
    dec[i] = make_layer(pd, Kind::Conv, c, c, 3, K, 1, 1, hout, hout, slice_in(wd, c, 2 * c, 3 * K, 0, c), conv_b(pd), true);
    up[i].level = dec[i].level = i - 1;
    skip[i] = make_layer(pd, Kind::Conv, c, c, 3, K, 1, 1, skip_rows(hout), skip_rows(hout), slice_in(wd, c, 2 * c, 3 * K, c, c), {}, false);
  }
  adain_order.clear();
  for (Layer& L : enc) adain_order.push_back(&L);
  for (int i = 1; i <= n; ++i) {
    adain_order.push_back(&up[i]);
    adain_order.push_back(&dec[i]);
  }
  // Winograd F(m, K) for the portable backend's stride-1 convs, with m cut
  // so that the tile fits (m + K - 1 <= kWinogradMaxAlpha).
  wg = wg_wide = Winograd();
  const int wm = std::min(wino_m, kWinogradMaxAlpha + 1 - K);
  if (backend == Backend::Portable && wm >= 1 && wm + K - 1 >= 4) MG_TRY(winograd_make(wm, K, &wg));
  if (kWinogradWide && wg.m == kWinogradM && !wino_forced && kWinogradWideM + K - 1 <= kWinogradMaxAlpha)
    MG_TRY(winograd_make(kWinogradWideM, K, &wg_wide));
  const int wm_t = wino_forced || wino_m == 0 ? wino_m : kWinogradMT;  // 0: direct convs
  if (backend == Backend::Portable && wm_t + 1 >= 4 && wm_t + 1 <= kWinogradMaxAlpha) MG_TRY(winograd_make(wm_t, 2, &wg_t));
  for (int i = 1; i <= n; ++i) {
    winograd_conv_t(up[i], frames >> i);
    winograd_layer(dec[i], frames >> (i - 1));
    winograd_layer(skip[i], frames >> (i - 1));
    Layer& S = skip[i];
    if (!skip_direct(S)) continue;
    for (int top = 0; top < 2; ++top) {  // kernel rows 1-2 (top), 0-1 (bottom)
      std::vector<float> a(static_cast<size_t>(S.cout) * S.cin * 2 * K);
      for (int co = 0; co < S.cout; ++co)
        for (int ci = 0; ci < S.cin; ++ci)
          std::memcpy(&a[(static_cast<size_t>(co) * S.cin + ci) * 2 * K], &S.w[((static_cast<size_t>(co) * S.cin + ci) * 3 + top) * K],
                      sizeof(float) * 2 * K);
      gemm_pack_a(S.cout, S.cin * 2 * K, a.data(), top ? &S.a_top : &S.a_bot);
    }
  }
  const int h0 = cfg.joint_axis(0);
  out = make_layer("out", Kind::Out, cfg.widths[0], cfg.out_channels(), h0, 1, 1, 1, h0, 1, m.tensor("out.weight"), m.tensor("out.bias"), false);

  // Buffers for the largest T. A plan that would not fit is refused before
  // anything is allocated: offsets into one buffer are ints, and all buffers
  // together are capped at 2 GiB (the wasm heap's limit).
  std::vector<std::pair<std::vector<float>*, size_t>> plan;
  auto alloc = [&](std::vector<float>& v, size_t n) { plan.push_back({&v, n}); };
  alloc(input_buf, Act::floats(cfg.input_channels(), 3, frames, p));
  enc_buf.assign(n + 1, {});
  up_buf.assign(n + 1, {});
  skip_buf.assign(n + 1, {});
  dec_buf.assign(n + 1, {});
  const bool eigen = backend == Backend::Eigen;
  size_t cols_max = 0, scratch_max = 0, skip_max = 0, off_max = static_cast<size_t>(out.cin) * out.kh;
  for (int i = 0; i <= n; ++i) {
    const int T = frames >> i;
    alloc(enc_buf[i], Act::floats(cfg.widths[i], 3, T, p));
    cols_max = std::max(cols_max, static_cast<size_t>(enc[i].cin) * 3 * K * 3 * T);  // im2col (stride 2, eigen)
    scratch_max = std::max(scratch_max, static_cast<size_t>(cfg.widths[i]) * 3 * (T + p + 1));  // the dense output of a stride-2 conv
    if (i > 0) cols_max = std::max(cols_max, static_cast<size_t>(enc[i].cin) * 2 * (3 + 2) * (T + p + 1));  // its phase-split input: 2 phases x 3 rows + 2 zero rows
    off_max = std::max(off_max, static_cast<size_t>(enc[i].cin) * 3 * K);
  }
  for (int i = n; i >= 1; --i) {
    const int T = frames >> (i - 1), H = cfg.joint_axis(i - 1), c = cfg.widths[i - 1], hs = skip_rows(H);
    alloc(up_buf[i], Act::floats(c, H, T, p));
    if (!skip_direct(skip[i])) alloc(skip_buf[i], Act::floats(c, hs, T, p));
    alloc(dec_buf[i], Act::floats(c, H, T, p));
    // a ConvT's GEMM output: eigen 4 planes [(c, u, 4)][Hin][Tin], portable 2 [(c, u)][Hin][Tin + 2p]
    scratch_max = std::max(scratch_max, static_cast<size_t>(c) * cfg.joint_up[i - 1] * cfg.joint_axis(i) *
                                            (eigen ? 4 * (frames >> i) : 2 * ((frames >> i) + 2 * p)));
    skip_max = std::max(skip_max, static_cast<size_t>(c) * std::max(hs, skip_kinds(H)) * T);
    if (eigen) {  // im2col of the stride-1 convs, the gathered ConvT input, the dense outputs
      scratch_max = std::max(scratch_max, static_cast<size_t>(c) * H * T);
      cols_max = std::max(cols_max, static_cast<size_t>(c) * 3 * K * H * T);
      cols_max = std::max(cols_max, static_cast<size_t>(cfg.widths[i]) * cfg.joint_axis(i) * (frames >> i));
    }
    off_max = std::max(off_max, std::max(static_cast<size_t>(c) * 3 * K, static_cast<size_t>(2 * cfg.widths[i])));
  }
  if (eigen) cols_max = std::max(cols_max, static_cast<size_t>(out.cin) * h0 * frames);
  size_t wv_max = 0, wu_max = 0, wp_max = 0;
  for (int i = 1; i <= n; ++i)
    for (const Layer* L : {&up[i], &dec[i], &skip[i]}) {
      if (L->wa.empty()) continue;
      // planes [alpha][cin][rows][tiles] in, [alpha][M][rows][tiles] out
      const bool t = L->kind == Kind::ConvT;
      const size_t rows_in = t ? L->h_in : L->h_out + 2, rows_out = t ? L->h_in : L->h_out, M = static_cast<size_t>(L->cout) * (t ? L->kh : 1);
      wv_max = std::max(wv_max, static_cast<size_t>(L->wg->alpha) * L->cin * rows_in * L->wtiles + kGemmSlack);
      wu_max = std::max(wu_max, static_cast<size_t>(L->wg->alpha) * M * rows_out * L->wtiles + 16);
      wp_max = std::max(wp_max, winograd_phase_floats(L->wtiles, L->wg->m));
    }
  alloc(wino_v, wv_max);
  alloc(wino_u, wu_max);
  alloc(wino_phase, wp_max * threads);
  alloc(cols, cols_max + kGemmSlack);
  for (int w : cfg.widths) scratch_max = std::max(scratch_max, static_cast<size_t>(4 * w));
  alloc(scratch, std::max(scratch_max, static_cast<size_t>(2 * cfg.out_channels())));
  alloc(skip_sum, skip_max);
  // A w per frame: w per level, each AdaIN layer's gamma and beta per frame,
  // and the per-frame scale and shift (per thread; NHWC: [T][C] of a layer).
  const int maxc = *std::max_element(cfg.widths.begin(), cfg.widths.end());
  alloc(w_level, static_cast<size_t>(cfg.style_dim) * 2 * frames + kGemmSlack);
  off_max = std::max(off_max, static_cast<size_t>(cfg.style_dim));
  alloc(track_scratch, std::max(static_cast<size_t>(2) * (frames + kVL) * threads, static_cast<size_t>(2) * maxc * frames));
  each_adain_layer([&](Layer& L, int) { alloc(L.gb_track, static_cast<size_t>(2) * L.cout * (frames >> L.level)); });
  size_t planned = 0;
  for (const auto& b : plan) {
    planned += b.second;
    if (b.second > static_cast<size_t>(INT32_MAX) / 2 || planned > (size_t{1} << 29))
      return errorf("the generator's buffers for %d frames of this model would need more than 2 GiB; use fewer frames per pass", frames);
  }
  for (const auto& b : plan) b.first->assign(b.second, 0.f);
  off.assign(off_max, 0);
  one_style.assign(adain_count(), LayerStyle{});
  stats.assign(2 * static_cast<size_t>(*std::max_element(cfg.widths.begin(), cfg.widths.end())), 0.0);
  input.resize(static_cast<size_t>(cfg.input_rows()) * frames);
  result.resize(static_cast<size_t>(cfg.out_channels()) * frames);
  return Status();
}

// Row-major im2col [cin * kh * kw][h_out * To] of a padded feature map, for
// the eigen baseline (zero padding kh / 2 on H unless
// kh spans all of H as in `out`; reflect padding kw / 2 in time).
void Generator::Impl::im2col(const Layer& L, const Act& x, int To, float* col) {
  const int ph = L.kind == Kind::Out ? 0 : L.kh / 2, pw = L.kw / 2, st = L.stride_t;
  for (int ci = 0; ci < L.cin; ++ci)
    for (int dh = 0; dh < L.kh; ++dh)
      for (int dw = 0; dw < L.kw; ++dw)
        for (int ho = 0; ho < L.h_out; ++ho, col += To) {
          const float* src = x.row(ci, ho + dh - ph) + dw - pw;
          if (st == 1) std::memcpy(col, src, sizeof(float) * To);
          else
            for (int to = 0; to < To; ++to) col[to] = src[st * to];
        }
}

// Conv2d (kernel kh x kw, stride (1, stride_t)) of a padded map into y
// (element (co, ho, to) at y.c[co * ld_m + ho * ld_row + to]). Portable,
// stride 1: the implicit GEMM reads x in place; otherwise im2col first.
// stats (portable, stride 2): AdaIN's statistics of the output, gathered
// as it is copied into y.
void Generator::Impl::conv(const Layer& L, const Act& x, GemmOut y, double* stats) {
  const int To = x.T / L.stride_t, Kd = L.cin * L.kh * L.kw;
  if (backend == Backend::Eigen) {
    im2col(L, x, To, cols.data());
    const int N = L.h_out * To;
    float* dense = scratch.data();
    if ((L.h_out == 1 || y.ld_row == static_cast<size_t>(To)) && y.ld_m == static_cast<size_t>(N)) dense = y.c;
    gemm_eigen(L.cout, N, Kd, L.a_plain.data(), cols.data(), L.bias.empty() ? nullptr : L.bias.data(), dense);
    if (dense != y.c)
      for (int co = 0; co < L.cout; ++co)
        for (int ho = 0; ho < L.h_out; ++ho)
          std::memcpy(y.c + co * y.ld_m + ho * y.ld_row, dense + (static_cast<size_t>(co) * L.h_out + ho) * To, sizeof(float) * To);
    return;
  }
  if (!L.wa.empty()) return conv_winograd(L, x, y);
  const float* bias = L.bias.empty() ? nullptr : L.bias.data();
  if (L.stride_t == 1) {
    const int ph = L.kind == Kind::Out ? 0 : L.kh / 2, pw = L.kw / 2;
    const size_t R = x.R();
    int* o = off.data();
    for (int ci = 0; ci < L.cin; ++ci)
      for (int dh = 0; dh < L.kh; ++dh)
        for (int dw = 0; dw < L.kw; ++dw) *o++ = static_cast<int>((static_cast<size_t>(ci) * (x.H + 2) + dh - ph + 1) * R + dw - pw + x.p);
    if (L.h_out > 1 && y.ld_row == R) {
      // y has x's row layout: run all rows as one GEMM over the padded rows
      // (column r R + t), so no row ends in a part-empty tile. Columns past
      // a row's end land in y's padding, which AdaIN's fill_pads rewrites.
      gemm_conv(L.a, off.data(), x.d, 0, 1, static_cast<int>((L.h_out - 1) * R + To), bias, GemmOut{y.c, y.ld_m, 0}, pool.get());
      return;
    }
    gemm_conv(L.a, off.data(), x.d, R, L.h_out, To, bias, y, pool.get());
    return;
  }
  // Stride 2 (the encoder, kernel 3 x K, zero rows above and below): split
  // every input row into its even and odd frames, P[ci][q][h][j] =
  // x[ci][h - 1][2 j + q - p], so that tap dw of output frame t reads
  // P[.][dw % 2][.][t + dw / 2], unit stride in t: an implicit GEMM again,
  // over all output rows at once (column h Lp + t), into a dense scratch,
  // then into y's rows. The split copies the input once, where an im2col
  // would copy it K times.
  const int H = x.H, Lp = To + L.kw / 2 + 1, pw = L.kw / 2;
  const size_t rs = static_cast<size_t>(H + 2) * Lp;  // one (ci, q) block
  float* P = cols.data();
  for (int ci = 0; ci < L.cin; ++ci)
    for (int q = 0; q < 2; ++q) {
      float* blk = P + (static_cast<size_t>(ci) * 2 + q) * rs;
      std::fill_n(blk, Lp, 0.f);
      std::fill_n(blk + static_cast<size_t>(H + 1) * Lp, Lp, 0.f);
      for (int h = 0; h < H; ++h) {
        const float* src = x.row(ci, h);
        float* dst = blk + static_cast<size_t>(h + 1) * Lp;
        for (int j = 0; j < Lp; ++j) {
          const int t = 2 * j + q - pw;
          dst[j] = t <= x.T - 1 + x.p ? src[t] : 0.f;
        }
      }
    }
  int* o = off.data();
  for (int ci = 0; ci < L.cin; ++ci)
    for (int dh = 0; dh < L.kh; ++dh)
      for (int dw = 0; dw < L.kw; ++dw) *o++ = static_cast<int>((static_cast<size_t>(ci) * 2 + dw % 2) * rs + static_cast<size_t>(dh) * Lp + dw / 2);
  const size_t N = static_cast<size_t>(L.h_out) * Lp;
  gemm_conv(L.a, off.data(), P, 0, 1, static_cast<int>((L.h_out - 1) * Lp + To), bias, GemmOut{scratch.data(), N, 0}, pool.get());
  par(L.cout, static_cast<double>(L.cout) * L.h_out * To * 2, [&](int c_begin, int c_end) {
    for (int co = c_begin; co < c_end; ++co) {
      ChannelSums cs(scratch[static_cast<size_t>(co) * N]);
      for (int ho = 0; ho < L.h_out; ++ho) {
        float* dst = y.c + co * y.ld_m + ho * y.ld_row;
        const float* src = &scratch[(static_cast<size_t>(co) * L.h_out + ho) * Lp];
        if (stats) cs.sum_into(dst, src, nullptr, To);
        else std::memcpy(dst, src, sizeof(float) * To);
      }
      if (stats) cs.finish(static_cast<double>(L.h_out) * To, stats + 2 * co);
    }
  });
}

// Puts a stride-1 conv (kernel 3 x K) in Winograd form, for inputs of up
// to max_t frames: A_xi[co][(ci, dh)] = sum_k G[xi][k] w[co][ci][dh][k].
void Generator::Impl::winograd_layer(Layer& L, int max_t) const {
  if (wg.m == 0 || L.kind != Kind::Conv || L.stride_t != 1 || L.kw != wg.r || L.kh != 3 || L.cin < (wino_forced ? kWinogradMinCinForced : kWinogradMinCin)) return;
  if (!wino_forced && L.cin < kWinogradShortCin && max_t < kWinogradShortFrames) return;
  L.wg = &wg;
  // F(6, K) where the pass is planned at other than a power of two frames
  // (measured on the paper config, 1 thread, interleaved: 3-9 % quicker at
  // 96 to 320 frames, a 10 s walk's 192 included; 4-5 % slower at 64 and
  // 128, no quicker at 256).
  if (wg_wide.m && (max_t & (max_t - 1)) != 0) L.wg = &wg_wide;
  const Winograd& wl = *L.wg;
  const int A = wl.alpha, r = wl.r, kd = L.cin * L.kh;
  std::vector<float> a(static_cast<size_t>(L.cout) * kd);
  L.wtiles = (max_t + wl.m - 1) / wl.m;
  const int mr = gemm_panel_rows(L.h_out * L.wtiles);  // the GEMMs' most columns (conv_winograd)
  L.wa.assign(A, PackedA{});
  for (int xi = 0; xi < A; ++xi) {
    for (int co = 0; co < L.cout; ++co)
      for (int k = 0; k < kd; ++k) {
        const float* w = &L.w[(static_cast<size_t>(co) * kd + k) * r];
        double s = 0;
        for (int t = 0; t < r; ++t) s += wl.G[static_cast<size_t>(xi) * r + t] * w[t];
        a[static_cast<size_t>(co) * kd + k] = static_cast<float>(s);
      }
    gemm_pack_a(L.cout, kd, a.data(), &L.wa[xi], mr);
  }
  L.a = PackedA{};  // the direct form is not used (running short inputs directly measured no faster)
}

// The conv in Winograd form, a block of output rows at a time: transform
// the block's input rows (and one either side, zero beyond the ends) into
// alpha planes (each [cin][rows][tiles], rows packed back to back), run one
// implicit GEMM per plane over the block's rows at once (N = rows x tiles:
// row h + dh of channel ci lies (ci rows + dh) x tiles floats from row h of
// the plane's start, as in a direct conv of kernel width 1), then transform
// the products back into y. Exact up to float rounding (golden tests).
// Blocks of about 2 MB of planes, on one thread: the paper config's level 0
// (96 channels, 81 rows, 10 MB of planes in one block) made its pass slower
// (4 alternated runs: 43.7-44.9 ms against 42.9-43.7 in blocks; 1-4 MB
// alike); on two threads the blocks' smaller GEMMs and extra dispatches
// cost more (28.6-30.0 ms against 31.2-31.4). The default model's planes
// fit one block.
constexpr double kWinogradBlockBytes = 2 << 20;
void Generator::Impl::conv_winograd(const Layer& L, const Act& x, GemmOut y) {
  const Winograd& wg = *L.wg;
  const int A = wg.alpha, H = L.h_out, T = x.T, tiles = (T + wg.m - 1) / wg.m;
  const size_t S = static_cast<size_t>(tiles);
  // On one thread, in blocks of rows whose planes (about
  // kWinogradBlockBytes) stay in cache from the input transform through the
  // GEMMs to the output one.
  const int hb = pool ? H : std::clamp(static_cast<int>(kWinogradBlockBytes / (sizeof(float) * A * L.cin * S)) - 2, 1, H);
  float* v = wino_v.data();
  const size_t phase = winograd_phase_floats(L.wtiles, wg.m);
  for (int h0 = 0; h0 < H; h0 += hb) {
    const int nb = std::min(hb, H - h0), R = nb + 2;  // rows h0 - 1 .. h0 + nb
    const size_t pv = static_cast<size_t>(L.cin) * R * S, pu = static_cast<size_t>(L.cout) * nb * S;
    par(L.cin * R, static_cast<double>(L.cin) * R * T * A, [&](int begin, int end) {
      float* ph = wino_phase.data() + phase * ThreadPool::current();  // one scratch per thread
      for (int i = begin; i < end; ++i) {
        const int ci = i / R, r = i % R, h = h0 - 1 + r;
        float* dst = v + (static_cast<size_t>(ci) * R + r) * S;
        if (h >= 0 && h < H) winograd_input_row(wg, x.row(ci, h), T - 1 + x.p, tiles, ph, dst, pv);
        else
          for (int xi = 0; xi < A; ++xi) std::fill_n(dst + xi * pv, S, 0.f);  // the zero rows
      }
    });
    for (int ci = 0; ci < L.cin; ++ci)
      for (int dh = 0; dh < 3; ++dh) off[ci * 3 + dh] = static_cast<int>((static_cast<size_t>(ci) * R + dh) * S);
    winograd_gemms(L, 0, v, pv, nb * tiles, pu);
    par(L.cout * nb, static_cast<double>(L.cout) * nb * T * A / wg.m, [&](int begin, int end) {
      for (int i = begin; i < end; ++i) {
        const int co = i / nb, h = i % nb;
        winograd_output_row(wg, wino_u.data() + (static_cast<size_t>(co) * nb + h) * S, pu, T, L.bias.empty() ? 0.f : L.bias[co],
                            y.c + co * y.ld_m + (h0 + h) * y.ld_row);
      }
    });
  }
}

// The alpha GEMMs of a layer in Winograd form (phase q's, of a ConvT), from
// the planes at v (pv floats apart, off set) into wino_u (pu apart): each on
// the pool when big enough, else the alpha GEMMs side by side (the default
// model's, about 1 MFLOP each).
void Generator::Impl::winograd_gemms(const Layer& L, int q, const float* v, size_t pv, int cols, size_t pu) {
  const int A = L.wg->alpha;
  const PackedA* wa = L.wa.data() + q * A;
  const double gemm_flops = 2.0 * wa->M * wa->K * cols;
  auto gemms = [&](int begin, int end, ThreadPool* inner) {
    for (int xi = begin; xi < end; ++xi)
      gemm_conv(wa[xi], off.data(), v + xi * pv, 0, 1, cols, nullptr, GemmOut{wino_u.data() + xi * pu, static_cast<size_t>(cols), 0}, inner);
  };
  if (pool && gemm_flops < kGemmThreadFlops && gemm_flops * A >= kGemmThreadFlops)
    pool->parallel_for(A, [&](int begin, int end) { gemms(begin, end, nullptr); });
  else
    gemms(0, A, pool.get());
}

// A portable ConvT's phases in Winograd form F(m, 2) (conv_t): each phase
// is a stride-1 correlation of 2 taps in time, y[t] = g0 x[t - 1] + g1 x[t],
// with g = (w[kw 3], w[kw 1]) on x for the even frames and (w[kw 2],
// w[kw 0]) on x one frame on for the odd ones. A_{q, xi}[(co, kh)][ci] =
// sum_j G[xi][j] g_{q, j}[ci][(co, kh)], for inputs of up to max_tin frames.
void Generator::Impl::winograd_conv_t(Layer& L, int max_tin) const {
  if (wg_t.m == 0 || L.kind != Kind::ConvT || L.cin < (wino_forced ? kWinogradMinCinForced : kWinogradMinCinT)) return;
  L.wg = &wg_t;
  const int A = wg_t.alpha, rows = L.cout * L.kh, taps[2][2] = {{3, 1}, {2, 0}};
  L.wtiles = (max_tin + wg_t.m - 1) / wg_t.m;
  const int mr = gemm_panel_rows(L.h_in * L.wtiles);
  std::vector<float> a(static_cast<size_t>(rows) * L.cin);
  L.wa.assign(2 * A, PackedA{});
  for (int q = 0; q < 2; ++q)
    for (int xi = 0; xi < A; ++xi) {
      const double g0 = wg_t.G[static_cast<size_t>(xi) * 2], g1 = wg_t.G[static_cast<size_t>(xi) * 2 + 1];
      for (int r = 0; r < rows; ++r)
        for (int ci = 0; ci < L.cin; ++ci) {
          const float* w = &L.w[(static_cast<size_t>(ci) * rows + r) * L.kw];
          a[static_cast<size_t>(r) * L.cin + ci] = static_cast<float>(g0 * w[taps[q][0]] + g1 * w[taps[q][1]]);
        }
      gemm_pack_a(rows, L.cin, a.data(), &L.wa[q * A + xi], mr);
    }
  L.a_phase[0] = L.a_phase[1] = PackedA{};
}

// ConvTranspose2d, kernel (u, 4), stride (u, 2), padding (0, 1), into y's
// interior, gathering AdaIN's statistics of y into stats. Output row
// hi u + kh comes from input row hi alone (stride u = kernel height u), and
// frame to from taps kw with to = 2 ti + kw - 1: even frames 2t from kw = 1
// (ti = t) and kw = 3 (ti = t - 1), odd frames 2t + 1 from kw = 2 (ti = t)
// and kw = 0 (ti = t + 1).
void Generator::Impl::conv_t(const Layer& L, const Act& x, const Act& y, double* stats) {
  const int Hin = x.H, Tin = x.T, u = L.up;
  if (backend == Backend::Eigen) {  // one GEMM to columns [(cout, kh, kw)][Hin][Tin] of the dense input, then col2im
    const int Nin = Hin * Tin;
    for (int ci = 0; ci < L.cin; ++ci)
      for (int h = 0; h < Hin; ++h) std::memcpy(&cols[(static_cast<size_t>(ci) * Hin + h) * Tin], x.row(ci, h), sizeof(float) * Tin);
    gemm_eigen(L.cout * L.kh * L.kw, Nin, L.cin, L.a_plain.data(), cols.data(), nullptr, scratch.data());
    for (int co = 0; co < L.cout; ++co) {
      const float b = L.bias[co];
      ChannelSums cs(b + scratch[static_cast<size_t>(co) * u * 4 * Nin + Nin]);  // y(co, 0, 0)
      for (int kh = 0; kh < u; ++kh)
        for (int hi = 0; hi < Hin; ++hi) {
          const float* s0 = &scratch[(((static_cast<size_t>(co) * u + kh) * 4 + 0) * Hin + hi) * Tin];
          const float *s1 = s0 + Nin, *s2 = s1 + Nin, *s3 = s2 + Nin;
          float* row = y.row(co, hi * u + kh);
          for (int t = 0; t < Tin; ++t) {
            row[2 * t] = b + s1[t] + (t > 0 ? s3[t - 1] : 0.f);
            row[2 * t + 1] = b + s2[t] + (t + 1 < Tin ? s0[t + 1] : 0.f);
          }
          cs.add(row, 2 * Tin);
        }
      cs.finish(static_cast<double>(y.H) * y.T, stats + 2 * co);
    }
    return;
  }
  // Portable: one implicit GEMM per output phase, M = cout u, K = 2 cin,
  // over all input rows at once (column hi R + t; x's time padding is zero,
  // see Act::zero_t, so the taps at t - 1 and t + 1 read zeros past the
  // ends), into planes E and O of scratch; then E and O interleave into y.
  const size_t R = x.R(), N = static_cast<size_t>(Hin) * R, M = static_cast<size_t>(L.cout) * u;
  float* planes = scratch.data();
  if (L.wg) {  // in Winograd form (winograd_conv_t): per phase, over all input rows' tiles at once
    const Winograd& wg = *L.wg;
    const int A = wg.alpha, tiles = (Tin + wg.m - 1) / wg.m;
    const size_t S = static_cast<size_t>(tiles), pv = static_cast<size_t>(L.cin) * Hin * S, pu = M * Hin * S;
    const size_t phase = winograd_phase_floats(L.wtiles, wg.m);
    for (int ci = 0; ci < L.cin; ++ci) off[ci] = static_cast<int>(static_cast<size_t>(ci) * Hin * S);
    for (int q = 0; q < 2; ++q) {
      par(L.cin * Hin, static_cast<double>(L.cin) * Hin * Tin * A, [&](int begin, int end) {
        float* ph = wino_phase.data() + phase * ThreadPool::current();
        for (int i = begin; i < end; ++i)
          winograd_input_row(wg, x.row(i / Hin, i % Hin) + q, Tin - 1 - q, tiles, ph, wino_v.data() + i * S, pv);
      });
      winograd_gemms(L, q, wino_v.data(), pv, Hin * tiles, pu);
      par(static_cast<int>(M) * Hin, static_cast<double>(M) * Hin * Tin * A / wg.m, [&](int begin, int end) {
        for (int i = begin; i < end; ++i)
          winograd_output_row(wg, wino_u.data() + i * S, pu, Tin, L.bias_rows[i / Hin], planes + q * M * N + (i / Hin) * N + (i % Hin) * R);
      });
    }
  } else {
    for (int q = 0; q < 2; ++q) {
      for (int ci = 0; ci < L.cin; ++ci) {
        const int base = static_cast<int>(static_cast<size_t>(ci) * (Hin + 2) * R);
        off[2 * ci] = base;
        off[2 * ci + 1] = base + (q == 0 ? -1 : 1);
      }
      gemm_conv(L.a_phase[q], off.data(), x.row(0, 0), 0, 1, static_cast<int>((Hin - 1) * R + Tin), L.bias_rows.data(),
                GemmOut{planes + q * M * N, N, 0}, pool.get());
    }
  }
  par(L.cout, static_cast<double>(L.cout) * y.H * y.T * 2, [&](int co_begin, int co_end) {
    for (int co = co_begin; co < co_end; ++co) {
      ChannelSums cs(planes[static_cast<size_t>(co) * u * N]);  // y(co, 0, 0)
      for (int kh = 0; kh < u; ++kh)
        for (int hi = 0; hi < Hin; ++hi) {
          const float* e = planes + (static_cast<size_t>(co) * u + kh) * N + hi * R;
          const float* o = e + M * N;
          float* row = y.row(co, hi * u + kh);
          for (int t = 0; t < Tin; ++t) {
            row[2 * t] = e[t];
            row[2 * t + 1] = o[t];
          }
          cs.add(row, 2 * Tin);
        }
      cs.finish(static_cast<double>(y.H) * y.T, stats + 2 * co);
    }
  });
}

// The skip half of a dec layer read in place from the encoder map e: one
// GEMM per skip kind (see skip_kinds) into out [cout][kinds][T], each with
// the offsets of the encoder rows its neighbourhood sees.
void Generator::Impl::skip_conv(const Layer& S, const Act& e, int H, float* out) {
  const int kinds = skip_kinds(H), K = S.kw, pw = K / 2, T = e.T;
  const float* base = e.row(0, 0);
  for (int kind = 0; kind < kinds; ++kind) {
    const int h = kind == 0 ? 0 : kind == kinds - 1 ? H - 1 : kind;  // a row of this kind
    const int dh0 = h == 0 ? 1 : 0, dh1 = h == H - 1 ? 1 : 2;      // the kernel rows on non-zero rows
    int* o = off.data();
    for (int ci = 0; ci < S.cin; ++ci)
      for (int dh = dh0; dh <= dh1; ++dh)
        for (int dw = 0; dw < K; ++dw) *o++ = static_cast<int>(e.row(ci, (h + dh - 1) % 3) - base) + dw - pw;
    const PackedA& a = dh0 == 1 ? S.a_top : dh1 == 1 ? S.a_bot : S.a;
    gemm_conv(a, off.data(), base, 0, 1, T, nullptr, GemmOut{out + static_cast<size_t>(kind) * T, static_cast<size_t>(kinds) * T, 0}, pool.get());
  }
}

// AdaIN then LeakyReLU, in place over the interior of y, then its padding.
// stats: each channel's mean and variance ([cout][2]) as gathered by the
// pass that wrote y; null: one pass gathers them here. Then one pass
// applies them, in kVL-wide vectors.
void Generator::Impl::adain(const Layer& L, const Act& y, const double* stats) const {
  const float slope = cfg.leaky_slope, eps = cfg.norm_eps;
  const int T = y.T, tv = T / kVL * kVL;
  const double n = static_cast<double>(y.H) * T;
  par(L.cout, static_cast<double>(L.cout) * n * (stats ? 1 : 2), [&](int c_begin, int c_end) {
  for (int c = c_begin; c < c_end; ++c) {
    double mv[2];
    if (stats) {
      mv[0] = stats[2 * c];
      mv[1] = stats[2 * c + 1];
    } else {
      ChannelSums cs(y.row(c, 0)[0]);
      for (int h = 0; h < y.H; ++h) cs.add(y.row(c, h), T);
      cs.finish(n, mv);
    }
    if (L.track_frames) {  // a scale and shift per frame
      float* g = track_scratch.data() + static_cast<size_t>(2) * (max_frames + kVL) * ThreadPool::current();
      float* b = g + max_frames + kVL;
      const float inv = 1 / std::sqrt(static_cast<float>(mv[1]) + eps), mean = static_cast<float>(mv[0]);
      const float *gs = &L.gb_track[static_cast<size_t>(c) * T], *bs = &L.gb_track[static_cast<size_t>(L.cout + c) * T];
      for (int t = 0; t < T; ++t) {  // adain_affine per frame
        g[t] = gs[t] * inv;
        b[t] = bs[t] - mean * g[t];
      }
      for (int h = 0; h < y.H; ++h) {
        float* v = y.row(c, h);
        for (int t = 0; t < tv; t += kVL) {
          vf d = vec_load(v + t) * vec_load(g + t) + vec_load(b + t);
          const vf e = d * slope;
          vec_store(v + t, d > e ? d : e);
        }
        for (int t = tv; t < T; ++t) v[t] = leaky(v[t] * g[t] + b[t], slope);
      }
      continue;
    }
    float g, b;
    adain_affine(L, c, mv[0], mv[1], eps, &g, &b);
    for (int h = 0; h < y.H; ++h) {
      float* v = y.row(c, h);
      for (int t = 0; t < tv; t += kVL) {
        vf d = vec_load(v + t) * g + b;
        const vf e = d * slope;
        d = d > e ? d : e;  // LeakyReLU as max(x, slope x), 0 <= slope <= 1
        vec_store(v + t, d);
      }
      for (int t = tv; t < T; ++t) v[t] = leaky(v[t] * g + b, slope);
    }
  }
  fill_pads(y, c_begin, c_end);
  });
}

void Generator::Impl::run(int T) {
  const int n = cfg.levels();
  auto into = [](const Act& a) { return GemmOut{a.row(0, 0), (static_cast<size_t>(a.H) + 2) * a.R(), a.R()}; };
  const int cin = cfg.input_channels();
  Act x = act(input_buf, cin, 3, T);
  for (int ci = 0; ci < cin; ++ci)
    for (int h = 0; h < 3; ++h) std::memcpy(x.row(ci, h), &input[static_cast<size_t>(ci * 3 + h) * T], sizeof(float) * T);
  fill_pads(x);
  for (int i = 0; i <= n; ++i) {
    const Layer& L = enc[i];
    Act y = act(enc_buf[i], L.cout, 3, x.T / L.stride_t);
    y.zero_t = i == n;  // read by up{n} alone
    double* st = L.stride_t == 2 && backend == Backend::Portable ? stats.data() : nullptr;
    timed([&] { conv(L, x, into(y), st); return 0; });
    adain(L, y, st);
    x = y;
  }
  for (int i = n; i >= 1; --i) {
    const int c = cfg.widths[i - 1], H = cfg.joint_axis(i - 1), To = x.T * 2, hs = skip_rows(H);
    Act u = act(up_buf[i], c, H, To);
    timed([&] { conv_t(up[i], x, u, stats.data()); return 0; });
    adain(up[i], u, stats.data());
    // The skip half, from encoder level i-1 ([c][3][To], padded): in place
    // (skip_conv), or tiled to hs rows for the Winograd and eigen paths.
    Act e = act(enc_buf[i - 1], c, 3, To);
    const bool direct = skip_direct(skip[i]);
    const int ns = direct ? skip_kinds(H) : hs;
    Act s;
    if (!direct) {
      s = act(skip_buf[i], c, hs, To);
      for (int ch = 0; ch < c; ++ch) {
        std::fill(s.row(ch, -1) - s.p, s.row(ch, -1) - s.p + s.R(), 0.f);
        std::fill(s.row(ch, hs) - s.p, s.row(ch, hs) - s.p + s.R(), 0.f);
        for (int h = 0; h < hs; ++h) std::memcpy(s.row(ch, h) - s.p, e.row(ch, h % 3) - e.p, sizeof(float) * s.R());
      }
    }
    Act y = act(dec_buf[i], c, H, To);
    y.zero_t = true;  // read by up{i-1} (or `out`, which reads no padding)
    timed([&] {
      conv(dec[i], u, into(y));
      if (direct) skip_conv(skip[i], e, H, skip_sum.data());
      else conv(skip[i], s, GemmOut{skip_sum.data(), static_cast<size_t>(hs) * To, static_cast<size_t>(To)});
      // y += skip, gathering AdaIN's statistics of the sum.
      par(c, static_cast<double>(c) * H * To * 3, [&](int c_begin, int c_end) {
        for (int ch = c_begin; ch < c_end; ++ch) {
          const float* sk = &skip_sum[static_cast<size_t>(ch) * ns * To];
          ChannelSums cs(y.row(ch, 0)[0] + sk[0]);
          for (int h = 0; h < H; ++h) {
            float* dst = y.row(ch, h);
            const float* add = sk + static_cast<size_t>(direct ? skip_kind(h, H) : skip_row(h, H)) * To;
            cs.sum_into(dst, dst, add, To);
          }
          cs.finish(static_cast<double>(H) * To, stats.data() + 2 * ch);
        }
      });
      return 0;
    });
    adain(dec[i], y, stats.data());
    x = y;
  }
  timed([&] { conv(out, x, GemmOut{result.data(), static_cast<size_t>(T), 0}); return 0; });
}

#if MG_HAVE_XNNPACK
namespace {

// XNNPACK's kernel layout [out][kh][kw][in] from PyTorch's Conv2d
// [out][in][kh][kw] or, with in_first, ConvTranspose2d [in][out][kh][kw].
std::vector<float> to_ohwi(const std::vector<float>& w, int co, int ci, int kh, int kw, bool in_first) {
  std::vector<float> o(w.size());
  for (int a = 0; a < co; ++a)
    for (int b = 0; b < ci; ++b)
      for (int h = 0; h < kh; ++h)
        for (int x = 0; x < kw; ++x) {
          const size_t src = in_first ? ((static_cast<size_t>(b) * co + a) * kh + h) * kw + x : ((static_cast<size_t>(a) * ci + b) * kh + h) * kw + x;
          o[((static_cast<size_t>(a) * kh + h) * kw + x) * ci + b] = w[src];
        }
  return o;
}
Status xnn_check(xnn_status st, const char* what) {
  if (st != xnn_status_success) return errorf("XNNPACK %s failed (status %d)", what, static_cast<int>(st));
  return Status();
}
// Copies [H][T][C] into [H][T + 2p][C] with reflect padding in time.
void pad_time(const float* src, int H, int T, int C, int p, float* dst, int dst_c, int c_off) {
  const int Tp = T + 2 * p;
  for (int h = 0; h < H; ++h)
    for (int t = 0; t < Tp; ++t) {
      const int s = reflect(t - p, T);
      std::memcpy(dst + (static_cast<size_t>(h) * Tp + t) * dst_c + c_off, src + (static_cast<size_t>(h) * T + s) * C, sizeof(float) * C);
    }
}

}  // namespace

Status Generator::Impl::xnn_init(int threads) {
  MG_TRY(xnn_check(xnn_initialize(nullptr), "initialisation"));
  xnn.reset(new Xnn);
  Xnn& X = *xnn;
  X.pool = pthreadpool_create(static_cast<size_t>(threads));
  const int n = cfg.levels(), K = cfg.kernel, p = K / 2, F = max_frames;
  const float lo = -INFINITY, hi = INFINITY;
  X.enc_op.assign(n + 1, nullptr);
  X.up_op.assign(n + 1, nullptr);
  X.dec_op.assign(n + 1, nullptr);
  X.skip_op.assign(n + 1, nullptr);
  X.skip_in.resize(n + 1);
  X.skip_out.resize(n + 1);
  X.enc_in.resize(n + 1);
  X.enc_out.resize(n + 1);
  X.up_out.resize(n + 1);
  X.dec_in.resize(n + 1);
  X.dec_out.resize(n + 1);
  for (int i = 0; i <= n; ++i) {
    const Layer& L = enc[i];
    std::vector<float> k = to_ohwi(L.w, L.cout, L.cin, 3, K, false);
    MG_TRY(xnn_check(xnn_create_convolution2d_nhwc_f32(1, 0, 1, 0, 3, K, 1, L.stride_t, 1, 1, 1, L.cin, L.cout, L.cin, L.cout, k.data(),
                                                       L.bias.data(), lo, hi, 0, &X.enc_op[i]),
                     "convolution setup"));
    const int Tin = i == 0 ? F : F >> (i - 1);
    X.enc_in[i].resize(static_cast<size_t>(3) * (Tin + 2 * p) * L.cin);
    X.enc_out[i].resize(static_cast<size_t>(3) * (F >> i) * L.cout);
  }
  for (int i = n; i >= 1; --i) {
    const Layer& U = up[i];
    const Layer& D = dec[i];
    const Layer& S = skip[i];
    std::vector<float> ku = to_ohwi(U.w, U.cout, U.cin, U.up, 4, true);
    MG_TRY(xnn_check(xnn_create_deconvolution2d_nhwc_f32(0, 1, 0, 1, U.up, 4, U.up, 2, 1, 1, 1, U.cin, U.cout, U.cin, U.cout, ku.data(),
                                                         U.bias.data(), lo, hi, 0, &X.up_op[i]),
                     "deconvolution setup"));
    std::vector<float> kd = to_ohwi(D.w, D.cout, D.cin, 3, K, false), ks = to_ohwi(S.w, S.cout, S.cin, 3, K, false);
    MG_TRY(xnn_check(xnn_create_convolution2d_nhwc_f32(1, 0, 1, 0, 3, K, 1, 1, 1, 1, 1, D.cin, D.cout, D.cin, D.cout, kd.data(),
                                                       D.bias.data(), lo, hi, 0, &X.dec_op[i]),
                     "convolution setup"));
    const std::vector<float> zero(S.cout, 0.f);
    MG_TRY(xnn_check(xnn_create_convolution2d_nhwc_f32(1, 0, 1, 0, 3, K, 1, 1, 1, 1, 1, S.cin, S.cout, S.cin, S.cout, ks.data(),
                                                       zero.data(), lo, hi, 0, &X.skip_op[i]),
                     "convolution setup"));
    const int T = F >> (i - 1), H = cfg.joint_axis(i - 1);
    X.up_out[i].resize(static_cast<size_t>(H) * T * U.cout);
    X.dec_in[i].resize(static_cast<size_t>(H) * (T + 2 * p) * D.cin);
    X.dec_out[i].resize(static_cast<size_t>(H) * T * D.cout);
    X.skip_in[i].resize(static_cast<size_t>(S.h_in) * (T + 2 * p) * S.cin);
    X.skip_out[i].resize(static_cast<size_t>(S.h_out) * T * S.cout);
  }
  std::vector<float> ko = to_ohwi(out.w, out.cout, out.cin, out.kh, 1, false);
  MG_TRY(xnn_check(xnn_create_convolution2d_nhwc_f32(0, 0, 0, 0, out.kh, 1, 1, 1, 1, 1, 1, out.cin, out.cout, out.cin, out.cout, ko.data(),
                                                     out.bias.data(), lo, hi, 0, &X.out_op),
                   "convolution setup"));
  X.out_nhwc.resize(static_cast<size_t>(F) * out.cout);
  return Status();
}

void Generator::Impl::adain_nhwc(const Layer& L, float* y, int pixels) {
  // One pass of sums shifted by the first pixel (as in adain()), one apply;
  // the inner loops run over contiguous channels and vectorise.
  const int C = L.cout;
  const float slope = cfg.leaky_slope, eps = cfg.norm_eps;
  float* __restrict sum = scratch.data();  // 4C floats of planned scratch, apart from y
  float* __restrict sq = sum + C;
  float* __restrict x0 = sq + C;
  std::memcpy(x0, y, sizeof(float) * C);
  std::fill(sum, sum + 2 * C, 0.f);
  for (int i = 0; i < pixels; ++i) {
    const float* __restrict v = y + static_cast<size_t>(i) * C;
    for (int c = 0; c < C; ++c) {
      const float d = v[c] - x0[c];
      sum[c] += d;
      sq[c] += d * d;
    }
  }
  // One scale and shift per channel, or (a w per frame) per frame and
  // channel, [T][C]: pixel i is frame i % T of its row.
  const int T = L.track_frames ? L.track_frames : 1;
  float* __restrict scale = L.track_frames ? track_scratch.data() : sum;
  float* __restrict shift = scale + static_cast<size_t>(T) * C;
  for (int c = 0; c < C; ++c) {
    const double m1 = static_cast<double>(sum[c]) / pixels, mean = x0[c] + m1, var = std::max(0.0, static_cast<double>(sq[c]) / pixels - m1 * m1);
    if (!L.track_frames) {
      adain_affine(L, c, mean, var, eps, &scale[c], &shift[c]);
      continue;
    }
    const float inv = 1 / std::sqrt(static_cast<float>(var) + eps);
    for (int t = 0; t < T; ++t) {  // adain_affine per frame
      scale[static_cast<size_t>(t) * C + c] = L.gb_track[static_cast<size_t>(c) * T + t] * inv;
      shift[static_cast<size_t>(t) * C + c] = L.gb_track[static_cast<size_t>(L.cout + c) * T + t] - static_cast<float>(mean) * scale[static_cast<size_t>(t) * C + c];
    }
  }
  for (int i = 0; i < pixels; ++i) {
    float* __restrict v = y + static_cast<size_t>(i) * C;
    const size_t o = static_cast<size_t>(i % T) * C;
    for (int c = 0; c < C; ++c) {
      const float t = v[c] * scale[o + c] + shift[o + c];
      v[c] = t > t * slope ? t : t * slope;  // LeakyReLU, 0 <= slope <= 1
    }
  }
}

Status Generator::Impl::xnn_run(int T) {
  Xnn& X = *xnn;
  const int n = cfg.levels(), p = cfg.kernel / 2;
  if (X.setup_T != T) {
    for (int i = 0; i <= n; ++i) {
      const int Tin = i == 0 ? T : T >> (i - 1);
      MG_TRY(xnn_check(xnn_setup_convolution2d_nhwc_f32(X.enc_op[i], 1, 3, Tin + 2 * p, X.enc_in[i].data(), X.enc_out[i].data(), X.pool), "setup"));
    }
    for (int i = n; i >= 1; --i) {
      const int Tin = T >> i, Hin = cfg.joint_axis(i), H = cfg.joint_axis(i - 1);
      const float* src = i == n ? X.enc_out[n].data() : X.dec_out[i + 1].data();
      MG_TRY(xnn_check(xnn_setup_deconvolution2d_nhwc_f32(X.up_op[i], 1, Hin, Tin, 0, 0, src, X.up_out[i].data(), X.pool), "setup"));
      MG_TRY(xnn_check(xnn_setup_convolution2d_nhwc_f32(X.dec_op[i], 1, H, (T >> (i - 1)) + 2 * p, X.dec_in[i].data(), X.dec_out[i].data(), X.pool), "setup"));
      MG_TRY(xnn_check(xnn_setup_convolution2d_nhwc_f32(X.skip_op[i], 1, skip_rows(H), (T >> (i - 1)) + 2 * p, X.skip_in[i].data(),
                                                        X.skip_out[i].data(), X.pool),
                       "setup"));
    }
    MG_TRY(xnn_check(xnn_setup_convolution2d_nhwc_f32(X.out_op, 1, cfg.joint_axis(0), T, X.dec_out[1].data(), X.out_nhwc.data(), X.pool), "setup"));
    X.setup_T = T;
  }
  // enc0 input: features [Cin][3][T] -> NHWC [3][T][Cin], reflect-padded in time.
  const int cin = cfg.input_channels();
  for (int ci = 0; ci < cin; ++ci) pad_time(input.data() + static_cast<size_t>(ci) * 3 * T, 3, T, 1, p, X.enc_in[0].data(), cin, ci);
  for (int i = 0; i <= n; ++i) {
    const int To = T >> i;
    if (i > 0) pad_time(X.enc_out[i - 1].data(), 3, T >> (i - 1), enc[i - 1].cout, p, X.enc_in[i].data(), enc[i - 1].cout, 0);
    MG_TRY(timed([&] { return xnn_check(xnn_run_operator(X.enc_op[i], X.pool), "convolution"); }));
    adain_nhwc(enc[i], X.enc_out[i].data(), 3 * To);
  }
  for (int i = n; i >= 1; --i) {
    const int To = T >> (i - 1), H = cfg.joint_axis(i - 1), c = cfg.widths[i - 1];
    MG_TRY(timed([&] { return xnn_check(xnn_run_operator(X.up_op[i], X.pool), "deconvolution"); }));
    adain_nhwc(up[i], X.up_out[i].data(), H * To);
    pad_time(X.up_out[i].data(), H, To, c, p, X.dec_in[i].data(), c, 0);
    // Skip half: encoder level i-1 ([3][To][c]) tiled to skip_rows(H) rows.
    const int Tp = To + 2 * p, hs = skip_rows(H);
    for (int h = 0; h < hs; ++h)
      for (int t = 0; t < Tp; ++t)
        std::memcpy(X.skip_in[i].data() + (static_cast<size_t>(h) * Tp + t) * c,
                    X.enc_out[i - 1].data() + (static_cast<size_t>(h % 3) * To + reflect(t - p, To)) * c, sizeof(float) * c);
    MG_TRY(timed([&] {
      MG_TRY(xnn_check(xnn_run_operator(X.dec_op[i], X.pool), "convolution"));
      MG_TRY(xnn_check(xnn_run_operator(X.skip_op[i], X.pool), "convolution"));
      float* y = X.dec_out[i].data();
      for (int h = 0; h < H; ++h) {
        const float* add = X.skip_out[i].data() + static_cast<size_t>(skip_row(h, H)) * To * c;
        float* dst = y + static_cast<size_t>(h) * To * c;
        for (int k = 0; k < To * c; ++k) dst[k] += add[k];
      }
      return Status();
    }));
    adain_nhwc(dec[i], X.dec_out[i].data(), H * To);
  }
  MG_TRY(timed([&] { return xnn_check(xnn_run_operator(X.out_op, X.pool), "convolution"); }));
  const int C = out.cout;
  for (int t = 0; t < T; ++t)
    for (int c = 0; c < C; ++c) result[static_cast<size_t>(c) * T + t] = X.out_nhwc[static_cast<size_t>(t) * C + c];
  return Status();
}
#endif

Generator::Generator() : impl_(new Impl) {}
Generator::~Generator() = default;

Status Generator::init(const Model& model, int max_frames, Backend backend, int threads, int winograd_m) {
  if (threads < 0 || threads > 256) return errorf("%d threads: use 0 (one per core) to 256", threads);
  // Auto: portable, a rule from measurements on this 2-core machine. mg
  // bench (2026-12-15): one thread, portable is faster on every model (tiny
  // 0.14 ms against XNNPACK's 0.56; default 1.05 to 1.07 against 1.15 to
  // 1.16; paper config 0.61 of XNNPACK's time); two threads, the default
  // model is a tie here (0.76 against 0.76 to 0.79 ms) while an outside run
  // found XNNPACK 6 to 20 % faster in 14 of 14 pairs, and the paper config
  // is portable's (0.71 of XNNPACK's time). A calibration at init does not
  // fit the 5 ms it may cost (2026-12-16, default model, 3 runs each):
  // planning XNNPACK alone takes 3.2 to 7.7 ms (portable 0.9 to 4.1), and
  // short calibration passes mispredict: at 32 frames XNNPACK was faster on
  // 2 threads (0.28 against 0.40 ms a pass) and at 184 frames slower (1.19
  // to 1.31 against 1.10 to 1.26). 2026-12-22, with Winograd from 32
  // channels, default model on 2 threads: portable 0.54 ms against 0.61 to
  // 0.62 (both vCPUs free), 0.95 against 0.90 (the second one busy).
  if (backend == Backend::Auto) backend = Backend::Portable;
  if (!backend_available(backend)) return errorf("backend '%s' is not built into this binary", backend_name(backend));
  // A fresh plan each time; on failure the generator is left uninitialised
  // (forward() then says so) rather than half re-planned.
  std::unique_ptr<Impl> next(new Impl);
  next->backend = backend;
  next->threads = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  next->wino_m = winograd_m < 0 ? kWinogradM : winograd_m;
  next->wino_forced = winograd_m > 0;
  if (backend == Backend::Portable && next->threads > 1) next->pool.reset(new ThreadPool(next->threads));
  impl_.reset(new Impl);
  MG_TRY(next->build(model, max_frames));
#if MG_HAVE_XNNPACK
  if (backend == Backend::Xnnpack) MG_TRY(next->xnn_init(threads));
#endif
  impl_ = std::move(next);
  return Status();
}

void Generator::style_w(int style, const float* z, float* w) const {
  if (!impl_->model || style < 0 || style >= impl_->cfg.num_styles) return;  // not initialised or no such style: w untouched
  const ModelConfig& c = impl_->cfg;
  const Model& m = *impl_->model;
  const std::vector<float>& emb = m.tensor("mapping.embed.weight");
  std::vector<float> x(static_cast<size_t>(c.embed_dim + c.z_dim)), y;
  std::memcpy(x.data(), &emb[static_cast<size_t>(style) * c.embed_dim], sizeof(float) * c.embed_dim);
  std::memcpy(x.data() + c.embed_dim, z, sizeof(float) * c.z_dim);
  for (int i = 0; i < c.mlp_layers; ++i) {
    const std::vector<float>& W = m.tensor("mapping.fc" + std::to_string(i) + ".weight");
    const std::vector<float>& b = m.tensor("mapping.fc" + std::to_string(i) + ".bias");
    const int in = static_cast<int>(x.size());
    y.assign(c.style_dim, 0.f);
    for (int o = 0; o < c.style_dim; ++o) {
      float s = b[o];
      for (int k = 0; k < in; ++k) s += W[static_cast<size_t>(o) * in + k] * x[k];
      y[o] = (i + 1 < c.mlp_layers && s < 0) ? s * c.leaky_slope : s;
    }
    x.swap(y);
  }
  std::memcpy(w, x.data(), sizeof(float) * c.style_dim);
}

// Whether layers[i] is the first layer given its style's `field` (w or a
// track): per-style work (checks, a track's pyramid) is done once.
static bool first_use(const LayerStyle* layers, int i, const float* LayerStyle::*field) {
  for (int j = 0; j < i; ++j)
    if (layers[j].*field == layers[i].*field) return false;
  return true;
}

// Each AdaIN layer's gamma and beta: affine(w) of its style, or with a w
// per frame affine(w averaged over the frames of each of the layer's time
// steps); the average pyramid is built once per distinct track.
void Generator::Impl::set_style(const LayerStyle* layers, int T) {
  const int W = cfg.style_dim, n = cfg.levels();
  each_adain_layer([&](Layer& L, int i) {
    const float* w = layers[i].w;
    L.track_frames = 0;
    for (int r = 0; r < 2 * L.cout; ++r) {
      float s = L.aff_b[r];
      for (int k = 0; k < W; ++k) s += L.aff_w[static_cast<size_t>(r) * W + k] * w[k];
      L.gamma_beta[r] = s;
    }
  });
  for (int first = 0; first < adain_count(); ++first) {
    const float* track = layers[first].w_frames;
    if (!track || !first_use(layers, first, &LayerStyle::w_frames)) continue;
    // level l (step t: frames [t 2^l, (t + 1) 2^l)), back to back, [W][T >> l] each; each level averages pairs of the one above
    for (int k = 0; k < W; ++k)
      for (int t = 0; t < T; ++t) w_level[static_cast<size_t>(k) * T + t] = track[static_cast<size_t>(t) * W + k];
    for (int l = 1; l <= n; ++l) {
      const int Tl = T >> l;
      const float* up = w_level.data() + static_cast<size_t>(W) * (2 * T - 4 * Tl);
      float* wl = w_level.data() + static_cast<size_t>(W) * (2 * T - 2 * Tl);
      for (int k = 0; k < W; ++k)
        for (int t = 0; t < Tl; ++t) wl[static_cast<size_t>(k) * Tl + t] = 0.5f * (up[static_cast<size_t>(k) * 2 * Tl + 2 * t] + up[static_cast<size_t>(k) * 2 * Tl + 2 * t + 1]);
    }
    each_adain_layer([&](Layer& L, int i) {
      if (layers[i].w_frames != track) return;
      const int Tl = T >> L.level;
      const float* wl = w_level.data() + static_cast<size_t>(W) * (2 * T - 2 * Tl);
      L.track_frames = Tl;
      for (int k = 0; k < W; ++k) off[k] = k * Tl;
      gemm_conv(L.aff_a, off.data(), wl, 0, 1, Tl, L.aff_b.data(), GemmOut{L.gb_track.data(), static_cast<size_t>(Tl), 0});
    });
  }
}

Status Generator::forward(const float* features, int T, const float* w, const float* w_frames) {
  if (!impl_->model) return Status::error("the generator is not initialised");
  std::vector<LayerStyle>& layers = impl_->one_style;  // planned in init(): forward allocates nothing
  std::fill(layers.begin(), layers.end(), LayerStyle{w, w_frames});
  return forward(features, T, layers.data());
}

Status Generator::forward(const float* features, int T, const LayerStyle* layers) {
  Impl& I = *impl_;
  if (!I.model) return Status::error("the generator is not initialised");
  if (T < 2 * I.cfg.time_multiple() || T > I.max_frames || T % I.cfg.time_multiple() != 0)
    return errorf("%d frames: the generator takes a multiple of %d frames between %d and %d", T, I.cfg.time_multiple(),
                  2 * I.cfg.time_multiple(), I.max_frames);
  const int rows = I.cfg.input_rows();
  for (int i = 0; i < rows * T; ++i)
    if (!std::isfinite(features[i])) return Status::error("the path features hold a non-finite value");
  const int W = I.cfg.style_dim;
  for (int l = 0; l < I.adain_count(); ++l) {
    if (!layers[l].w) return errorf("AdaIN layer %d has no style vector", l);
    if (first_use(layers, l, &LayerStyle::w))
      for (int k = 0; k < W; ++k)
        if (!std::isfinite(layers[l].w[k])) return Status::error("the style vector holds a non-finite value");
    if (layers[l].w_frames && first_use(layers, l, &LayerStyle::w_frames))
      for (size_t k = 0; k < static_cast<size_t>(W) * T; ++k)
        if (!std::isfinite(layers[l].w_frames[k])) return Status::error("the style track holds a non-finite value");
  }
  I.set_style(layers, T);
  std::memcpy(I.input.data(), features, sizeof(float) * rows * T);
#if MG_HAVE_XNNPACK
  if (I.backend == Backend::Xnnpack) return I.xnn_run(T);
#endif
  I.run(T);
  return Status();
}

const float* Generator::output() const { return impl_->result.data(); }
int Generator::adain_layers() const { return impl_->model ? impl_->adain_count() : 0; }
std::string Generator::adain_layer_name(int i) const {
  return impl_->model && i >= 0 && i < impl_->adain_count() ? impl_->adain_order[i]->name : "";
}
int Generator::adain_layer_level(int i) const {
  return impl_->model && i >= 0 && i < impl_->adain_count() ? impl_->adain_order[i]->level : -1;
}
void Generator::profile(bool on) {
  impl_->profiling = on;
  impl_->conv_s = 0;
}
double Generator::conv_seconds() const { return impl_->conv_s; }
int64_t Generator::macs_executed(int T) const {
  const Impl& I = *impl_;
  if (!I.model) return 0;
  // The direct count (model_macs_executed), less what the Winograd layers save.
  int64_t s = model_macs_executed(I.cfg, T);
  for (int i = 1; i <= I.cfg.levels(); ++i) {
    const Layer& U = I.up[i];
    if (!U.wa.empty()) {  // a ConvT in Winograd form: 2 phases x alpha products per tile, not 4 taps per frame
      const int Tin = T >> i;
      const int64_t per = static_cast<int64_t>(U.h_in) * U.cin * U.cout * U.kh;
      s += per * (2 * static_cast<int64_t>(U.wg->alpha) * ((Tin + U.wg->m - 1) / U.wg->m) - 4 * static_cast<int64_t>(Tin));
    }
    for (const Layer* L : {&I.dec[i], &I.skip[i]}) {
      if (L == &I.skip[i] && I.skip_direct(*L)) {  // kind rows, less the top and bottom rows' zero kernel row
        const int64_t H = I.cfg.joint_axis(i - 1), per_row = static_cast<int64_t>(L->cout) * L->cin * L->kw * (T >> (i - 1));
        s -= per_row * (3 * model_skip_rows(static_cast<int>(H)) - (3 * skip_kinds(static_cast<int>(H)) - 2));
        continue;
      }
      if (L->wa.empty()) continue;
      const int To = T >> (i - 1);
      const int64_t per_out = static_cast<int64_t>(L->cout) * L->cin * L->kh * L->h_out;
      s += per_out * (static_cast<int64_t>(L->wg->alpha) * ((To + L->wg->m - 1) / L->wg->m) - static_cast<int64_t>(L->kw) * To);
    }
  }
  return s;
}

int Generator::winograd_m() const {
  const Impl& I = *impl_;
  for (int i = 1; i <= I.cfg.levels(); ++i)
    for (const Layer* L : {&I.dec[i], &I.skip[i]})
      if (!L->wa.empty()) return L->wg->m;
  return 0;
}

int Generator::max_frames() const { return impl_->max_frames; }
Backend Generator::backend() const { return impl_->backend; }
const Model* Generator::model() const { return impl_->model; }

}  // namespace mg
