#pragma once
// Pieces of report.json that every runner needs (timing, memory) and its atomic write. Generic on
// purpose: the pipeline runner decides what goes into the report and composes these pieces.
#include <string>

#include <nlohmann/json.hpp>

#include "mapfuse/core/timing.hpp"

namespace mapfuse::eval {

/// {"count", "total_ms", "median_ms", "p95_ms", "max_ms"} of one stage.
nlohmann::json timingToJson(const TimingStats& stats);
/// {"<stage>": timingToJson(stats), ...} in stage-name order.
nlohmann::json timingToJson(const StageTimes& times);
/// {"peak_rss_bytes", "peak_rss_mib"} of this process so far.
nlohmann::json peakMemoryJson();

/// Writes `j` pretty-printed (indent spaces, trailing newline) to `path` via a temporary file and a
/// rename, so a reader never sees a half-written report. Throws IoError naming the path.
void writeJsonAtomically(const std::string& path, const nlohmann::json& j, int indent = 2);

}  // namespace mapfuse::eval
