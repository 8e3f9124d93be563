// Child processes for the measurements (spawn.hpp).

#include "spawn.hpp"

#include "tsobs/model/format.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace tsobs::bench {

ChildOutcome run_in_child(const ChildTask& task, double watchdog_s) {
  std::filesystem::remove(task.result_path);
  std::vector<std::string> args = {"tsobs_bench", "--child", task.model_path, task.solver,
                                   std::to_string(task.time_limit_s), task.workdir, task.result_path,
                                   std::to_string(task.bound_p), std::to_string(task.bound_w),
                                   task.condition, task.objective, fmt(task.alpha_max, 17),
                                   fmt(task.alpha_rel_tol, 17), task.alpha_bracket};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = (std::filesystem::path(task.workdir) / "child.log").string();

  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    setpgid(0, 0);  // own group, so that the watchdog can end the child (`timeout` puts the
                    // reference solver in a group of its own and ends it at its own limit)
    // run_reference_solver parses SDPA's xVec with std::regex, whose libstdc++ matcher recurses
    // once per character: from r = 128 (37 kB of xVec) it overflows the default 8 MB stack and the
    // process dies with SIGSEGV (measured, reproducible). The main thread's stack is sized from
    // RLIMIT_STACK at exec, so raise it here; the timings do not depend on it.
    struct rlimit rl {};
    if (getrlimit(RLIMIT_STACK, &rl) == 0) {
      rl.rlim_cur = rl.rlim_max;
      setrlimit(RLIMIT_STACK, &rl);
    }
    // The backends and solvers may print (Ipopt's banner): keep the parent's output clean.
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  setpgid(pid, pid);  // also from the parent: no race with the kill below

  ChildOutcome out;
  int wstatus = 0;
  struct rusage ru {};
  bool killed = false;
  for (;;) {
    const pid_t got = wait4(pid, &wstatus, WNOHANG, &ru);
    if (got == pid) break;
    if (got < 0) throw std::runtime_error("wait4 failed");
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!killed && elapsed > watchdog_s) {
      kill(-pid, SIGKILL);
      killed = true;
    }
    // 2 ms polling: the parent's own wall time is a cross-check only (the child times itself).
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.max_rss_mb = static_cast<double>(ru.ru_maxrss) / 1024.0;  // Linux: kilobytes
  out.cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
              1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);

  std::ifstream in(task.result_path);
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    out.result = nlohmann::json::parse(ss.str());
  } catch (const std::exception&) {
    out.result = {{"solver", task.solver}, {"kind", is_reference(task.solver) ? "reference" : "tsobs"}};
    out.result["status"] = killed ? "killed" : "crashed";
    std::string why = killed ? "killed by the benchmark's watchdog after " + std::to_string(watchdog_s) + " s"
                             : "the child wrote no result";
    if (WIFSIGNALED(wstatus)) why += " (signal " + std::to_string(WTERMSIG(wstatus)) + ")";
    else if (WIFEXITED(wstatus)) why += " (exit code " + std::to_string(WEXITSTATUS(wstatus)) + ")";
    out.result["message"] = why + "; see " + log;
    out.result["t_total"] = out.wall_s;
  }
  std::filesystem::remove(task.result_path);
  return out;
}

}  // namespace tsobs::bench
