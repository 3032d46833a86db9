#include "generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "gemm.h"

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
  PackedA a;                 // Conv: [cout][cin*kh*kw]; ConvT: [cout*kh*kw][cin]; Out: [cout][cin*kh]
  std::vector<float> a_plain;  // the same A row-major, for the eigen baseline
  std::vector<float> bias;   // [cout]
  std::vector<float> aff_w, aff_b;  // AdaIN affine [2*cout][W], [2*cout]; empty for Out
  std::vector<float> gamma_beta;    // [2*cout] for the current w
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

}  // namespace

struct Generator::Impl {
  const Model* model = nullptr;
  ModelConfig cfg;
  Backend backend = Backend::Portable;
  int max_frames = 0;
  std::vector<Layer> enc, up, dec;  // up/dec indexed by level 1..n (0 unused)
  Layer out;
  // Planned buffers.
  std::vector<std::vector<float>> enc_out;  // e_i [c_i][3][T_i]
  std::vector<std::vector<float>> cat_buf;  // per level i: [2 c_{i-1}][H_{i-1}][T_{i-1}]
  std::vector<std::vector<float>> dec_out;  // per level i: [c_{i-1}][H_{i-1}][T_{i-1}]
  std::vector<float> input, result, panels, scratch, im2col;
  std::vector<int> tindex;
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
    std::vector<xnn_operator_t> enc_op, up_op, dec_op;
    xnn_operator_t out_op = nullptr;
    std::vector<std::vector<float>> enc_in, enc_out, up_out, dec_in, dec_out;  // padded inputs / outputs
    std::vector<float> out_nhwc;
    int setup_T = -1;
    ~Xnn() {
      for (auto* v : {&enc_op, &up_op, &dec_op})
        for (xnn_operator_t op : *v)
          if (op) xnn_delete_operator(op);
      if (out_op) xnn_delete_operator(out_op);
      if (pool) pthreadpool_destroy(pool);
    }
  };
  std::unique_ptr<Xnn> xnn;
  Status xnn_init();
  Status xnn_run(int T);
  void adain_nhwc(const Layer& L, float* y, int pixels);
#endif

  Status build(const Model& m, int frames);
  void conv(Layer& L, const float* x, int T_in, float* y);
  void conv_t(Layer& L, const float* x, int T_in, float* y);
  void adain(const Layer& L, float* y, int n) const;
  void run(int T);
};

namespace {

Layer make_layer(const Model& m, const std::string& prefix, Kind kind, int cin, int cout, int kh, int kw, int stride_t, int up, int h_in,
                 int h_out) {
  Layer L{kind, cin, cout, kh, kw, stride_t, up, h_in, h_out, {}, {}, {}, {}, {}, {}};
  const std::vector<float>& w = m.tensor(kind == Kind::Out ? prefix + ".weight" : prefix + ".conv.weight");
  L.bias = m.tensor(kind == Kind::Out ? prefix + ".bias" : prefix + ".conv.bias");
  if (kind == Kind::ConvT) {
    // PyTorch [cin][cout][kh][kw] -> A[(cout, kh, kw)][cin].
    const int rows = cout * kh * kw;
    std::vector<float> a(static_cast<size_t>(rows) * cin);
    for (int ci = 0; ci < cin; ++ci)
      for (int r = 0; r < rows; ++r) a[static_cast<size_t>(r) * cin + ci] = w[static_cast<size_t>(ci) * rows + r];
    gemm_pack_a(rows, cin, a.data(), &L.a);
    L.a_plain = std::move(a);
  } else {
    gemm_pack_a(cout, cin * kh * kw, w.data(), &L.a);  // [cout][cin][kh][kw] is already row-major M x K
    L.a_plain = w;
  }
  if (kind != Kind::Out) {
    L.aff_w = m.tensor(prefix + ".affine.weight");
    L.aff_b = m.tensor(prefix + ".affine.bias");
    L.gamma_beta.resize(2 * static_cast<size_t>(cout));
  }
  return L;
}

}  // namespace

Status Generator::Impl::build(const Model& m, int frames) {
  model = &m;
  cfg = m.config;
  const int n = cfg.levels(), K = cfg.kernel;
  if (frames < cfg.time_multiple() * 2 || frames % cfg.time_multiple() != 0)
    return errorf("max_frames %d must be a multiple of %d and at least %d", frames, cfg.time_multiple(), 2 * cfg.time_multiple());
  if (frames > (1 << 16)) return errorf("max_frames %d is above the limit of 65536", frames);
  max_frames = frames;
  enc.clear();
  up.assign(n + 1, Layer{});
  dec.assign(n + 1, Layer{});
  for (int i = 0; i <= n; ++i)
    enc.push_back(make_layer(m, "enc" + std::to_string(i), Kind::Conv, i == 0 ? 1 : cfg.widths[i - 1], cfg.widths[i], 3, K, i == 0 ? 1 : 2, 1, 3, 3));
  for (int i = n; i >= 1; --i) {
    const int hin = cfg.joint_axis(i), hout = cfg.joint_axis(i - 1), c = cfg.widths[i - 1];
    up[i] = make_layer(m, "up" + std::to_string(i), Kind::ConvT, cfg.widths[i], c, cfg.joint_up[i - 1], 4, 2, cfg.joint_up[i - 1], hin, hout);
    dec[i] = make_layer(m, "dec" + std::to_string(i), Kind::Conv, 2 * c, c, 3, K, 1, 1, hout, hout);
  }
  out = make_layer(m, "out", Kind::Out, cfg.widths[0], cfg.out_channels(), cfg.joint_axis(0), 1, 1, 1, cfg.joint_axis(0), 1);

  // Buffers for the largest T.
  enc_out.assign(n + 1, {});
  cat_buf.assign(n + 1, {});
  dec_out.assign(n + 1, {});
  size_t panel_max = 0, scratch_max = 0;
  auto need_panels = [&](int Kdim, int N) { panel_max = std::max(panel_max, gemm_b_size(Kdim, N)); };
  for (int i = 0; i <= n; ++i) {
    const int T = frames >> i;
    enc_out[i].resize(static_cast<size_t>(cfg.widths[i]) * 3 * T);
    need_panels(enc[i].cin * 3 * K, 3 * T);
  }
  for (int i = n; i >= 1; --i) {
    const int T = frames >> (i - 1), H = cfg.joint_axis(i - 1), c = cfg.widths[i - 1];
    cat_buf[i].resize(static_cast<size_t>(2 * c) * H * T);
    dec_out[i].resize(static_cast<size_t>(c) * H * T);
    need_panels(cfg.widths[i], cfg.joint_axis(i) * (frames >> i));  // up: B = X [cin][Hin*Tin]
    scratch_max = std::max(scratch_max, static_cast<size_t>(c) * cfg.joint_up[i - 1] * 4 * cfg.joint_axis(i) * (frames >> i));
    need_panels(2 * c * 3 * K, H * T);
  }
  need_panels(cfg.widths[0] * cfg.joint_axis(0), frames);
  panels.resize(panel_max);
  im2col.resize(panel_max);
  int cmax = cfg.out_channels();
  for (int w : cfg.widths) cmax = std::max(cmax, 2 * w);
  scratch.resize(std::max(scratch_max, static_cast<size_t>(2 * cmax)));
  input.resize(static_cast<size_t>(3) * frames);
  result.resize(static_cast<size_t>(cfg.out_channels()) * frames);
  tindex.resize(static_cast<size_t>(K) * frames);
  return Status();
}

// Conv2d with zero padding on H (kh / 2) and reflect padding on T (kw / 2):
// im2col (row-major), packed into B panels, then one GEMM.
void Generator::Impl::conv(Layer& L, const float* x, int T_in, float* y) {
  const int H = L.h_in, Ho = L.h_out, kh = L.kh, kw = L.kw, ph = kh / 2, pt = kw / 2, st = L.stride_t;
  const int To = T_in / st, N = Ho * To, Kd = L.cin * kh * kw;
  for (int dw = 0; dw < kw; ++dw)
    for (int to = 0; to < To; ++to) tindex[static_cast<size_t>(dw) * To + to] = reflect(to * st + dw - pt, T_in);
  // Plain row-major im2col [Kd][N] (row copies, no per-element index math);
  // the portable path then packs it into kNR-column panels.
  float* col = backend == Backend::Eigen ? panels.data() : im2col.data();
  for (int ci = 0; ci < L.cin; ++ci)
    for (int dh = 0; dh < kh; ++dh)
      for (int dw = 0; dw < kw; ++dw, col += N) {
        const int* ti = &tindex[static_cast<size_t>(dw) * To];
        for (int ho = 0; ho < Ho; ++ho) {
          const int hi = ho + dh - ph;
          float* row = col + static_cast<size_t>(ho) * To;
          if (hi < 0 || hi >= H) {
            std::fill(row, row + To, 0.f);
          } else {
            const float* src = x + (static_cast<size_t>(ci) * H + hi) * T_in;
            if (st == 1 && To > 2 * pt) {  // contiguous interior; reflect only the ends
              const int off = dw - pt, lo = std::max(0, -off), hi_t = std::min(To, T_in - off);
              for (int to = 0; to < lo; ++to) row[to] = src[ti[to]];
              std::memcpy(row + lo, src + lo + off, sizeof(float) * (hi_t - lo));
              for (int to = hi_t; to < To; ++to) row[to] = src[ti[to]];
            } else {
              for (int to = 0; to < To; ++to) row[to] = src[ti[to]];
            }
          }
        }
      }
  if (backend == Backend::Eigen) {
    gemm_eigen(L.cout, N, Kd, L.a_plain.data(), panels.data(), L.bias.data(), y);
    return;
  }
  gemm_pack_b(Kd, N, im2col.data(), N, panels.data());
  gemm_run(L.a, N, panels.data(), L.bias.data(), y, N);
}

// ConvTranspose2d, kernel (u, 4), stride (u, 2), padding (0, 1): a GEMM to
// columns, then col2im.
void Generator::Impl::conv_t(Layer& L, const float* x, int T_in, float* y) {
  const int Hin = L.h_in, u = L.up, To = 2 * T_in, Ho = Hin * u, Nin = Hin * T_in;
  if (backend == Backend::Eigen) {
    gemm_eigen(L.cout * L.kh * L.kw, Nin, L.cin, L.a_plain.data(), x, nullptr, scratch.data());
  } else {
    gemm_pack_b(L.cin, Nin, x, Nin, panels.data());
    gemm_run(L.a, Nin, panels.data(), nullptr, scratch.data(), Nin);
  }
  for (int co = 0; co < L.cout; ++co) {
    float* yc = y + static_cast<size_t>(co) * Ho * To;
    std::fill(yc, yc + static_cast<size_t>(Ho) * To, L.bias[co]);
    for (int kh = 0; kh < u; ++kh)
      for (int kw = 0; kw < 4; ++kw) {
        const float* col = &scratch[((static_cast<size_t>(co) * u + kh) * 4 + kw) * Nin];
        for (int hi = 0; hi < Hin; ++hi) {
          float* row = yc + static_cast<size_t>(hi * u + kh) * To;
          const float* src = col + static_cast<size_t>(hi) * T_in;
          for (int ti = 0; ti < T_in; ++ti) {
            const int to = 2 * ti + kw - 1;
            if (to >= 0 && to < To) row[to] += src[ti];
          }
        }
      }
  }
}

// AdaIN then LeakyReLU, in place over n = H * T values per channel.
void Generator::Impl::adain(const Layer& L, float* y, int n) const {
  const float slope = cfg.leaky_slope, eps = cfg.norm_eps;
  for (int c = 0; c < L.cout; ++c) {
    float* v = y + static_cast<size_t>(c) * n;
    double s = 0;
    for (int i = 0; i < n; ++i) s += v[i];
    const float mean = static_cast<float>(s / n);
    double q = 0;
    for (int i = 0; i < n; ++i) q += static_cast<double>(v[i] - mean) * (v[i] - mean);
    float g, b;
    adain_affine(L, c, mean, q / n, eps, &g, &b);
    for (int i = 0; i < n; ++i) v[i] = leaky(v[i] * g + b, slope);
  }
}

void Generator::Impl::run(int T) {
  const int n = cfg.levels();
  const float* x = input.data();
  int Tcur = T;
  for (int i = 0; i <= n; ++i) {
    Layer& L = enc[i];
    const int To = Tcur / L.stride_t;
    timed([&] { conv(L, x, Tcur, enc_out[i].data()); return 0; });
    adain(L, enc_out[i].data(), 3 * To);
    x = enc_out[i].data();
    Tcur = To;
  }
  for (int i = n; i >= 1; --i) {
    const int c = cfg.widths[i - 1], H = cfg.joint_axis(i - 1), To = Tcur * 2;
    float* cat = cat_buf[i].data();
    timed([&] { conv_t(up[i], x, Tcur, cat); return 0; });
    adain(up[i], cat, H * To);
    // Skip: encoder features of level i-1 ([c][3][To]) tiled along H.
    const float* e = enc_out[i - 1].data();
    float* dst = cat + static_cast<size_t>(c) * H * To;
    for (int ch = 0; ch < c; ++ch)
      for (int h = 0; h < H; ++h)
        std::memcpy(dst + (static_cast<size_t>(ch) * H + h) * To, e + (static_cast<size_t>(ch) * 3 + h % 3) * To, sizeof(float) * To);
    timed([&] { conv(dec[i], cat, To, dec_out[i].data()); return 0; });
    adain(dec[i], dec_out[i].data(), H * To);
    x = dec_out[i].data();
    Tcur = To;
  }
  const int Kd = out.cin * out.kh;
  timed([&] {
    if (backend == Backend::Eigen) {
      gemm_eigen(out.cout, T, Kd, out.a_plain.data(), x, out.bias.data(), result.data());
    } else {
      gemm_pack_b(Kd, T, x, T, panels.data());
      gemm_run(out.a, T, panels.data(), out.bias.data(), result.data(), T);
    }
    return 0;
  });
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

Status Generator::Impl::xnn_init() {
  MG_TRY(xnn_check(xnn_initialize(nullptr), "initialisation"));
  xnn.reset(new Xnn);
  Xnn& X = *xnn;
  X.pool = pthreadpool_create(0);
  const int n = cfg.levels(), K = cfg.kernel, p = K / 2, F = max_frames;
  const float lo = -INFINITY, hi = INFINITY;
  const Model& m = *model;
  X.enc_op.assign(n + 1, nullptr);
  X.up_op.assign(n + 1, nullptr);
  X.dec_op.assign(n + 1, nullptr);
  X.enc_in.resize(n + 1);
  X.enc_out.resize(n + 1);
  X.up_out.resize(n + 1);
  X.dec_in.resize(n + 1);
  X.dec_out.resize(n + 1);
  for (int i = 0; i <= n; ++i) {
    const Layer& L = enc[i];
    std::vector<float> k = to_ohwi(m.tensor("enc" + std::to_string(i) + ".conv.weight"), L.cout, L.cin, 3, K, false);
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
    std::vector<float> ku = to_ohwi(m.tensor("up" + std::to_string(i) + ".conv.weight"), U.cout, U.cin, U.up, 4, true);
    MG_TRY(xnn_check(xnn_create_deconvolution2d_nhwc_f32(0, 1, 0, 1, U.up, 4, U.up, 2, 1, 1, 1, U.cin, U.cout, U.cin, U.cout, ku.data(),
                                                         U.bias.data(), lo, hi, 0, &X.up_op[i]),
                     "deconvolution setup"));
    std::vector<float> kd = to_ohwi(m.tensor("dec" + std::to_string(i) + ".conv.weight"), D.cout, D.cin, 3, K, false);
    MG_TRY(xnn_check(xnn_create_convolution2d_nhwc_f32(1, 0, 1, 0, 3, K, 1, 1, 1, 1, 1, D.cin, D.cout, D.cin, D.cout, kd.data(),
                                                       D.bias.data(), lo, hi, 0, &X.dec_op[i]),
                     "convolution setup"));
    const int T = F >> (i - 1), H = cfg.joint_axis(i - 1);
    X.up_out[i].resize(static_cast<size_t>(H) * T * U.cout);
    X.dec_in[i].resize(static_cast<size_t>(H) * (T + 2 * p) * D.cin);
    X.dec_out[i].resize(static_cast<size_t>(H) * T * D.cout);
  }
  std::vector<float> ko = to_ohwi(m.tensor("out.weight"), out.cout, out.cin, out.kh, 1, false);
  MG_TRY(xnn_check(xnn_create_convolution2d_nhwc_f32(0, 0, 0, 0, out.kh, 1, 1, 1, 1, 1, 1, out.cin, out.cout, out.cin, out.cout, ko.data(),
                                                     out.bias.data(), lo, hi, 0, &X.out_op),
                   "convolution setup"));
  X.out_nhwc.resize(static_cast<size_t>(F) * out.cout);
  return Status();
}

void Generator::Impl::adain_nhwc(const Layer& L, float* y, int pixels) {
  const int C = L.cout;
  const float slope = cfg.leaky_slope, eps = cfg.norm_eps;
  float* mean = scratch.data();  // 2C floats of planned scratch
  float* var = mean + C;
  std::fill(mean, mean + 2 * C, 0.f);
  for (int i = 0; i < pixels; ++i)
    for (int c = 0; c < C; ++c) mean[c] += y[static_cast<size_t>(i) * C + c];
  for (int c = 0; c < C; ++c) mean[c] /= pixels;
  for (int i = 0; i < pixels; ++i)
    for (int c = 0; c < C; ++c) {
      float d = y[static_cast<size_t>(i) * C + c] - mean[c];
      var[c] += d * d;
    }
  for (int c = 0; c < C; ++c) adain_affine(L, c, mean[c], var[c] / pixels, eps, &mean[c], &var[c]);  // -> scale, shift
  for (int i = 0; i < pixels; ++i)
    for (int c = 0; c < C; ++c) {
      float& v = y[static_cast<size_t>(i) * C + c];
      v = leaky(v * mean[c] + var[c], slope);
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
    }
    MG_TRY(xnn_check(xnn_setup_convolution2d_nhwc_f32(X.out_op, 1, cfg.joint_axis(0), T, X.dec_out[1].data(), X.out_nhwc.data(), X.pool), "setup"));
    X.setup_T = T;
  }
  // enc0 input: features [3][T] -> NHWC [3][T][1], reflect-padded in time.
  pad_time(input.data(), 3, T, 1, p, X.enc_in[0].data(), 1, 0);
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
    pad_time(X.up_out[i].data(), H, To, c, p, X.dec_in[i].data(), 2 * c, 0);
    // Skip: encoder level i-1 ([3][To][c]) tiled along H into channels c..2c.
    const int Tp = To + 2 * p;
    for (int h = 0; h < H; ++h)
      for (int t = 0; t < Tp; ++t)
        std::memcpy(X.dec_in[i].data() + (static_cast<size_t>(h) * Tp + t) * 2 * c + c,
                    X.enc_out[i - 1].data() + (static_cast<size_t>(h % 3) * To + reflect(t - p, To)) * c, sizeof(float) * c);
    MG_TRY(timed([&] { return xnn_check(xnn_run_operator(X.dec_op[i], X.pool), "convolution"); }));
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

Status Generator::init(const Model& model, int max_frames, Backend backend) {
  if (backend == Backend::Auto) backend = backend_available(Backend::Xnnpack) ? Backend::Xnnpack : Backend::Portable;
  if (!backend_available(backend)) return errorf("backend '%s' is not built into this binary", backend_name(backend));
  MG_TRY(impl_->build(model, max_frames));
  impl_->backend = backend;
#if MG_HAVE_XNNPACK
  impl_->xnn.reset();
  if (backend == Backend::Xnnpack) MG_TRY(impl_->xnn_init());
#endif
  return Status();
}

void Generator::style_w(int style, const float* z, float* w) const {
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

Status Generator::forward(const float* features, int T, const float* w) {
  Impl& I = *impl_;
  if (!I.model) return Status::error("the generator is not initialised");
  if (T < 2 * I.cfg.time_multiple() || T > I.max_frames || T % I.cfg.time_multiple() != 0)
    return errorf("%d frames: the generator takes a multiple of %d frames between %d and %d", T, I.cfg.time_multiple(),
                  2 * I.cfg.time_multiple(), I.max_frames);
  for (int i = 0; i < 3 * T; ++i)
    if (!std::isfinite(features[i])) return Status::error("the path features hold a non-finite value");
  const int W = I.cfg.style_dim;
  for (int k = 0; k < W; ++k)
    if (!std::isfinite(w[k])) return Status::error("the style vector holds a non-finite value");
  auto set_gb = [&](Layer& L) {
    for (int r = 0; r < 2 * L.cout; ++r) {
      float s = L.aff_b[r];
      for (int k = 0; k < W; ++k) s += L.aff_w[static_cast<size_t>(r) * W + k] * w[k];
      L.gamma_beta[r] = s;
    }
  };
  for (Layer& L : I.enc) set_gb(L);
  for (int i = 1; i <= I.cfg.levels(); ++i) {
    set_gb(I.up[i]);
    set_gb(I.dec[i]);
  }
  std::memcpy(I.input.data(), features, sizeof(float) * 3 * T);
#if MG_HAVE_XNNPACK
  if (I.backend == Backend::Xnnpack) return I.xnn_run(T);
#endif
  I.run(T);
  return Status();
}

const float* Generator::output() const { return impl_->result.data(); }
void Generator::profile(bool on) {
  impl_->profiling = on;
  impl_->conv_s = 0;
}
double Generator::conv_seconds() const { return impl_->conv_s; }
int Generator::max_frames() const { return impl_->max_frames; }
Backend Generator::backend() const { return impl_->backend; }
const Model* Generator::model() const { return impl_->model; }

}  // namespace mg
