// distributed.h: data-parallel training over processes and machines with
// LibTorch's c10d (TCPStore rendezvous) and the Gloo backend (Debian's
// libtorch has both; headers need libgloo-dev).
//
//   mg::DistOptions o;
//   mg::Status st = mg::dist_options_resolve(cli, &o);   // environment, then the command line
//   mg::Dist dist;
//   st = dist.init(o);                                   // rendezvous at o.master_addr:o.master_port
//   dist.average_gradients(module.parameters());         // after backward, before step
//
// Every rank draws the same full batch (same seed) and trains on its slice,
// so ranks train on different windows and the averaged gradients equal the
// gradients of the combined batch on one process, at any world size.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "dist_options.h"
#include "status.h"

namespace mg {

Status dist_options_resolve(const DistCli& cli, DistOptions* out);
// The first host of a SLURM node list: "node[03-05,9],gpu1" -> "node03".
std::string slurm_first_host(const std::string& nodelist);
// The local address a socket to host would leave from (the interface that
// reaches it), as text; an error when host does not resolve or has no route.
Status local_address_towards(const std::string& host, int port, std::string* out);
// The first line of an exception's message (c10d's carry a backtrace after it).
std::string first_line(const char* what);

class Dist {
 public:
  Dist();
  ~Dist();
  Status init(const DistOptions& o);
  // Throws (c10::Error) when a peer died or did not answer within the timeout.
  void average_gradients(const std::vector<torch::Tensor>& params);
  int world() const { return world_; }
  int rank() const { return rank_; }
  double allreduce_ms() const { return allreduce_ms_; }  // total time in all-reduce
  long long allreduce_bytes() const { return allreduce_bytes_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int world_ = 1, rank_ = 0;
  double allreduce_ms_ = 0;
  long long allreduce_bytes_ = 0;
};

}  // namespace mg
