#pragma once
// Small helpers the multi-robot runner and the fusion session share.
#include <ctime>
#include <exception>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "mapfuse/core/timing.hpp"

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

/// Adds the CPU seconds spent during its lifetime to a slot: the calling thread's with
/// CLOCK_THREAD_CPUTIME_ID, else the process's (core's threadCpuMs / processCpuMs).
class CpuScope {
 public:
  CpuScope(double& slot, clockid_t clock) : slot_(slot), clock_(clock), start_(cpuMs(clock)) {}
  ~CpuScope() { slot_ += (cpuMs(clock_) - start_) / 1e3; }
  CpuScope(const CpuScope&) = delete;
  CpuScope& operator=(const CpuScope&) = delete;

 private:
  static double cpuMs(clockid_t clock) {
    return clock == CLOCK_THREAD_CPUTIME_ID ? threadCpuMs() : processCpuMs();
  }
  double& slot_;
  clockid_t clock_;
  double start_;
};

}  // namespace mapfuse
