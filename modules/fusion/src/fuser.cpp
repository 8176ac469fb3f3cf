#include "mapfuse/fusion/fuser.hpp"

#include <chrono>
#include <set>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse::fusion {

const RobotGroup* FusionResult::groupOf(int robot) const {
  for (const auto& g : groups)
    for (int r : g.robots)
      if (r == robot) return &g;
  return nullptr;
}

bool FusionResult::merged(int a, int b) const {
  const RobotGroup* g = groupOf(a);
  return g != nullptr && g == groupOf(b);
}

void Fuser::setOptimizer(std::unique_ptr<graph::Optimizer> optimizer) {
  if (!optimizer) throw ConfigError("fuser: the optimizer must not be null");
  optimizer_ = std::move(optimizer);
}

void Fuser::setRefiner(std::unique_ptr<Refiner> refiner) {
  if (!refiner) throw ConfigError("fuser: the refiner must not be null");
  refiner_ = std::move(refiner);
}

FusionResult Fuser::fuse(const std::vector<RobotMap>& robots, const FusionPrior& prior,
                         const KeyframeImages* images) {
  if (!optimizer_) throw ConfigError("fuser: setOptimizer() must be called before fuse()");
  std::set<int> ids;
  for (const auto& r : robots) {
    if (!ids.insert(r.robot_id).second)
      throw InputError("fuser: robot " + std::to_string(r.robot_id) + " is given twice");
    for (const auto& [id, node] : r.graph.nodes())
      if (id.robot != r.robot_id)
        throw InputError("fuser: robot " + std::to_string(r.robot_id) + "'s graph holds node " +
                         id.str() + " of another robot");
  }
  auto hasNode = [&](const NodeId& id) {
    for (const auto& r : robots)
      if (r.robot_id == id.robot) return r.graph.hasNode(id);
    return false;
  };
  for (const auto& r : robots)
    for (const auto& l : r.links) {
      if (l.observer.robot != r.robot_id)
        throw InputError("fuser: robot " + std::to_string(r.robot_id) + " reports link " +
                         l.observer.str() + " -> " + l.observed.str() + " it did not observe");
      if (!hasNode(l.observer) || !hasNode(l.observed))
        throw InputError("fuser: link " + l.observer.str() + " -> " + l.observed.str() +
                         " refers to a node no robot has");
      if (!isValidPose(l.T_observer_observed))
        throw InputError("fuser: link " + l.observer.str() + " -> " + l.observed.str() +
                         " has an invalid transform");
    }
  const auto start = std::chrono::steady_clock::now();
  FusionResult result = doFuse(robots, *optimizer_, prior, images);
  result.times["total"].add(msSince(start));
  return result;
}

}  // namespace mapfuse::fusion
