// The public, non-virtual calls of GraphBuilder: checks around the protected implementations.
#include "mapfuse/graph/graph_builder.hpp"

#include "mapfuse/core/error.hpp"

namespace mapfuse {

const char* toString(TrackResult::Status status) {
  switch (status) {
    case TrackResult::Status::kTracked:
      return "tracked";
    case TrackResult::Status::kNewKeyframe:
      return "new_keyframe";
    case TrackResult::Status::kLost:
      return "lost";
    case TrackResult::Status::kRelocalised:
      return "relocalised";
    case TrackResult::Status::kSkipped:
      return "skipped";
  }
  return "unknown";
}

void GraphBuilder::setStages(std::unique_ptr<KeypointRegistration> keypoints,
                             std::unique_ptr<Refiner> refiner,
                             std::unique_ptr<graph::Optimizer> optimizer) {
  if (started_)
    throw ConfigError("graph_builder: setStages() must be called before the first frame");
  if (!keypoints || !refiner || !optimizer)
    throw ConfigError(std::string("graph_builder: setStages() needs all three stages; missing ") +
                      (!keypoints ? "keypoint_registration"
                       : !refiner ? "refiner"
                                  : "optimizer"));
  doSetStages(std::move(keypoints), std::move(refiner), std::move(optimizer));
  stages_set_ = true;
}

void GraphBuilder::setRobotId(int robot_id) {
  if (started_)
    throw ConfigError("graph_builder: setRobotId() must be called before the first frame");
  robot_id_ = robot_id;
}

TrackResult GraphBuilder::addFrame(const Frame& frame) {
  if (!stages_set_)
    throw ConfigError(
        "graph_builder: call setStages(keypoints, refiner, optimizer) before addFrame()");
  if (const std::string bad = frame.intrinsics.validate(); !bad.empty())
    throw InputError("graph_builder: frame " + std::to_string(frame.sequence) + " of '" +
                     frame.source + "' has invalid intrinsics: " + bad);
  started_ = true;
  return doAddFrame(frame);
}

void GraphBuilder::finish() {
  if (!stages_set_) return;  // nothing was built
  doFinish();
}

}  // namespace mapfuse
