#include "mapfuse/core/timing.hpp"

#include <sys/resource.h>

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

std::size_t peakRssBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::size_t>(usage.ru_maxrss) * 1024;  // Linux reports kilobytes
}

}  // namespace mapfuse
