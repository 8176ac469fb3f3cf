#pragma once
// Small helpers the multi-robot runner and the fusion session share.
#include <ctime>
#include <exception>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace mapfuse {

/// Runs task(0) … task(n-1) on one thread each, waits for all, then rethrows the first error (by
/// index, so which error is reported does not depend on scheduling).
template <class Task>
void runEachOnThread(std::size_t n, Task&& task) {
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  threads.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    threads.emplace_back([&, i] {
      try {
        task(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
  for (auto& th : threads) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

/// CPU seconds of `clock` (CLOCK_PROCESS_CPUTIME_ID: every thread; CLOCK_THREAD_CPUTIME_ID: the
/// calling thread).
inline double cpuSeconds(clockid_t clock = CLOCK_PROCESS_CPUTIME_ID) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Adds the CPU seconds spent during its lifetime to a slot.
class CpuScope {
 public:
  CpuScope(double& slot, clockid_t clock) : slot_(slot), clock_(clock), start_(cpuSeconds(clock)) {}
  ~CpuScope() { slot_ += cpuSeconds(clock_) - start_; }
  CpuScope(const CpuScope&) = delete;
  CpuScope& operator=(const CpuScope&) = delete;

 private:
  double& slot_;
  clockid_t clock_;
  double start_;
};

}  // namespace mapfuse
