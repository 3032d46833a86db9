// bench.h: `mg bench` - generator speed per backend against this machine's
// measured FMA peak and (when built with LibTorch) LibTorch's forward of the
// same weights, all in one run so the ratios hold on a noisy machine.
#pragma once

#include <string>

#include "status.h"

namespace mg {

struct BenchOptions {
  std::string model;   // weight file, or empty with config set
  std::string config;  // configs/*.json: random weights from the trainer's initialisation (needs LibTorch)
  double seconds = 10; // walk length
  int reps = 30;
  int threads = 1;     // threads of LibTorch and of the core's backends alike (the eigen baseline runs on one)
  bool libtorch = true;  // the LibTorch row, where built with LibTorch (--no-libtorch: the core's rows only)
};

Status bench_run(const BenchOptions& o);

// Single-thread FP32 peak in GFLOP/s from a loop of independent vector FMAs.
double bench_fma_peak_gflops();

}  // namespace mg
