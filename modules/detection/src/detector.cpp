#include "mapfuse/detection/detector.hpp"

#include <chrono>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse {

DetectionResult Detector::detect(const Frame& frame) const {
  if (const std::string why = frame.intrinsics.validate(); !why.empty())
    throw InputError("detector: " + frame.source + ": " + why);
  const auto start = std::chrono::steady_clock::now();
  DetectionResult r;
  if (frame.color.empty()) {
    r.message = "no colour image";
  } else {
    r = doDetect(frame);
  }
  r.ms = msSince(start);
  return r;
}

}  // namespace mapfuse
