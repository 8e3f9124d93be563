// Parameter robustness of a design by re-proof on rebuilt models (robustness.hpp).
#include "tsobs/pipeline/robustness.hpp"

#include "tsobs/model/format.hpp"
#include "tsobs/model/parameters.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <cmath>
#include <stdexcept>

namespace tsobs::pipeline {

void RobustnessSettings::validate() const {
  if (!(max_relative > 0.0 && max_relative <= 1.0))
    throw std::invalid_argument("robustness setting 'max_relative' must be in (0, 1], got " + fmt(max_relative));
  if (bisection_steps < 1 || bisection_steps > 40)
    throw std::invalid_argument("robustness setting 'bisection_steps' must be in [1, 40], got " + std::to_string(bisection_steps));
  if (threads < 0) throw std::invalid_argument("robustness setting 'threads' must be >= 0, got " + std::to_string(threads));
  if (!(time_limit_s > 0.0) || !std::isfinite(time_limit_s))
    throw std::invalid_argument("robustness setting 'time_limit_s' must be positive and finite, got " + fmt(time_limit_s));
}

Robustness parameter_robustness(const TSModel& model, const GainsFile& gains, const verify::CertifySettings& certify,
                                const RobustnessSettings& s) {
  s.validate();
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  Robustness out;
  verify::CertifySettings cs = certify;
  cs.other_model = true;
  cs.random_combinations = 0;  // information only, not part of the verdict
  cs.seek_infeasibility = false;  // only "proved or not" is asked
  cs.verdict_only = true;         // the same verdict, without what only the report would show
  {
    verify::CertifySettings own = certify;
    own.random_combinations = 0;
    own.verdict_only = true;  // only its guarantee is read
    out.observer = verify::certify(model, gains, own).covers_observer;
  }
  // The model rebuilds all run on the calling thread, one at a time: a plant file's goes through
  // GiNaC, CLN and MPFR, which are not thread-safe (reference counts, shared constants) and keep
  // thread-local caches that a worker thread would leave behind when it ends. The calling thread
  // runs searches too; the other threads send it their rebuilds, and it serves them before each
  // rebuild of its own and, once its searches are done, until the others' are. A rebuilt model is
  // numbers only, so its re-proof runs on the thread that asked for it. (A calling thread that
  // only served, with every search on the others, was measured slower than one thread on the
  // 2-core machine: FJRM encoder dmvt max-alpha 3.9 ms against 1.4 ms.)
  struct Rebuild {
    std::string name;
    double value = 0.0;
    std::optional<TSModel> model;
    std::exception_ptr error;
    bool done = false;
  };
  std::mutex queue_lock;
  std::condition_variable queue_cv;
  std::deque<Rebuild*> queue;
  bool served = false;  // other threads send their rebuilds to the calling thread
  const std::thread::id caller = std::this_thread::get_id();
  // On the calling thread: builds every rebuild asked for so far (queue_lock not held).
  auto serve_pending = [&] {
    std::unique_lock<std::mutex> lock(queue_lock);
    while (!queue.empty()) {
      Rebuild* r = queue.front();
      queue.pop_front();
      lock.unlock();
      try {
        r->model = with_parameter(model, r->name, r->value);
      } catch (...) {
        r->error = std::current_exception();
      }
      lock.lock();
      r->done = true;
      queue_cv.notify_all();
    }
  };
  auto rebuild = [&](const std::string& name, double value) -> TSModel {
    if (!served) return with_parameter(model, name, value);
    if (std::this_thread::get_id() == caller) {
      serve_pending();  // the others first: they are waiting, this thread is not
      return with_parameter(model, name, value);
    }
    Rebuild r{name, value, std::nullopt, nullptr, false};
    std::unique_lock<std::mutex> lock(queue_lock);
    queue.push_back(&r);
    queue_cv.notify_all();
    queue_cv.wait(lock, [&] { return r.done; });
    if (r.error) std::rethrow_exception(r.error);
    return std::move(*r.model);
  };
  std::atomic<int> proofs{0};
  // Whether the design is proved with parameter `name` at `value`; `why` says why not.
  auto proved = [&](const std::string& name, double value, std::string& why) {
    ++proofs;
    try {
      const TSModel m = rebuild(name, value);
      const verify::Certificate c = verify::certify(m, gains, cs);
      if (c.verdict != verify::Verdict::Verified) {
        why = "the LMI is not proved (" + std::string(verify::to_string(c.verdict)) + ")";
        return false;
      }
      if (out.observer && !c.covers_observer) {
        why = "the LMI holds but the observer guarantee does not (" + c.guarantee + ")";
        return false;
      }
      return true;
    } catch (const std::invalid_argument& e) {
      why = std::string("the model cannot be rebuilt (") + e.what() + ")";
      return false;
    }
  };
  const std::vector<std::pair<std::string, double>> params = model_parameters(model);
  out.parameters.resize(params.size());
  std::atomic<bool> timed_out{false};
  // One task per parameter and direction: a bisection of its own, whatever thread runs it, so the
  // margins do not depend on the thread count (only on the time limit, when it is reached).
  auto search = [&](std::size_t task) {
    const std::size_t ip = task / 2;
    const int dir = task % 2 == 0 ? -1 : +1;
    const std::string& name = params[ip].first;
    const double value = params[ip].second;
    ParameterMargin& pm = out.parameters[ip];
    double& end = dir < 0 ? pm.down : pm.up;
    bool& at_limit = dir < 0 ? pm.down_at_limit : pm.up_at_limit;
    std::string& reason = dir < 0 ? pm.down_reason : pm.up_reason;
    double lo = 0.0, hi = s.max_relative;
    std::string why;
    if (elapsed() > s.time_limit_s) {
      timed_out = true;
      reason = "not searched (time limit)";
      return;
    }
    if (value == 0.0) {  // a relative change of 0 is no change
      reason = "the parameter is 0: no relative change";
      return;
    }
    // The whole range first (a parameter the proof does not depend on: one proof). Then on the
    // grid of multiples of max_relative·2^-steps, as a bisection of [0, max_relative] would be,
    // but upwards from the finest step: doubling until a change is not proved, then bisecting
    // that octave. A design at its optimum (max-beta, max-alpha) usually holds no finite
    // change: two proofs per direction instead of steps + 1. At worst 2·steps + 1; with a
    // proved set that is an interval, the same ends as the bisection.
    if (proved(name, value * (1.0 + dir * hi), why)) {
      end = hi;
      at_limit = true;
      return;
    }
    std::string first_fail = why;
    const double step = s.max_relative * std::ldexp(1.0, -s.bisection_steps);
    double x = step;
    while (x < s.max_relative) {
      if (elapsed() > s.time_limit_s) {
        timed_out = true;
        break;
      }
      std::string w;
      if (!proved(name, value * (1.0 + dir * x), w)) {
        hi = x;
        first_fail = w;
        break;
      }
      lo = x;
      x *= 2.0;  // max_relative = step·2^steps: x reaches it exactly, already shown not proved
    }
    while (hi - lo > 1.5 * step && elapsed() <= s.time_limit_s) {
      const double mid = 0.5 * (lo + hi);  // a multiple of step: lo and hi are, and differ by 2^k steps
      std::string w;
      if (proved(name, value * (1.0 + dir * mid), w)) {
        lo = mid;
      } else {
        hi = mid;
        first_fail = w;
      }
    }
    end = lo;
    reason = "at " + fmt(100.0 * hi, 4) + " %: " + first_fail;
  };
  for (std::size_t ip = 0; ip < params.size(); ++ip) {
    out.parameters[ip].name = params[ip].first;
    out.parameters[ip].value = params[ip].second;
  }
  const std::size_t tasks = 2 * params.size();
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t workers = std::min<std::size_t>(tasks, s.threads > 0 ? static_cast<std::size_t>(s.threads) : cores);
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_lock;
  auto work = [&] {
    for (std::size_t t = next++; t < tasks; t = next++) {
      try {
        search(t);
      } catch (...) {  // anything but a refused rebuild (caught in proved) ends the search
        const std::lock_guard<std::mutex> lock(failure_lock);
        if (!failure) failure = std::current_exception();
        next = tasks;
      }
    }
  };
  if (workers <= 1) {
    work();
  } else {
    served = true;
    std::size_t running = workers - 1;  // the threads started here; the calling thread is the other
    std::vector<std::thread> pool;
    for (std::size_t w = 0; w + 1 < workers; ++w)
      pool.emplace_back([&] {
        work();
        const std::lock_guard<std::mutex> lock(queue_lock);
        --running;
        queue_cv.notify_all();
      });
    work();  // this thread's share of the searches (it serves the queue before each rebuild)
    for (;;) {
      serve_pending();
      std::unique_lock<std::mutex> lock(queue_lock);
      queue_cv.wait(lock, [&] { return !queue.empty() || running == 0; });
      if (queue.empty()) break;  // every other thread has finished
    }
    for (std::thread& th : pool) th.join();
  }
  if (failure) std::rethrow_exception(failure);
  out.complete = !timed_out;
  out.proofs = proofs;
  out.time_s = elapsed();
  return out;
}

}  // namespace tsobs::pipeline
