// distributed.h: data-parallel training over processes with LibTorch's c10d
// and the Gloo backend (Debian's libtorch has both; headers need libgloo-dev).
//
//   mg::Dist dist;
//   mg::Status st = dist.init(world_size, rank, port);   // rendezvous on 127.0.0.1:port
//   dist.average_gradients(module.parameters());         // after backward, before step
//
// Every rank draws the same full batch and trains on its slice, so averaged
// gradients equal the gradients of the combined batch on one process.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "status.h"

namespace mg {

class Dist {
 public:
  Dist();
  ~Dist();
  Status init(int world_size, int rank, int port);
  void average_gradients(const std::vector<torch::Tensor>& params);
  int world() const { return world_; }
  int rank() const { return rank_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int world_ = 1, rank_ = 0;
};

}  // namespace mg
