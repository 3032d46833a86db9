// model_file.h: read and validate a MotionGAN weight file from bytes.
//
//   mg::Model m;
//   mg::Status st = mg::model_load(bytes, size, &m);   // nothing is trusted until this returns ok
//   m.config, m.skeleton, m.styles, m.style_mean_w[s], m.tensor("enc0.conv.weight")
//
// Every offset, size, dtype and shape is checked (shared/safetensors.h does
// the container, this file the contents): the format name and version, the
// config, the skeleton, the styles, the statistics, and every tensor of
// mg::model_tensor_specs(config) with its exact shape, with finite values.
// Weights are converted to F32 once, here; nothing is converted per frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "gait.h"
#include "model_config.h"
#include "skeleton.h"
#include "status.h"

namespace mg {

constexpr const char* kModelFormat = "motiongan-model";
constexpr int kModelVersion = 1;
constexpr size_t kMaxStyleSourceBytes = 1024;
constexpr double kMaxStyleDrift = 3;

struct Model {
  ModelConfig config;
  Skeleton skeleton;                             // canonical joints, bone lengths in metres
  std::vector<std::string> styles;
  std::vector<std::vector<float>> style_mean_w;  // [styles][style_dim]
  std::vector<float> pos_mean, pos_std;          // [3J]: de-normalisation of the output
  std::string license;
  long long iterations = 0;
  std::vector<GaitStyle> gait;                   // [styles]: natural speed and cadence (metadata 'gait'; may be empty)
  double gait_exponent = 0.5;                    // cadence ~ speed^exponent
  std::vector<std::string> style_sources;        // [styles] or empty: each style's datasets and labels there (metadata 'style_sources')
  double style_drift = -1;                       // metadata 'style_drift' (0-3): how far a take wanders along a walk (style_track); -1: style.h's kStyleDrift
  bool f16 = false;                              // weights were stored as F16
  std::map<std::string, std::vector<float>> tensors;  // PyTorch layouts, F32
  const std::vector<float>& tensor(const std::string& name) const { return tensors.at(name); }
  int style_index(const std::string& name) const;  // -1 if absent (case-insensitive)
};

Status model_load(const uint8_t* bytes, size_t size, Model* out);
// The 'gait' metadata (an object of per-style lists; lean_sd, swing_sd and
// the rest after spread optional) read, checked, and written.
Status model_gait_parse(const std::string& text, int styles, std::vector<GaitStyle>* gait, double* exponent);
std::string model_gait_format(const std::vector<GaitStyle>& gait, double exponent);

}  // namespace mg
