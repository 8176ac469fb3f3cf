#pragma once
// Internal: what the bag grabbers need from a recording, independent of its format (ROS 1 bag,
// ROS 2 SQLite3 + CDR). Messages come as plain structs holding the fields mapfuse reads.
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/io/image_io.hpp"

namespace mapfuse::io::detail {

/// sensor_msgs/Image, or sensor_msgs/CompressedImage (compressed = true: `encoding` holds the
/// message's `format`, the size fields are 0).
struct BagImage {
  double stamp_s = 0;
  std::string frame_id;
  bool compressed = false;
  std::string encoding;
  std::uint32_t width = 0, height = 0, step = 0;
  bool big_endian = false;
  std::vector<std::uint8_t> data;
};

/// sensor_msgs/CameraInfo (the fields the camera model needs).
struct BagCameraInfo {
  std::uint32_t width = 0, height = 0;
  std::string distortion_model;
  std::vector<double> d;
  double k[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
};

/// One timed transform: a tf edge (T_parent_child), or a PoseStamped / Odometry pose (parent =
/// header.frame_id, child = child_frame_id or "").
struct BagTransform {
  double stamp_s = 0;
  std::string parent, child;
  Eigen::Isometry3d T_parent_child = Eigen::Isometry3d::Identity();
  bool is_static = false;  ///< from /tf_static: valid at every time
};

/// Where an image message is, for reading it later: its header stamp and a reader-specific id.
struct BagImageRef {
  double stamp_s = 0;
  std::size_t id = 0;
};

/// Message type names are normalised to ROS 1 spelling ("sensor_msgs/Image"; ROS 2's
/// "sensor_msgs/msg/Image" becomes that).
class BagReader {
 public:
  virtual ~BagReader() = default;
  /// The file named in every error.
  virtual const std::string& path() const = 0;
  /// topic -> message type, of every topic the recording holds.
  virtual const std::map<std::string, std::string>& topics() const = 0;
  /// Header stamps of the image messages of `topic`, in recording order.
  virtual std::vector<BagImageRef> imageRefs(const std::string& topic) = 0;
  virtual BagImage readImage(const std::string& topic, const BagImageRef& ref) = 0;
  /// The first CameraInfo of `topic`, nullopt when it holds none.
  virtual std::optional<BagCameraInfo> firstCameraInfo(const std::string& topic) = 0;
  /// Every transform of a TFMessage, PoseStamped or Odometry topic.
  virtual std::vector<BagTransform> transforms(const std::string& topic) = 0;
};

/// Colour of an Image (rgb8, bgr8, rgba8, bgra8, mono8) or CompressedImage (JPEG/PNG) message.
/// `source` names the message in errors; IoError on an unknown encoding or a short message.
ColorImage bagColorImage(const BagImage& m, ImageDecoder& decoder, ImageSize expected,
                         const std::string& source);
/// Depth in metres of an Image (16UC1/mono16 raw / units_per_m, 32FC1 metres) or CompressedImage
/// (compressedDepth PNG of 16UC1 or inverse-quantised 32FC1, or a plain 16-bit PNG).
DepthImage bagDepthImage(const BagImage& m, double units_per_m, ImageDecoder& decoder,
                         ImageSize expected, const std::string& source);

/// "sensor_msgs/msg/Image" -> "sensor_msgs/Image".
std::string rosOneTypeName(const std::string& type);

/// Rotation from a ROS quaternion (x, y, z, w), normalised; IoError naming `where` when it is not
/// finite or has zero length.
Eigen::Quaterniond rosQuaternion(double x, double y, double z, double w, const std::string& where);

}  // namespace mapfuse::io::detail
