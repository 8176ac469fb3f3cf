#pragma once
// Grabbers `rosbag` (ROS 1 .bag) and `rosbag2` (ROS 2 bag folder, SQLite3 storage, CDR): RGB-D
// recordings as they come off a robot (docs/formats.md, "ROS bags").
//   colour   sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8, mono8) or sensor_msgs/CompressedImage
//            (JPEG/PNG)
//   depth    sensor_msgs/Image (16UC1/mono16 in depth units, 1000 per metre by ROS convention;
//            32FC1 in metres, NaN = none) or CompressedImage ("compressedDepth" PNG, or PNG)
//   intrinsics  sensor_msgs/CameraInfo (the first message of the info topics), `camera: custom`
//            or `camera: file`; lens distortion is removed at the grabber (camera_model.hpp), so
//            frames are undistorted pinhole images with the CameraInfo's K
//   registration (optional)  depth recorded by its own camera is reprojected into the colour
//            camera with the extrinsic `registration.T_color_depth` (depth_registration.hpp);
//            the frames then carry the colour camera's K for both images
//   ground truth (optional)  geometry_msgs/PoseStamped, nav_msgs/Odometry (the pose of the
//            camera), or tf2_msgs/TFMessage (/tf, /tf_static): the transform from gt_parent_frame
//            to gt_child_frame (default: the colour image's frame_id), composed along the tf tree
//            and interpolated per edge.
// Depth is the master, as for TUM folders: each depth image is paired with the nearest unused
// colour image within max_time_diff_s by header stamp, and the frame carries the depth stamp plus
// clock_offset_s (ground truth is looked up at the
// recording's own stamp). The defaults are the TUM RGB-D benchmark's bag layout, so its .bag files
// run as they are (pipelines/slam_tum_bag.yaml). ROS headers stay inside src/: without Debian's ROS
// 1 libraries the `rosbag` grabber throws UnavailableError; `rosbag2` needs only SQLite.
#include <memory>
#include <optional>
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/io/depth_registration.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/grabber_params.hpp"

namespace mapfuse::io {

enum class BagCamera { kCameraInfo, kCustom, kFile };

struct BagParams {
  std::string path;
  FrameRange range;
  std::string color_topic = "/camera/rgb/image_color";
  std::string depth_topic = "/camera/depth/image";
  std::string color_info_topic = "/camera/rgb/camera_info";
  std::string depth_info_topic = "/camera/depth/camera_info";
  BagCamera camera = BagCamera::kCameraInfo;
  PinholeParams custom;     ///< used only with camera: custom
  std::string camera_file;  ///< used only with camera: file
  bool undistort = true;
  double max_time_diff_s = 0.02;
  double depth_units_per_m = 1000.0;
  std::string gt_topic;  ///< "" = no ground truth
  std::string gt_parent_frame = "world";
  std::string gt_child_frame;  ///< "" = the colour (else depth) image's frame_id
  double gt_max_gap_s = 0.1;
  bool load_color = true;
  double clock_offset_s = 0.0;
  DepthRegistrationParams registration;

  template <class V>
  void visit(V& v) {
    v.param("path", path, "", "The recording: a ROS 1 .bag file, or a ROS 2 bag folder / .db3.");
    range.visit(v);
    v.param("color_topic", color_topic, "", "sensor_msgs/Image or CompressedImage topic.");
    v.param("depth_topic", depth_topic, "", "sensor_msgs/Image or CompressedImage depth topic.");
    v.param("color_info_topic", color_info_topic, "",
            "sensor_msgs/CameraInfo of the colour camera ('' or absent: the depth camera's).");
    v.param("depth_info_topic", depth_info_topic, "",
            "sensor_msgs/CameraInfo of the depth camera ('' or absent: the colour camera's).");
    v.choice("camera", camera,
             EnumTable<BagCamera>{{"camera_info", BagCamera::kCameraInfo},
                                  {"custom", BagCamera::kCustom},
                                  {"file", BagCamera::kFile}},
             "Intrinsics and distortion from the CameraInfo topics; 'custom' (fx, fy, cx, cy, "
             "width, height; no distortion); 'file' (camera_file).");
    custom.visit(v);
    v.param("camera_file", camera_file, "",
            "camera: file: a ROS camera-info .yaml or Open3D camera_intrinsic.json (both images).");
    v.param("undistort", undistort, "",
            "Remove the lens distortion (radtan/plumb_bob, equidistant) from the images.");
    v.param("max_time_diff_s", max_time_diff_s, "s",
            "Largest colour/depth (and ground-truth) header stamp difference accepted.");
    v.param("depth_units_per_m", depth_units_per_m, "1/m",
            "Units per metre of 16-bit depth (ROS: millimetres); 32FC1 is in metres.");
    v.param("gt_topic", gt_topic, "",
            "Ground truth: PoseStamped, Odometry or tf topic ('/tf'); '' for none.");
    v.param("gt_parent_frame", gt_parent_frame, "", "tf ground truth: the world frame.");
    v.param("gt_child_frame", gt_child_frame, "",
            "tf ground truth: the camera frame; '' for the colour image's frame_id.");
    v.param("gt_max_gap_s", gt_max_gap_s, "s",
            "Interpolate ground truth between samples at most this far apart.");
    v.param("load_color", load_color, "", "Decode the colour images (false: depth only).");
    v.param("clock_offset_s", clock_offset_s, "s",
            "Added to every frame's stamp: puts robots recorded on separate clocks on one clock "
            "(robots exchange data by time).");
    v.section("registration", registration,
              "Depth-to-colour registration (depth camera K from depth_info_topic, colour K from "
              "color_info_topic)");
  }
  std::string validate() const;
};

namespace detail {
class BagReader;
struct BagIndex;
}  // namespace detail

/// The grabber both bag formats share; a format only supplies its reader.
class BagGrabber : public Grabber {
 public:
  using Params = BagParams;
  ~BagGrabber() override;

  const Intrinsics& intrinsics() const;
  bool hasGroundTruth() const;

 protected:
  BagGrabber(Params params, std::unique_ptr<detail::BagReader> reader, const char* format);
  GrabResult doGrab() override;
  std::optional<std::size_t> doSize() const override;
  std::string doDescribe() const override;

 private:
  Params p_;
  std::string format_;
  std::unique_ptr<detail::BagReader> reader_;
  std::unique_ptr<detail::BagIndex> index_;
  std::size_t next_ = 0;
};

/// True when this build reads ROS 1 bags (Debian's librosbag-storage-dev was found).
bool rosbagAvailable();

class RosbagGrabber final : public BagGrabber {
 public:
  /// Opens and indexes the bag. Throws IoError (file missing, truncated, no such topic, bad
  /// message) naming the file and topic, or UnavailableError without ROS 1 support.
  explicit RosbagGrabber(Params params);
};

class Rosbag2Grabber final : public BagGrabber {
 public:
  /// Opens a ROS 2 bag folder (metadata.yaml + .db3) or a .db3 file. Errors as RosbagGrabber.
  explicit Rosbag2Grabber(Params params);
};

}  // namespace mapfuse::io
