#include "mapfuse/detection/builtins.hpp"

#include "mapfuse/detection/haar_histogram.hpp"
#ifdef MAPFUSE_HAVE_APRILTAG
#include "mapfuse/detection/apriltag_detector.hpp"
#endif

namespace mapfuse::detection {

void registerBuiltins(PluginRegistry& registry) {
  auto& detectors = registry.of<Detector>();
  detectors.add<HaarHistogramDetector>(
      "haar_histogram",
      "Haar cascade proposals verified by grey-histogram similarity (paper III.B), position "
      "from depth");
#ifdef MAPFUSE_HAVE_APRILTAG
  detectors.add<AprilTagDetector>("apriltag",
                                  "AprilTag tag36h11 marker baseline: robot id and 6-DoF pose");
#endif
}

}  // namespace mapfuse::detection
