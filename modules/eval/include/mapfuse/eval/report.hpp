#pragma once
// Pieces of report.json that every runner needs (timing, memory) and its atomic write. Generic on
// purpose: the pipeline runner decides what goes into the report and composes these pieces.
#include <string>

#include <Eigen/Core>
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

/// x_reference = T · x_estimate from an argument that is either a JSON file holding `T_gt_est`
/// where `mapfuse run` (accuracy.group1.ate_joint, robots[0].ate) or `mapfuse eval ate --json`
/// (transform) put it, or 16 numbers (row-major, separated by spaces or commas). `what` names the
/// argument in errors (e.g. "--map-transform"). Throws InputError for a file without it or a
/// matrix that is not finite or has a last row other than 0 0 0 1, ConfigError for text that is
/// neither a file nor numbers.
Eigen::Matrix4d readTransformArg(const std::string& arg, const std::string& what);

}  // namespace mapfuse::eval
