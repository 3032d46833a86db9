#include "model.h"

namespace mg {

namespace F = torch::nn::functional;

ConvAdaINImpl::ConvAdaINImpl(int in, int out, int kh, int kw, int stride_t, bool transposed, int up, int style_dim, float slope_,
                             float eps_)
    : pad_t(transposed ? 0 : kw / 2), slope(slope_), eps(eps_) {
  if (transposed) {
    tconv = register_module("conv", torch::nn::ConvTranspose2d(
                                        torch::nn::ConvTranspose2dOptions(in, out, {up, 4}).stride({up, 2}).padding({0, 1})));
  } else {
    conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, {kh, kw}).stride({1, stride_t}).padding({kh / 2, 0})));
  }
  affine = register_module("affine", torch::nn::Linear(style_dim, 2 * out));
  torch::NoGradGuard ng;
  affine->weight.normal_(0, 0.02);
  affine->bias.zero_();
  affine->bias.slice(0, 0, out).fill_(1.0);  // gamma starts at 1, beta at 0
}

torch::Tensor ConvAdaINImpl::forward(torch::Tensor x, const torch::Tensor& w) {
  if (tconv) {
    x = tconv->forward(x);
  } else {
    if (pad_t > 0) x = F::pad(x, F::PadFuncOptions({pad_t, pad_t, 0, 0}).mode(torch::kReflect));
    x = conv->forward(x);
  }
  // AdaIN: instance norm over (H, T) per channel, then the style's gamma, beta.
  auto mean = x.mean({2, 3}, true);
  auto var = (x - mean).pow(2).mean({2, 3}, true);
  x = (x - mean) * torch::rsqrt(var + eps);
  auto gb = affine->forward(w);
  const int64_t C = x.size(1);
  auto gamma = gb.slice(1, 0, C).unsqueeze(2).unsqueeze(3);
  auto beta = gb.slice(1, C, 2 * C).unsqueeze(2).unsqueeze(3);
  return F::leaky_relu(x * gamma + beta, F::LeakyReLUFuncOptions().negative_slope(slope));
}

MappingImpl::MappingImpl(const ModelConfig& c) : slope(c.leaky_slope) {
  embed = register_module("embed", torch::nn::Embedding(c.num_styles, c.embed_dim));
  for (int i = 0; i < c.mlp_layers; ++i) {
    int in = i == 0 ? c.embed_dim + c.z_dim : c.style_dim;
    fc.push_back(register_module("fc" + std::to_string(i), torch::nn::Linear(in, c.style_dim)));
  }
}

torch::Tensor MappingImpl::forward(const torch::Tensor& style, const torch::Tensor& z) {
  auto x = torch::cat({embed->forward(style), z}, 1);
  for (size_t i = 0; i < fc.size(); ++i) {
    x = fc[i]->forward(x);
    if (i + 1 < fc.size()) x = F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(slope));
  }
  return x;
}

GenNetImpl::GenNetImpl(const ModelConfig& c) : cfg(c) {
  mapping = register_module("mapping", Mapping(c));
  const int n = c.levels(), K = c.kernel;
  for (int i = 0; i <= n; ++i) {
    int in = i == 0 ? c.input_channels() : c.widths[i - 1];
    enc.push_back(register_module("enc" + std::to_string(i),
                                  ConvAdaIN(in, c.widths[i], 3, K, i == 0 ? 1 : 2, false, 1, c.style_dim, c.leaky_slope, c.norm_eps)));
  }
  up.resize(n + 1, nullptr);
  dec.resize(n + 1, nullptr);
  for (int i = n; i >= 1; --i) {
    up[i] = register_module("up" + std::to_string(i), ConvAdaIN(c.widths[i], c.widths[i - 1], 0, 4, 2, true, c.joint_up[i - 1],
                                                                c.style_dim, c.leaky_slope, c.norm_eps));
    dec[i] = register_module("dec" + std::to_string(i), ConvAdaIN(2 * c.widths[i - 1], c.widths[i - 1], 3, K, 1, false, 1,
                                                                  c.style_dim, c.leaky_slope, c.norm_eps));
  }
  out = register_module("out", torch::nn::Conv2d(torch::nn::Conv2dOptions(c.widths[0], c.out_channels(), {c.joint_axis(0), 1})));
}

torch::Tensor GenNetImpl::forward(const torch::Tensor& feat, const torch::Tensor& w) {
  const int n = cfg.levels();
  const int cin = cfg.input_channels();
  TORCH_CHECK(feat.dim() == 3 && feat.size(1) == 3 * cin, "generator input must be [B, ", 3 * cin, ", T]");
  TORCH_CHECK(feat.size(2) % cfg.time_multiple() == 0, "generator input length must be a multiple of ", cfg.time_multiple());
  auto x = feat.reshape({feat.size(0), cin, 3, feat.size(2)});  // [B, Cin, H=3, T]
  std::vector<torch::Tensor> skips;
  for (int i = 0; i <= n; ++i) {
    x = enc[i]->forward(x, w);
    skips.push_back(x);
  }
  for (int i = n; i >= 1; --i) {
    x = up[i]->forward(x, w);
    const int64_t rep = x.size(2) / 3;
    x = torch::cat({x, skips[i - 1].repeat({1, 1, rep, 1})}, 1);
    x = dec[i]->forward(x, w);
  }
  return out->forward(x).squeeze(2);  // [B, 3J, T]
}

void SpectralNorm::init(torch::nn::Module& m, const torch::Tensor& weight, const std::string& prefix) {
  auto W = weight.reshape({weight.size(0), -1});
  u = m.register_buffer(prefix + "_u", F::normalize(torch::randn({W.size(0)}), F::NormalizeFuncOptions().dim(0)));
  v = m.register_buffer(prefix + "_v", F::normalize(torch::randn({W.size(1)}), F::NormalizeFuncOptions().dim(0)));
}

torch::Tensor SpectralNorm::sigma(const torch::Tensor& weight) const {
  auto W = weight.reshape({weight.size(0), -1});
  // Copies: the graph must not see the in-place power-iteration updates of
  // later forwards (D runs on real and fake batches before one backward).
  return torch::dot(u.clone(), torch::mv(W, v.clone()));
}

torch::Tensor SpectralNorm::normalized(const torch::Tensor& weight, bool training) {
  if (training) {
    torch::NoGradGuard ng;
    auto W = weight.reshape({weight.size(0), -1});
    v.copy_(F::normalize(torch::mv(W.t(), u), F::NormalizeFuncOptions().dim(0).eps(1e-12)));
    u.copy_(F::normalize(torch::mv(W, v), F::NormalizeFuncOptions().dim(0).eps(1e-12)));
  }
  return weight / sigma(weight);
}

DiscriminatorImpl::DiscriminatorImpl(const DiscriminatorConfig& c, int in_channels, int num_styles) : cfg(c) {
  int in = in_channels;
  for (size_t i = 0; i < c.widths.size(); ++i) {
    auto w = torch::empty({c.widths[i], in, c.kernel});
    torch::nn::init::kaiming_uniform_(w, std::sqrt(5.0));
    conv_w.push_back(register_parameter("conv" + std::to_string(i) + "_weight", w));
    conv_b.push_back(register_parameter("conv" + std::to_string(i) + "_bias", torch::zeros({c.widths[i]})));
    conv_sn.emplace_back();
    conv_sn.back().init(*this, conv_w.back(), "conv" + std::to_string(i) + "_sn");
    in = c.widths[i];
  }
  auto hw = torch::empty({1, in}), cw = torch::empty({num_styles, in});
  torch::nn::init::kaiming_uniform_(hw, std::sqrt(5.0));
  torch::nn::init::kaiming_uniform_(cw, std::sqrt(5.0));
  head_w = register_parameter("head_weight", hw);
  head_b = register_parameter("head_bias", torch::zeros({1}));
  cls_w = register_parameter("cls_weight", cw);
  cls_b = register_parameter("cls_bias", torch::zeros({num_styles}));
  head_sn.init(*this, head_w, "head_sn");
  cls_sn.init(*this, cls_w, "cls_sn");
}

std::pair<torch::Tensor, torch::Tensor> DiscriminatorImpl::forward(const torch::Tensor& x_in) {
  auto x = x_in;
  for (size_t i = 0; i < conv_w.size(); ++i) {
    auto w = conv_sn[i].normalized(conv_w[i], is_training());
    x = F::conv1d(x, w, F::Conv1dFuncOptions().bias(conv_b[i]).stride(2).padding(cfg.kernel / 2));
    x = F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(cfg.slope));
  }
  auto h = x.mean(2);
  auto real = F::linear(h, head_sn.normalized(head_w, is_training()), head_b).squeeze(1);
  auto cls = F::linear(h, cls_sn.normalized(cls_w, is_training()), cls_b);
  return {real, cls};
}

}  // namespace mg
