#define USE_C10D_GLOO 1
#include "distributed.h"

#include <arpa/inet.h>
#include <csignal>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

namespace mg {

namespace {

// An environment variable as a whole number in [lo, hi]; absent: false.
Status env_int(const char* name, long lo, long hi, bool* set, int* v) {
  const char* s = std::getenv(name);
  *set = s && *s;
  if (!*set) return Status();
  char* end = nullptr;
  errno = 0;
  long x = std::strtol(s, &end, 10);
  if (errno || *end || x < lo || x > hi) return errorf("environment variable %s=%s is not a whole number in [%ld, %ld]", name, quote(s).c_str(), lo, hi);
  *v = static_cast<int>(x);
  return Status();
}

}  // namespace

std::string slurm_first_host(const std::string& list) {
  size_t e = list.find_first_of(",[");
  std::string host = list.substr(0, e);
  if (e != std::string::npos && list[e] == '[') {
    size_t b = e + 1, f = list.find_first_of(",-]", b);
    host += list.substr(b, f == std::string::npos ? std::string::npos : f - b);
  }
  return host;
}

Status dist_options_resolve(const DistCli& cli, DistOptions* out) {
  DistOptions o;
  bool w = false, r = false, l = false, p = false;
  MG_TRY(env_int("WORLD_SIZE", 1, 4096, &w, &o.world_size));
  MG_TRY(env_int("RANK", 0, 4095, &r, &o.rank));
  MG_TRY(env_int("LOCAL_RANK", 0, 4095, &l, &o.local_rank));
  MG_TRY(env_int("MASTER_PORT", 1, 65535, &p, &o.master_port));
  if (w || r) {
    if (w != r) return Status::error(std::string("the environment sets ") + (w ? "WORLD_SIZE but not RANK" : "RANK but not WORLD_SIZE"));
    o.source = "torchrun environment";
  } else {
    bool sw = false, sr = false, sl = false;
    MG_TRY(env_int("SLURM_NTASKS", 1, 4096, &sw, &o.world_size));
    MG_TRY(env_int("SLURM_PROCID", 0, 4095, &sr, &o.rank));
    MG_TRY(env_int("SLURM_LOCALID", 0, 4095, &sl, &o.local_rank));
    if (sw && sr) {
      o.source = "SLURM environment";
      const char* nl = std::getenv("SLURM_JOB_NODELIST");
      if (!std::getenv("MASTER_ADDR") && nl && *nl) o.master_addr = slurm_first_host(nl);
    } else {
      o.world_size = 1;
      o.rank = 0;
    }
  }
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a) o.master_addr = a;
  if (const char* s = std::getenv("TORCHELASTIC_USE_AGENT_STORE")) o.agent_store = std::string(s) == "True" || std::string(s) == "1";
  if (const char* s = std::getenv("GLOO_SOCKET_IFNAME")) o.ifname = s;
  if (cli.world_size >= 0 || cli.rank >= 0) o.source = "command line";
  if (cli.world_size >= 0) o.world_size = cli.world_size;
  if (cli.rank >= 0) o.rank = cli.rank;
  if (!cli.master_addr.empty()) o.master_addr = cli.master_addr;
  if (cli.master_port >= 0) o.master_port = cli.master_port;
  if (cli.timeout_s > 0) o.timeout_s = cli.timeout_s;
  if (o.source.empty()) o.source = "default";
  if (o.world_size < 1) return errorf("world size %d must be at least 1", o.world_size);
  if (o.rank < 0 || o.rank >= o.world_size) return errorf("rank %d is outside a world of %d (ranks 0 to %d; %s)", o.rank, o.world_size, o.world_size - 1, o.source.c_str());
  if (o.master_port < 1 || o.master_port > 65535) return errorf("master port %d is not a TCP port", o.master_port);
  if (o.master_addr.empty() || o.master_addr.size() > 255) return Status::error("the master address is empty or longer than 255 bytes");
  if (!(o.timeout_s >= 1 && o.timeout_s <= 86400)) return errorf("the distributed timeout %g s is outside [1, 86400]", o.timeout_s);
  *out = o;
  return Status();
}

Status local_address_towards(const std::string& host, int port, std::string* out) {
  addrinfo hints{}, *res = nullptr;
  hints.ai_socktype = SOCK_DGRAM;
  int rc = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0) return errorf("the master address %s does not resolve (%s)", quote(host).c_str(), gai_strerror(rc));
  Status st = errorf("no route to the master address %s", quote(host).c_str());
  for (addrinfo* a = res; a; a = a->ai_next) {
    int fd = socket(a->ai_family, SOCK_DGRAM, 0);
    if (fd < 0) continue;
    sockaddr_storage local{};
    socklen_t len = sizeof local;
    // A datagram socket's connect sends nothing; it only picks the route.
    if (connect(fd, a->ai_addr, a->ai_addrlen) == 0 && getsockname(fd, reinterpret_cast<sockaddr*>(&local), &len) == 0) {
      char buf[INET6_ADDRSTRLEN] = {0};
      const void* src = local.ss_family == AF_INET ? static_cast<const void*>(&reinterpret_cast<sockaddr_in*>(&local)->sin_addr)
                                                   : static_cast<const void*>(&reinterpret_cast<sockaddr_in6*>(&local)->sin6_addr);
      if (inet_ntop(local.ss_family, src, buf, sizeof buf)) {
        *out = buf;
        st = Status();
      }
    }
    close(fd);
    if (st) break;
  }
  freeaddrinfo(res);
  return st;
}

std::string first_line(const char* what) {
  std::string m = what;
  if (size_t nl = m.find('\n'); nl != std::string::npos) m.resize(nl);
  return m;
}

struct Dist::Impl {
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
};

Dist::Dist() : impl_(new Impl) {}
Dist::~Dist() = default;

Status Dist::init(const DistOptions& o) {
  if (o.world_size < 1 || o.rank < 0 || o.rank >= o.world_size) return errorf("rank %d is outside a world of %d", o.rank, o.world_size);
  world_ = o.world_size;
  rank_ = o.rank;
  if (o.world_size == 1) return Status();
  // A write to the socket of a peer that died raises SIGPIPE, which would kill this rank (exit 141)
  // instead of failing into the error below. (Python, where Gloo usually runs, ignores it at start.)
  std::signal(SIGPIPE, SIG_IGN);
  const std::string where = o.master_addr + ":" + std::to_string(o.master_port);
  std::string local;
  if (o.ifname.empty()) MG_TRY(local_address_towards(o.master_addr, o.master_port, &local));
  const auto timeout = std::chrono::milliseconds(static_cast<long long>(o.timeout_s * 1000));
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(o.master_port);
    so.isServer = o.rank == 0 && !o.agent_store;
    so.numWorkers = o.world_size;  // every rank checks in (the server waits for them all)
    so.timeout = timeout;
    auto tcp = c10::make_intrusive<c10d::TCPStore>(o.master_addr, so);
    auto store = c10::make_intrusive<c10d::PrefixStore>("mg-train", tcp);
    auto opts = c10d::ProcessGroupGloo::Options::create(timeout);
    opts->devices.push_back(o.ifname.empty() ? c10d::ProcessGroupGloo::createDeviceForHostname(local)
                                             : c10d::ProcessGroupGloo::createDeviceForInterface(o.ifname));
    impl_->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(store, o.rank, o.world_size, opts);
  } catch (const std::exception& e) {
    return errorf("rank %d of %d: rendezvous at %s failed within %g s (%s)", o.rank, o.world_size, where.c_str(), o.timeout_s,
                  first_line(e.what()).c_str());
  }
  return Status();
}

void Dist::average_gradients(const std::vector<torch::Tensor>& params) {
  if (world_ == 1) return;
  const auto t0 = std::chrono::steady_clock::now();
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
  allreduce_bytes_ += flat[0].numel() * static_cast<long long>(sizeof(float));
  allreduce_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace mg
