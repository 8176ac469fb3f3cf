#include "mapfuse/core/timing.hpp"

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <numeric>

#include "mapfuse/core/stats.hpp"

namespace mapfuse {

double TimingStats::total() const {
  return std::accumulate(samples_.begin(), samples_.end(), 0.0);
}

double TimingStats::percentile(double q) const {
  return samples_.empty() ? 0.0 : mapfuse::percentile(samples_, q);
}

double TimingStats::max() const {
  return samples_.empty() ? 0.0 : *std::max_element(samples_.begin(), samples_.end());
}

namespace {
double clockMs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
}  // namespace

double threadCpuMs() {
  return clockMs(CLOCK_THREAD_CPUTIME_ID);
}
double processCpuMs() {
  return clockMs(CLOCK_PROCESS_CPUTIME_ID);
}

std::size_t peakRssBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::size_t>(usage.ru_maxrss) * 1024;  // Linux reports kilobytes
}

}  // namespace mapfuse
