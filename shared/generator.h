// generator.h: MotionGAN's generator network, run on the CPU by the core.
//
//   mg::Generator g;
//   mg::Status st = g.init(model, /*max_frames=*/1024);          // plans every buffer
//   g.style_w(style_index, z, w);                               // w = mapping(style, z)
//   st = g.forward(features_ct, T, w);                          // features [input_rows][T], T % time_multiple == 0
//   const float* y = g.output();                                // [3J][T], normalised as trained
//
// The graph is the one of shared/model_config.h. Backends: `portable` (the
// vector-extension implicit GEMM of gemm.h, stride-1 convs in Winograd form,
// a thread pool natively; the wasm backend) and `xnnpack` (Debian's
// libxnnpack, native builds only); `eigen` runs im2col through Eigen's GEMM,
// as a baseline for benchmarks. Every buffer is planned in init() for the
// largest T; forward() allocates nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "model_file.h"
#include "status.h"

namespace mg {

#ifndef MG_WINOGRAD_M
#define MG_WINOGRAD_M 4
#endif
constexpr int kWinogradM = MG_WINOGRAD_M;  // outputs per Winograd tile (0: direct convs)

// Auto: portable (measured fastest on one thread for every model, a tie or
// close on two, and 2-4x quicker to plan than XNNPACK; see init()).
enum class Backend { Auto, Portable, Xnnpack, Eigen };  // Eigen: a baseline for benchmarks
const char* backend_name(Backend b);
bool backend_available(Backend b);
Status backend_parse(const std::string& name, Backend* out);

// The style of one AdaIN layer: w, and optionally a w per frame that
// replaces it (as forward's w_frames).
struct LayerStyle {
  const float* w = nullptr;
  const float* w_frames = nullptr;
};

class Generator {
 public:
  Generator();
  ~Generator();
  Generator(const Generator&) = delete;
  Generator& operator=(const Generator&) = delete;

  // threads: worker threads (0: one per core) of the xnnpack backend, and
  // the portable backend's pool (its GEMMs, transforms and AdaIN where big
  // enough to repay a dispatch); the eigen baseline runs on the calling thread.
  // winograd_m: the portable backend runs its stride-1 convs with 1-D
  // Winograd F(m, kernel) in time (winograd.h). -1: kWinogradM, on the
  // layers with enough input channels to repay the transforms (64 natively,
  // 16 in WebAssembly; F(6, kernel) instead where winograd_m() says); m > 0:
  // F(m, kernel) on every one with 4 or more (for tests); 0: direct convs.
  Status init(const Model& model, int max_frames, Backend backend = Backend::Auto, int threads = 0, int winograd_m = -1);
  // The style MLP: w[style_dim] = mapping(style, z[z_dim]); w is left as it
  // is when the generator is not initialised or style is out of range.
  void style_w(int style, const float* z, float* w) const;
  // w_frames: null, or a w per frame ([frames][style_dim]: a take that
  // drifts, a style that changes along the walk), used in place of w by every
  // AdaIN layer, averaged over the frames of each of its time steps.
  Status forward(const float* features_ct, int frames, const float* w, const float* w_frames = nullptr);
  // Layer mixing: a style per AdaIN layer, layers[i] for i < adain_layers().
  Status forward(const float* features_ct, int frames, const LayerStyle* layers);
  // The AdaIN layers in forward's order: enc0 .. enc{n}, then up{i}, dec{i}
  // for i = 1 .. n; the level each runs at (frames / 2^level time steps).
  int adain_layers() const;
  std::string adain_layer_name(int i) const;
  int adain_layer_level(int i) const;
  const float* output() const;

  // Profiling for benchmarks: seconds spent inside the conv layers
  // (im2col + GEMM + col2im, or the XNNPACK operators) since the last reset.
  void profile(bool on);
  double conv_seconds() const;

  // Multiply-adds one forward() of this many frames executes in its conv
  // layers on this backend (Winograd layers count their GEMMs' products,
  // not the transforms), for GFLOP/s figures.
  int64_t macs_executed(int frames) const;
  // The Winograd tile m the portable backend runs its layers in Winograd
  // form with (kWinogradM cut to fit the kernel; by default with AVX-512,
  // 6 for passes planned at other than a power of two frames; 0: no layer
  // is, as on models too thin to repay it).
  int winograd_m() const;

  int max_frames() const;
  Backend backend() const;
  const Model* model() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mg
