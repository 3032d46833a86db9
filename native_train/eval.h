// eval.h: `mg eval` - how good is a model? An independent style classifier
// trained only on real data, trajectory / bone / foot-skate metrics, a
// Frechet distance in the classifier's feature space, diversity, baselines
// (real data; the model with the style input shuffled), and the paper's
// analyses (nearest styles in w-space, PCA map, interpolation, arithmetic),
// written as docs/results/README.md with PNG plots.
#pragma once

#include <string>

#include "status.h"

namespace mg {

struct EvalOptions {
  std::string model, data, out = "docs/results";
  int classifier_iters = 1500;
  int seeds = 3;
  int window = 48;     // classifier window, frames at the dataset's fps
  bool quick = false;  // CI smoke: few iterations, one seed
};

Status eval_run(const EvalOptions& o);

}  // namespace mg
