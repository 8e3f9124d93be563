#include "parallel.hpp"

#include <algorithm>

namespace tsobs::synth::barrier {

int barrier_threads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

BlockPool::BlockPool(int threads) : threads_(std::max(1, threads)), failed_(static_cast<std::size_t>(threads_)) {
  workers_.reserve(static_cast<std::size_t>(threads_ - 1));
  for (int w = 1; w < threads_; ++w) workers_.emplace_back([this, w] { work(w); });
}

BlockPool::~BlockPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void BlockPool::share(int worker, std::size_t count, const std::function<void(std::size_t, int)>& fn) {
  const std::size_t T = static_cast<std::size_t>(threads_);
  const std::size_t begin = count * static_cast<std::size_t>(worker) / T;
  const std::size_t end = count * (static_cast<std::size_t>(worker) + 1) / T;
  try {
    for (std::size_t i = begin; i < end; ++i) fn(i, worker);
  } catch (...) {
    failed_[static_cast<std::size_t>(worker)] = std::current_exception();
  }
}

void BlockPool::work(int worker) {
  long seen = 0;
  for (;;) {
    const std::function<void(std::size_t, int)>* fn = nullptr;
    std::size_t count = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      fn = fn_;
      count = count_;
    }
    share(worker, count, *fn);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --running_;
    }
    done_.notify_one();
  }
}

void BlockPool::run(std::size_t count, const std::function<void(std::size_t, int)>& fn) {
  if (threads_ == 1) {
    for (std::size_t i = 0; i < count; ++i) fn(i, 0);
    return;
  }
  std::fill(failed_.begin(), failed_.end(), nullptr);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    count_ = count;
    running_ = threads_ - 1;
    ++generation_;
  }
  start_.notify_all();
  share(0, count, fn);
  {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return running_ == 0; });
  }
  for (const std::exception_ptr& e : failed_)
    if (e) std::rethrow_exception(e);
}

}  // namespace tsobs::synth::barrier
