#pragma once
// The per-block work of the barrier on several threads (BarrierOptions::threads), with results
// that do not depend on the thread count: every block is computed by the same code into its own
// storage, and whatever the blocks add into shared sums (the Newton matrix, the gradient) is added
// afterwards, one block after the other in block order — the order of the sequential loop.
//
// Why a pool of our own and not OpenMP: libgomp's threads spin while they wait (OMP_WAIT_POLICY
// is read once, when the library loads), and on a machine whose cores are busy the spinning
// thread takes the core the working one needs — measured, 1024 rules under load: 7.5 s with two
// spinning threads, 2.9 s with passive waiting, 3.7 s with one thread. The pool's workers sleep
// on a condition variable between regions.

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tsobs::synth::barrier {

/// Threads the barrier uses: `requested`, or every core when 0; at least 1.
int barrier_threads(int requested);

/// A fixed set of threads that run one function over an index range at a time: the caller takes
/// the first share, each worker its own (static shares: index i goes to the same thread every
/// time, so per-thread scratch is reused). Exceptions are caught in the thread that threw and the
/// one of the lowest index is rethrown on the caller's.
class BlockPool {
 public:
  explicit BlockPool(int threads);
  ~BlockPool();
  BlockPool(const BlockPool&) = delete;
  BlockPool& operator=(const BlockPool&) = delete;

  int threads() const { return threads_; }
  /// fn(i, worker) for i in [0, count), worker in [0, threads()) the thread running it.
  void run(std::size_t count, const std::function<void(std::size_t, int)>& fn);

 private:
  void work(int worker);
  void share(int worker, std::size_t count, const std::function<void(std::size_t, int)>& fn);

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(std::size_t, int)>* fn_ = nullptr;
  std::size_t count_ = 0;
  long generation_ = 0;  ///< counts run() calls: a worker starts when it changes
  int running_ = 0;      ///< workers still in the current run
  bool stop_ = false;
  std::vector<std::exception_ptr> failed_;  ///< per worker, of the current run
};

/// Below this many blocks the loops stay on the calling thread: waking the workers costs more
/// than the blocks' work.
inline constexpr std::size_t kParallelBlocks = 64;

/// For blocks [0, count): compute(k, slot, worker) in parallel over chunks of `slots` consecutive
/// blocks (slot: the block's position in its chunk, where it leaves what the accumulation reads;
/// worker: the thread, whose scratch it may use), then accumulate(k, slot) for the chunk's blocks
/// in order. With no pool, one thread or few blocks it is the plain loop compute(k, 0, 0);
/// accumulate(k, 0).
template <class Compute, class Accumulate>
void parallel_blocks(BlockPool* pool, std::size_t count, std::size_t slots, Compute&& compute,
                     Accumulate&& accumulate) {
  if (pool == nullptr || pool->threads() <= 1 || slots <= 1 || count < kParallelBlocks) {
    for (std::size_t k = 0; k < count; ++k) {
      compute(k, std::size_t{0}, 0);
      accumulate(k, std::size_t{0});
    }
    return;
  }
  for (std::size_t c0 = 0; c0 < count; c0 += slots) {
    const std::size_t m = std::min(slots, count - c0);
    pool->run(m, [&](std::size_t s, int worker) { compute(c0 + s, s, worker); });
    for (std::size_t s = 0; s < m; ++s) accumulate(c0 + s, s);
  }
}

/// compute(k) for every block, in parallel, for work whose results stay in the block's own
/// storage (nothing shared is summed); the results are and-ed, every block evaluated.
template <class Compute>
bool parallel_all(BlockPool* pool, std::size_t count, Compute&& compute) {
  if (pool == nullptr || pool->threads() <= 1 || count < kParallelBlocks) {
    bool ok = true;
    for (std::size_t k = 0; k < count; ++k) ok = compute(k) && ok;
    return ok;
  }
  std::vector<char> ok(count, 0);
  pool->run(count, [&](std::size_t k, int) { ok[k] = compute(k) ? 1 : 0; });
  for (char c : ok)
    if (!c) return false;
  return true;
}

}  // namespace tsobs::synth::barrier
