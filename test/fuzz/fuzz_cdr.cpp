// The rosbag2 grabber's CDR decoder (modules/io/src/cdr.hpp). Input: one byte choosing the
// message type (image, compressed image, camera info, tf, pose, odometry, header stamp), then the
// CDR message with its encapsulation header. Any input must decode or throw IoError.
#include <cstddef>
#include <cstdint>

#include "../../modules/io/src/cdr.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse::io::detail;
  if (size < 1) return 0;
  const std::uint8_t kind = data[0] % 7;
  const std::uint8_t* msg = data + 1;
  const std::size_t n = size - 1;
  mapfuse::fuzz::expectOnlyTypedErrors([&] {
    switch (kind) {
      case 0:
        (void)cdrImage("sensor_msgs/Image", msg, n, "fuzz");
        break;
      case 1:
        (void)cdrImage("sensor_msgs/CompressedImage", msg, n, "fuzz");
        break;
      case 2:
        (void)cdrCameraInfo(msg, n, "fuzz");
        break;
      case 3:
        (void)cdrTransforms("tf2_msgs/TFMessage", msg, n, "fuzz");
        break;
      case 4:
        (void)cdrTransforms("geometry_msgs/PoseStamped", msg, n, "fuzz");
        break;
      case 5:
        (void)cdrTransforms("nav_msgs/Odometry", msg, n, "fuzz");
        break;
      default:
        (void)cdrHeaderStamp(msg, n, "fuzz");
    }
  });
  return 0;
}
