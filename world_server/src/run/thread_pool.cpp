#include "swarm/run/thread_pool.h"

namespace swarm {

namespace {
constexpr std::size_t kMinChunk = 256;  // items per thread below which splitting does not pay
}  // namespace

ThreadPool::ThreadPool(int threads) {
  const int workers = threads > 1 ? threads - 1 : 0;
  jobs_.resize(workers);
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this, i] { worker_loop(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::worker_loop(int index) {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || jobs_[index]; });
      if (stop_ && !jobs_[index]) return;
      job = std::move(jobs_[index]);
      jobs_[index] = nullptr;
    }
    job();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --pending_;
    }
    done_.notify_all();
  }
}

void ThreadPool::parallel_for(std::size_t n,
                              const std::function<void(std::size_t, std::size_t)>& fn) {
  // Waking a worker costs tens of microseconds: small loops run on the caller alone.
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(size()),
                                              (n + kMinChunk - 1) / kMinChunk);
  if (k <= 1) {
    fn(0, n);
    return;
  }
  const std::size_t chunk = (n + k - 1) / k;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t w = 0; w + 1 < k; ++w) {  // workers past k - 1 stay idle
      const std::size_t begin = std::min(n, (w + 1) * chunk);
      const std::size_t end = std::min(n, begin + chunk);
      jobs_[w] = [&fn, begin, end] { fn(begin, end); };
      ++pending_;
    }
  }
  wake_.notify_all();
  fn(0, std::min(n, chunk));
  wait();
}

void ThreadPool::run_async(std::function<void()> task) {
  if (workers_.empty()) {
    task();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_[0] = std::move(task);
    ++pending_;
  }
  wake_.notify_all();
}

void ThreadPool::wait() {
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [&] { return pending_ == 0; });
}

}  // namespace swarm
