// model_config.h: the generator's configuration and its tensor names, the
// contract between the trainer and the inference core.
//
//   mg::ModelConfig cfg;
//   mg::Status st = mg::model_config_parse(json_text, &cfg);   // configs/*.json or weight-file metadata
//   for (const mg::TensorSpec& t : mg::model_tensor_specs(cfg)) ...   // every tensor, name and shape
//
// The generator (see generator.h for the graph) is a 2-D convolutional U-Net
// over (joint axis H, time W), after MotionGAN (Watanabe, Nakazawa, Komura):
//   input      [Cin, H=3, T] the path features (speed, yaw rate, acceleration)
//              and, when `phase` is set (Cin = 2), the gait phase rows (sin,
//              cos, rate: gait.h) as a second channel
//   enc0       conv k=(3, K), stride 1                      -> [c0, 3, T]
//   enc{i}     conv k=(3, K), stride (1, 2), i = 1..n        -> [ci, 3, T / 2^i]
//   up{i}      transposed conv k=(u_i, 4), stride (u_i, 2), padding (0, 1):
//              H grows by u_i, time doubles                 -> [c_{i-1}, H_{i-1}, T / 2^(i-1)]
//   dec{i}     concat(up{i}, enc{i-1} repeated along H) then conv k=(3, K)
//   out        conv k=(H_0, 1): the joint axis folds into 3J output channels
// with AdaIN (instance norm, then gamma, beta = affine(w)) and LeakyReLU after
// every conv but `out`. Reflect padding in time, zero padding on the joint
// axis. The style w comes from an MLP over (style embedding, noise z).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "status.h"

namespace mg {

struct ModelConfig {
  std::string name = "default";
  std::vector<int> widths = {12, 24, 32, 48};  // c0..cn: n = widths.size() - 1 downsamplings
  std::vector<int> joint_up = {3, 3, 1};       // u_1..u_n: joint-axis growth of up{i} (product = H_0 / 3)
  int kernel = 5;                              // K, odd
  int style_dim = 32;                          // w
  int z_dim = 16;
  int embed_dim = 32;
  int mlp_layers = 3;
  int num_joints = 21;
  int num_styles = 16;
  int window = 64;                             // training window, frames
  double fps = 15;
  bool phase = false;                          // a gait-phase input channel (gait.h)
  float leaky_slope = 0.2f;
  float norm_eps = 1e-5f;

  int levels() const { return static_cast<int>(widths.size()) - 1; }
  int time_multiple() const { return 1 << levels(); }
  int joint_axis(int level) const;  // H at decoder level (3 at the deepest)
  int out_channels() const { return 3 * num_joints; }
  int input_channels() const { return phase ? 2 : 1; }
  int input_rows() const { return 3 * input_channels(); }  // floats per frame of the input
};

Status model_config_parse(const std::string& json_text, ModelConfig* out);
std::string model_config_to_json(const ModelConfig& c);

struct TensorSpec {
  std::string name;
  std::vector<int64_t> shape;
};
// Every generator tensor in the order the trainer registers them, with
// PyTorch shapes (Conv2d: [out, in, kh, kw]; ConvTranspose2d: [in, out, kh, kw];
// Linear: [out, in]).
std::vector<TensorSpec> model_tensor_specs(const ModelConfig& c);

// Multiply-accumulates of one generator forward over `frames` frames (conv
// layers; the graph as the trainer runs it).
int64_t model_macs(const ModelConfig& c, int frames);
// The rows of the tiled skip input that dec{i} needs: the tiling repeats the
// 3 encoder rows, so a kernel-height-3 conv with zero padding sees only the
// top row, 3 interior phases and the bottom row (see generator.cpp).
inline int model_skip_rows(int H) { return H < 6 ? H : 6; }
// The forward as the core's xnnpack and eigen backends execute it: the skip
// half of each dec{i} over model_skip_rows(H) rows instead of H. The
// portable backend executes fewer (Generator::macs_executed: Winograd
// layers, skip halves by row kind); speeds are reported on what each runs.
int64_t model_macs_executed(const ModelConfig& c, int frames);
int64_t model_parameters(const ModelConfig& c);

}  // namespace mg
