#include "mapfuse/io/grabber.hpp"

namespace mapfuse {

GrabResult Grabber::grab() {
  GrabResult result;
  {
    ScopedTimer t(times_["grab"]);  // whole call: file reads, decoding, ground truth
    result = doGrab();
  }
  if (result.status == GrabResult::Status::kOk) result.frame.robot_id = robot_id_;
  return result;
}

}  // namespace mapfuse
