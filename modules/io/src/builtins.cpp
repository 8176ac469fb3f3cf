#include "mapfuse/io/builtins.hpp"

#include "mapfuse/io/bag.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/openni2.hpp"
#include "mapfuse/io/redwood.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/io/tum.hpp"

namespace mapfuse {

void Exporter::write(const PointCloudRGB& cloud, const std::string& path) const {
  if (cloud.colors.size() != cloud.points.size() && !cloud.colors.empty())
    throw InputError("cannot write '" + path + "': the cloud has " +
                     std::to_string(cloud.points.size()) + " points but " +
                     std::to_string(cloud.colors.size()) + " colours");
  doWrite(cloud, path);
}

}  // namespace mapfuse

namespace mapfuse::io {

void registerBuiltins(PluginRegistry& registry) {
  auto& grabbers = registry.of<Grabber>();
  grabbers.add<TumGrabber>("tum", "TUM RGB-D folder (rgb.txt/depth.txt, 5000/m, ground truth)");
  grabbers.add<SevenScenesGrabber>("seven_scenes",
                                   "Microsoft 7-Scenes folder (frame-XXXXXX.*, mm, pose.txt)");
  grabbers.add<RedwoodGrabber>("redwood", "Redwood/Open3D folder (color/, depth/, .log)");
  grabbers.add<OpenNI2Grabber>("openni2", "OpenNI2 device or .oni recording");
  grabbers.add<RosbagGrabber>(
      "rosbag", "ROS 1 .bag (Image/CompressedImage, CameraInfo, tf/pose ground truth)");
  grabbers.add<Rosbag2Grabber>("rosbag2", "ROS 2 bag, SQLite3 storage (.db3, CDR), as rosbag");
  auto& exporters = registry.of<Exporter>();
  exporters.add<PlyExporter>("ply", "PLY point cloud (x y z r g b) via pcl::io");
  exporters.add<PcdExporter>("pcd", "PCD point cloud (PointXYZRGB) via pcl::io");
}

}  // namespace mapfuse::io
