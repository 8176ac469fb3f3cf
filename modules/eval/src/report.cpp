#include "mapfuse/eval/report.hpp"

#include "mapfuse/core/atomic_file.hpp"

namespace mapfuse::eval {

nlohmann::json timingToJson(const TimingStats& stats) {
  return nlohmann::json{{"count", stats.count()},
                        {"total_ms", stats.total()},
                        {"median_ms", stats.median()},
                        {"p95_ms", stats.percentile(95.0)},
                        {"max_ms", stats.max()}};
}

nlohmann::json timingToJson(const StageTimes& times) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, stats] : times.all()) j[stage] = timingToJson(stats);
  return j;
}

nlohmann::json peakMemoryJson() {
  const std::size_t bytes = peakRssBytes();
  return nlohmann::json{{"peak_rss_bytes", bytes},
                        {"peak_rss_mib", static_cast<double>(bytes) / (1024.0 * 1024.0)}};
}

void writeJsonAtomically(const std::string& path, const nlohmann::json& j, int indent) {
  // NaN/inf are not JSON; nlohmann writes them as null, which readers handle.
  writeFileAtomically(path, j.dump(indent) + "\n");
}

}  // namespace mapfuse::eval
