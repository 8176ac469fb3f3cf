#pragma once
// Per-stage timing statistics (median / 95th percentile) for report.json, and msSince().
#include <chrono>
#include <map>
#include <string>
#include <vector>

namespace mapfuse {

class TimingStats {
 public:
  void add(double ms) { samples_.push_back(ms); }
  std::size_t count() const { return samples_.size(); }
  double total() const;
  double median() const { return percentile(50.0); }
  /// Linear-interpolated percentile (mapfuse::percentile), q in [0, 100]; 0 when empty.
  double percentile(double q) const;
  double max() const;

 private:
  std::vector<double> samples_;
};

/// Named timing statistics, e.g. {"depth_decode", "cloud_creation", "voxel_insert"}.
class StageTimes {
 public:
  TimingStats& operator[](const std::string& stage) { return stats_[stage]; }
  const std::map<std::string, TimingStats>& all() const { return stats_; }

 private:
  std::map<std::string, TimingStats> stats_;
};

/// Milliseconds of the steady clock since `start`.
inline double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

/// Adds the elapsed milliseconds to `stats` when it goes out of scope.
class ScopedTimer {
 public:
  explicit ScopedTimer(TimingStats& stats)
      : stats_(stats), start_(std::chrono::steady_clock::now()) {}
  ~ScopedTimer() { stats_.add(elapsedMs()); }
  double elapsedMs() const { return msSince(start_); }

 private:
  TimingStats& stats_;
  std::chrono::steady_clock::time_point start_;
};

/// CPU time of the calling thread, ms (a figure a loaded machine does not inflate).
double threadCpuMs();
/// CPU time of the whole process (every thread), ms.
double processCpuMs();

/// Peak resident set size of this process in bytes (getrusage).
std::size_t peakRssBytes();

}  // namespace mapfuse
