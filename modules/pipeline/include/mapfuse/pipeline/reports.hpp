#pragma once
// report.json sections shared by every runner, so that they cannot drift apart.
#include <nlohmann/json.hpp>

#include "mapfuse/eval/report.hpp"
#include "mapfuse/graph/graph_builder.hpp"

namespace mapfuse {

/// A robot's SLAM statistics (report.json robots[].slam).
inline nlohmann::json slamReport(const SlamStats& s) {
  nlohmann::json j{{"frames", s.frames},
                   {"tracked", s.tracked},
                   {"keyframes", s.keyframes},
                   {"loop_closures_proposed", s.loop_closures_proposed},
                   {"loop_closures_accepted", s.loop_closures_accepted},
                   {"loop_closures_removed", s.loop_closures_removed},
                   {"dense_edges_proposed", s.dense_edges_proposed},
                   {"dense_edges_accepted", s.dense_edges_accepted},
                   {"dense_edges_removed", s.dense_edges_removed},
                   {"tracking_failures", s.tracking_failures},
                   {"relocalisations", s.relocalisations},
                   {"lost", s.lost},
                   {"skipped", s.skipped},
                   {"optimizations", s.optimizations},
                   {"refiner_frames_dropped", s.refiner_frames_dropped},
                   {"refiner_frames_reloaded", s.refiner_frames_reloaded},
                   {"reasons", s.reasons}};
  j["timing_ms"] = eval::timingToJson(s.times);
  return j;
}

}  // namespace mapfuse
