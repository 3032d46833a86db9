#define USE_C10D_GLOO 1
#include "distributed.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

namespace mg {

struct Dist::Impl {
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
};

Dist::Dist() : impl_(new Impl) {}
Dist::~Dist() = default;

Status Dist::init(int world_size, int rank, int port) {
  if (world_size < 1 || rank < 0 || rank >= world_size) return errorf("rank %d is outside a world of %d", rank, world_size);
  if (port < 1 || port > 65535) return errorf("port %d is not a TCP port", port);
  world_ = world_size;
  rank_ = rank;
  if (world_size == 1) return Status();
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(port);
    so.isServer = rank == 0;
    so.numWorkers = world_size;
    so.timeout = std::chrono::seconds(120);
    auto store = c10::make_intrusive<c10d::TCPStore>("127.0.0.1", so);
    auto opts = c10d::ProcessGroupGloo::Options::create();
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    impl_->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(store, rank, world_size, opts);
  } catch (const std::exception& e) {
    return errorf("rendezvous on 127.0.0.1:%d failed: %s", port, e.what());
  }
  return Status();
}

void Dist::average_gradients(const std::vector<torch::Tensor>& params) {
  if (world_ == 1) return;
  std::vector<torch::Tensor> grads;
  for (const torch::Tensor& p : params)
    if (p.grad().defined()) grads.push_back(p.grad().view(-1));
  std::vector<torch::Tensor> flat = {torch::cat(grads)};
  impl_->pg->allreduce(flat)->wait();
  flat[0].div_(world_);
  int64_t off = 0;
  for (torch::Tensor& g : grads) {
    g.copy_(flat[0].slice(0, off, off + g.numel()));
    off += g.numel();
  }
}

}  // namespace mg
