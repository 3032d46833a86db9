// dist_options.h: where a training process sits among its peers, as plain
// values (no LibTorch here, so the command line without it can parse them).
// Resolved and used in distributed.h.
#pragma once

#include <string>

namespace mg {

struct DistOptions {
  int world_size = 1, rank = 0, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double timeout_s = 300;    // rendezvous, and any one collective (a dead or stuck peer)
  bool agent_store = false;  // torchrun's agent serves the store (TORCHELASTIC_USE_AGENT_STORE)
  std::string ifname;        // GLOO_SOCKET_IFNAME: the interface Gloo binds to
  std::string source;        // where world size and rank came from ("torchrun", "SLURM", "command line")
};

// What the command line gave (unset: -1 / empty / 0). Settings come from the
// environment as torchrun sets it (RANK, WORLD_SIZE, LOCAL_RANK,
// MASTER_ADDR, MASTER_PORT), else from SLURM's (SLURM_PROCID, SLURM_NTASKS,
// SLURM_LOCALID, the first host of SLURM_JOB_NODELIST), and the command
// line overrides either.
struct DistCli {
  int world_size = -1, rank = -1, master_port = -1;
  std::string master_addr;
  double timeout_s = 0;
};

}  // namespace mg
