#include "mapfuse/io/grabber.hpp"

namespace mapfuse {

GrabResult Grabber::grab() {
  GrabResult result = doGrab();
  if (result.status == GrabResult::Status::kOk) result.frame.robot_id = robot_id_;
  return result;
}

}  // namespace mapfuse
