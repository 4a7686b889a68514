#pragma once
// A fixed pool of worker threads for data-parallel loops and one background task.

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace swarm {

/// K threads in all: the caller plus K-1 workers. Work is split into contiguous chunks fixed by
/// the item count, so results never depend on thread timing.
class ThreadPool {
 public:
  /// threads >= 1; 1 runs everything on the caller.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  /// Number of threads including the caller.
  int size() const { return static_cast<int>(workers_.size()) + 1; }
  /// Calls fn(begin, end) on disjoint chunks covering [0, n), one per thread but none smaller
  /// than 256 items (fewer items run on the caller alone); returns when all are done.
  void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn);
  /// Starts `task` on worker 0 (or runs it now with one thread); wait() joins it.
  void run_async(std::function<void()> task);
  /// Waits for the task started by run_async().
  void wait();

 private:
  void worker_loop(int index);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  std::vector<std::function<void()>> jobs_;  // one slot per worker
  int pending_ = 0;
  bool stop_ = false;
};

}  // namespace swarm
