// model.h: MotionGAN's generator and discriminator in LibTorch.
//
//   mg::GenNet g(cfg);                       // cfg: mg::ModelConfig (shared/model_config.h)
//   torch::Tensor w = g->mapping(style, z);     // [B] int64, [B, z_dim] -> [B, style_dim]
//   torch::Tensor y = g->forward(feat, w);      // [B, 3 Cin, T] path (+ phase) features -> [B, 3J, T] normalised poses
//   mg::Discriminator d(dcfg, in_channels, num_styles);
//   auto [real_logit, style_logits] = d->forward(x);   // x: [B, 3J + 3, T]
//
// Parameter names are the contract with the inference core: they must equal
// mg::model_tensor_specs(cfg), in order (tests/test_trainer.cpp checks it).
#pragma once

#include <torch/torch.h>

#include <utility>
#include <vector>

#include "model_config.h"

namespace mg {

// Conv (or transposed conv) followed by AdaIN and LeakyReLU.
struct ConvAdaINImpl : torch::nn::Module {
  ConvAdaINImpl(int in, int out, int kh, int kw, int stride_t, bool transposed, int up, int style_dim, float slope, float eps);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& w);
  torch::nn::Conv2d conv{nullptr};
  torch::nn::ConvTranspose2d tconv{nullptr};
  torch::nn::Linear affine{nullptr};
  int pad_t;
  float slope, eps;
};
TORCH_MODULE(ConvAdaIN);

struct MappingImpl : torch::nn::Module {
  explicit MappingImpl(const ModelConfig& c);
  torch::Tensor forward(const torch::Tensor& style, const torch::Tensor& z);
  torch::nn::Embedding embed{nullptr};
  std::vector<torch::nn::Linear> fc;
  float slope;
};
TORCH_MODULE(Mapping);

struct GenNetImpl : torch::nn::Module {
  explicit GenNetImpl(const ModelConfig& c);
  // feat: [B, 3 Cin, T]: path rows, then phase rows when cfg.phase (T a multiple of cfg.time_multiple()); w: [B, style_dim].
  torch::Tensor forward(const torch::Tensor& feat, const torch::Tensor& w);
  ModelConfig cfg;
  Mapping mapping{nullptr};
  std::vector<ConvAdaIN> enc, up, dec;  // up[i], dec[i] for level i = 1..n (index 0 unused)
  torch::nn::Conv2d out{nullptr};
};
TORCH_MODULE(GenNet);

// Spectrally normalised weight: one power-iteration step per training forward
// (Miyato et al. 2018); u and v are buffers, so they are checkpointed.
struct SpectralNorm {
  torch::Tensor u, v;
  void init(torch::nn::Module& m, const torch::Tensor& weight, const std::string& prefix);
  torch::Tensor normalized(const torch::Tensor& weight, bool training);
  torch::Tensor sigma(const torch::Tensor& weight) const;
};

struct DiscriminatorConfig {
  std::vector<int> widths = {64, 96, 128, 128};
  int kernel = 5;
  float slope = 0.2f;
};

struct DiscriminatorImpl : torch::nn::Module {
  DiscriminatorImpl(const DiscriminatorConfig& c, int in_channels, int num_styles);
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x);
  std::vector<torch::Tensor> conv_w, conv_b;
  std::vector<SpectralNorm> conv_sn;
  torch::Tensor head_w, head_b, cls_w, cls_b;
  SpectralNorm head_sn, cls_sn;
  DiscriminatorConfig cfg;
};
TORCH_MODULE(Discriminator);

}  // namespace mg
