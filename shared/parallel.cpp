#include "parallel.h"

#include <algorithm>

#include "gemm.h"  // MG_GEMM_THREADS

#if MG_GEMM_THREADS
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>
#endif

namespace mg {

namespace {
thread_local int tls_index = 0;
}
int ThreadPool::current() { return tls_index; }

#if MG_GEMM_THREADS

namespace {
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
// How long an idle thread spins before it sleeps on the condition variable.
constexpr auto kSpin = std::chrono::microseconds(100);

// Spins until done() or kSpin has passed; true when done().
template <class F>
bool spin_until(F&& done) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  for (int i = 0;; ++i) {
    if (done()) return true;
    cpu_relax();
    if ((i & 63) == 63 && std::chrono::steady_clock::now() > until) return done();
  }
}
}  // namespace

// A job is cut into more chunks than threads, and every thread (the caller
// too) claims chunks until none are left: a worker that the OS has not
// scheduled yet costs nothing, because the others take its share. A claim is
// a compare-and-swap on one word holding (job generation, chunk count, next
// chunk), so a late worker can never claim a chunk of a job that has moved
// on, and while a chunk of a job is unclaimed the job's fields stay put.
struct ThreadPool::State {
  std::mutex mu;
  std::condition_variable work, done_cv;
  std::vector<std::thread> workers;
  std::atomic<uint64_t> state{0};  // generation << 32 | chunks << 16 | next chunk
  std::atomic<void (*)(void*, int, int)> fn{nullptr};
  std::atomic<void*> ctx{nullptr};
  std::atomic<int> n{0}, done{0};
  bool stop = false;

  uint32_t generation() const { return static_cast<uint32_t>(state.load(std::memory_order_acquire) >> 32); }
  // Claims and runs chunks of job `gen` until none are left.
  void claim(uint32_t gen) {
    for (;;) {
      uint64_t s = state.load(std::memory_order_acquire);
      const int k = static_cast<int>((s >> 16) & 0xffff), c = static_cast<int>(s & 0xffff);
      if (static_cast<uint32_t>(s >> 32) != gen || c >= k) return;
      if (!state.compare_exchange_weak(s, s + 1, std::memory_order_acq_rel)) continue;
      const int total = n.load(std::memory_order_relaxed);
      fn.load(std::memory_order_relaxed)(ctx.load(std::memory_order_relaxed), static_cast<int>(static_cast<long>(total) * c / k),
                                        static_cast<int>(static_cast<long>(total) * (c + 1) / k));
      if (done.fetch_add(1, std::memory_order_acq_rel) + 1 == k) {
        std::lock_guard<std::mutex> lk(mu);
        done_cv.notify_one();
      }
    }
  }
  void worker(int index) {
    tls_index = index;
    uint32_t seen = 0;
    for (;;) {
      if (!spin_until([&] { return generation() != seen; })) {
        std::unique_lock<std::mutex> lk(mu);
        work.wait(lk, [&] { return stop || generation() != seen; });
      }
      {
        std::lock_guard<std::mutex> lk(mu);
        if (stop) return;
      }
      seen = generation();
      claim(seen);
    }
  }
};

ThreadPool::ThreadPool(int threads) : threads_(std::max(1, std::min(threads, 256))), s_(new State) {
  for (int i = 1; i < threads_; ++i) s_->workers.emplace_back(&State::worker, s_.get(), i);
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lk(s_->mu);
    s_->stop = true;
  }
  s_->work.notify_all();
  for (std::thread& t : s_->workers) t.join();
}

void ThreadPool::run(int n, void (*fn)(void*, int, int), void* ctx) {
  if (n <= 0) return;
  if (threads_ == 1 || n == 1) {
    fn(ctx, 0, n);
    return;
  }
  State& s = *s_;
  const int chunks = std::min(n, 4 * threads_);
  s.fn.store(fn, std::memory_order_relaxed);
  s.ctx.store(ctx, std::memory_order_relaxed);
  s.n.store(n, std::memory_order_relaxed);
  s.done.store(0, std::memory_order_relaxed);
  const uint32_t gen = s.generation() + 1;
  {
    std::lock_guard<std::mutex> lk(s.mu);  // so that a worker about to sleep cannot miss the wake-up
    s.state.store(static_cast<uint64_t>(gen) << 32 | static_cast<uint64_t>(chunks) << 16, std::memory_order_release);
  }
  s.work.notify_all();
  s.claim(gen);
  if (!spin_until([&] { return s.done.load(std::memory_order_acquire) == chunks; })) {
    std::unique_lock<std::mutex> lk(s.mu);
    s.done_cv.wait(lk, [&] { return s.done.load(std::memory_order_acquire) == chunks; });
  }
}

#else  // one thread: the caller

struct ThreadPool::State {};
ThreadPool::ThreadPool(int) : threads_(1) {}
ThreadPool::~ThreadPool() = default;
void ThreadPool::run(int n, void (*fn)(void*, int, int), void* ctx) {
  if (n > 0) fn(ctx, 0, n);
}

#endif

}  // namespace mg
