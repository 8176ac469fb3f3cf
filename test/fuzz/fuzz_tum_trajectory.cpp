// TUM trajectories (io::readTumTrajectory, "timestamp tx ty tz qx qy qz qw" lines) and the pose
// lookup the TUM grabber does on them (io::poseAtTime).
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/io/tum.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  const std::string path = fuzz::writeScratch("groundtruth.txt", fuzz::asText(data, size));
  fuzz::expectOnlyTypedErrors([&] {
    Trajectory t = io::readTumTrajectory(path);
    std::sort(t.begin(), t.end(), [](const StampedPose& a, const StampedPose& b) {
      return a.timestamp_s < b.timestamp_s;
    });
    for (const auto& p : t) {
      (void)io::poseAtTime(t, p.timestamp_s + 0.005, 0.1, 0.02);
      (void)io::poseAtTime(t, p.timestamp_s - 0.005, 0.1, 0.02);
    }
    // What was read must write back (the program writes trajectories it read).
    (void)io::formatTumTrajectory(t);
  });
  return 0;
}
