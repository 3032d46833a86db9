// export.h: a trained run -> the weight file the inference core reads, plus
// golden test vectors (fixed inputs and this trainer's outputs).
//
//   mg::ExportOptions o;  o.run_dir = "runs/default"; o.out = "models/default.safetensors"; o.f16 = true;
//   mg::Status st = mg::model_export(o);      // also writes models/default.golden.safetensors
//
// Weight file (safetensors): every generator tensor under its trainer name
// (the list is mg::model_tensor_specs, shared with the core), F32 or F16, and
// __metadata__ strings: format "motiongan-model", version "1", config, skeleton,
// styles, style_mean_w (mean w per style over many z), pos_mean / pos_std,
// license, iterations.
#pragma once

#include <string>

#include "status.h"
#include "train.h"

namespace mg {

struct ExportOptions {
  std::string run_dir, out, golden;  // golden: default <out without .safetensors>.golden.safetensors
  bool f16 = false;
  int mean_w_samples = 2048;
};

Status model_export(const ExportOptions& o);

// The bytes of a weight file for a loaded run (used by export and tests).
Status model_export_bytes(RunState& st, bool f16, int mean_w_samples, std::string* weights, std::string* golden);

// `mg data gait`: the gait metadata (natural speed, cadence, how takes
// differ) of a dataset, as train computes it with config_path's settings
// (none: the defaults), printed; with model_in, a copy of that weight file
// with the take spreads (lean_sd, swing_sd) written to out, tensors byte for
// byte, its own speeds and cadences kept (its phase input was trained on
// them; a model without a gait gets the dataset's).
struct GaitRestampOptions {
  std::string data_path, config_path, model_in, out;
  double drift = -1;  // >= 0: also write this style_drift (Model::style_drift)
};
Status model_gait_restamp(const GaitRestampOptions& o);

}  // namespace mg
