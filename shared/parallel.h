// parallel.h: a small fork-join pool for the portable backend.
//
//   mg::ThreadPool pool(2);                                   // 1 worker + the caller
//   pool.parallel_for(rows, [&](int begin, int end) { ... });  // returns when all rows are done
//
// Workers live as long as the pool: a job costs a wake-up, not a thread
// start (about 50 us each with std::thread, more than most of the default
// model's layers take). Between jobs a worker spins briefly (100 us) before
// it sleeps, because a generator pass issues its jobs microseconds apart.
// Chunks are claimed, not assigned, so a worker that the OS has descheduled
// (another program's threads on a 2-core machine) delays nothing. Under
// Emscripten without pthreads the pool always has one thread, the caller.
#pragma once

#include <memory>
#include <type_traits>

namespace mg {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);  // clamped to [1, 256]; 1: no workers
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return threads_; }
  // f(begin, end) over contiguous chunks of [0, n) (up to 4 per thread),
  // claimed by whichever thread is free, the caller included; returns when
  // all are done. Not reentrant.
  // Allocates nothing (f is passed by reference, not as a std::function).
  template <class F>
  void parallel_for(int n, F&& f) {
    run(n, [](void* c, int begin, int end) { (*static_cast<std::remove_reference_t<F>*>(c))(begin, end); }, &f);
  }
  // Inside f: which thread runs it, in [0, threads()) (0: the caller), for
  // per-thread scratch.
  static int current();

 private:
  void run(int n, void (*fn)(void*, int, int), void* ctx);
  struct State;
  int threads_ = 1;
  std::unique_ptr<State> s_;
};

}  // namespace mg
