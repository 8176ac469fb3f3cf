#pragma once
// Which robots' bodies the server carves out of the other robots' keyframes (`fusion.carve`,
// fusion/body_carve.hpp), and their shape: a simulated scene's robot model on its camera mount,
// else the body the pipeline describes; none when neither is known (real robots are only carved
// when the pipeline says what they look like).
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/fusion/body_carve.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

namespace mapfuse {

struct CarveSetup {
  fusion::BodyCarveParams params;
  std::map<int, fusion::RobotBody> bodies;  ///< by robot id; empty: nothing to carve
};

/// Parses `fusion.carve` (ConfigError naming the position when wrong) and finds the bodies.
CarveSetup carveSetup(const Config& cfg, const PipelineSpec& spec);

/// The server's carve step, between the fusion and the maps: clears every robot's body from the
/// other robots' keyframes (those of `robots` in `images`) at the fused `trajectories`
/// (fusion::carveRobotBodies); `masks` gets the pixels to clear per keyframe. Returns what it did
/// for report.json (`map.carve`).
nlohmann::json carveRobots(const Config& cfg, const PipelineSpec& spec,
                           const fusion::KeyframeImages& images, const std::vector<int>& robots,
                           const fusion::FusionResult& fused,
                           const std::map<int, Trajectory>& trajectories,
                           fusion::CarveMasks& masks);

}  // namespace mapfuse
