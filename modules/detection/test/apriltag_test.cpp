// The apriltag plugin on a synthetic view of a robot's tag: the tag36h11 bitmap drawn into a
// 640x480 image through the exact pinhole projection of a known T_camera_robot (2x2 supersampled),
// so the detected id, pose, body centre and box can be checked against that pose.
#include <cmath>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/detection/apriltag_detector.hpp"
#include "mapfuse/detection/builtins.hpp"

namespace mapfuse::detection {
namespace {

/// T_robot_tag written out independently of the plugin: the tag on the robot's back, its x to
/// the viewer's right (-y of the robot), its y down (-z), its z into the tag (+x).
Eigen::Isometry3d robotFromTag(const AprilTagParams& p) {
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(p.tag_x_m, 0, p.tag_z_m);
  return T;
}

/// Camera `distance_m` behind the robot (robot base at the origin, facing +x), 0.45 m high,
/// looking level along +x, then the robot turned by `yaw_rad` about its z axis.
Eigen::Isometry3d cameraFromRobot(double distance_m, double yaw_rad) {
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  T_world_camera.linear().col(0) = -Eigen::Vector3d::UnitY();
  T_world_camera.linear().col(1) = -Eigen::Vector3d::UnitZ();
  T_world_camera.linear().col(2) = Eigen::Vector3d::UnitX();
  T_world_camera.translation() = Eigen::Vector3d(-distance_m, 0.05, 0.45);
  const Eigen::Isometry3d T_world_robot(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  return T_world_camera.inverse() * T_world_robot;
}

Frame tagFrame(int id, const Eigen::Isometry3d& T_camera_robot, const AprilTagParams& p) {
  Frame f;
  f.intrinsics = Intrinsics::kinectV1();
  const Intrinsics& k = f.intrinsics;
  f.color = ColorImage(k.width, k.height);
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* tag = apriltag_to_image(family, id);
  const int cells = tag->width;  // 10: the 8-cell black square and its white border
  const double cell = p.tag_size_m / (cells - 2);
  const Eigen::Isometry3d T_tag_camera = (T_camera_robot * robotFromTag(p)).inverse();
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      double sum = 0;
      for (double dv : {0.25, 0.75})
        for (double du : {0.25, 0.75}) {
          // Ray through the sub-pixel, intersected with the tag plane z = 0 (tag frame).
          const Eigen::Vector3d o = T_tag_camera.translation();
          const Eigen::Vector3d d =
              T_tag_camera.linear() *
              Eigen::Vector3d((u + du - 0.5 - k.cx) / k.fx, (v + dv - 0.5 - k.cy) / k.fy, 1.0);
          const Eigen::Vector3d x = o - o.z() / d.z() * d;
          const int col = static_cast<int>(std::floor(x.x() / cell + cells / 2.0));
          const int row = static_cast<int>(std::floor(x.y() / cell + cells / 2.0));
          const bool on = col >= 0 && col < cells && row >= 0 && row < cells;
          sum += on ? tag->buf[row * tag->stride + col] : 90 + 40 * ((u / 23 + v / 31) % 2);
        }
      for (int c = 0; c < 3; ++c) f.color.row(v)[3 * u + c] = static_cast<std::uint8_t>(sum / 4);
    }
  image_u8_destroy(tag);
  tag36h11_destroy(family);
  return f;
}

double angleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

TEST(AprilTag, RecoversRobotIdPoseAndBodyCentre) {
  const AprilTagParams p;
  const AprilTagDetector detector(p);
  for (const auto& [distance, yaw] : {std::pair{1.2, 0.0}, {2.0, 0.35}, {3.0, -0.3}}) {
    SCOPED_TRACE("distance " + std::to_string(distance) + " yaw " + std::to_string(yaw));
    const Eigen::Isometry3d T_camera_robot = cameraFromRobot(distance, yaw);
    const Frame f = tagFrame(7, T_camera_robot, p);
    const DetectionResult r = detector.detect(f);
    ASSERT_EQ(r.detections.size(), 1u) << r.message;
    const Detection& d = r.detections[0];
    EXPECT_EQ(d.robot_id, 7);
    ASSERT_TRUE(d.T_camera_robot.has_value());
    EXPECT_LT((d.T_camera_robot->translation() - T_camera_robot.translation()).norm(),
              0.01 * distance * distance + 0.01);
    EXPECT_LT(angleDeg(d.T_camera_robot->linear(), T_camera_robot.linear()), 3.0);
    ASSERT_TRUE(d.has_position);
    const Eigen::Vector3d centre = T_camera_robot * Eigen::Vector3d(0, 0, p.body_centre_z_m);
    EXPECT_LT((d.position_camera - centre).norm(), 0.01 * distance * distance + 0.01);
    // The box holds the projected body centre and is about as tall as the robot.
    const Eigen::Vector2d c = f.intrinsics.project(centre);
    EXPECT_GE(c.x(), d.x);
    EXPECT_LE(c.x(), d.x + d.width);
    EXPECT_GE(c.y(), d.y);
    EXPECT_LE(c.y(), d.y + d.height);
    EXPECT_NEAR(d.height, f.intrinsics.fy * p.body_height_m / centre.z(), 0.25 * d.height);
    EXPECT_GT(d.position_covariance.trace(), 0.0);
  }
}

TEST(AprilTag, NothingWithoutATag) {
  const AprilTagDetector detector(AprilTagParams{});
  // The robot turned away: its tag faces the other way and the view is background only.
  const Frame f = tagFrame(3, cameraFromRobot(2.0, M_PI), AprilTagParams{});
  EXPECT_TRUE(detector.detect(f).detections.empty());
  Frame empty;
  empty.intrinsics = Intrinsics::kinectV1();
  EXPECT_FALSE(detector.detect(empty).message.empty());
}

TEST(AprilTag, RegisteredWithValidatedParams) {
  PluginRegistry registry;
  registerBuiltins(registry);
  auto& detectors = registry.of<Detector>();
  ASSERT_TRUE(detectors.has("apriltag"));
  const Config ok = Config::fromString("{type: apriltag, params: {tag_size_m: 0.1}}");
  EXPECT_NE(detectors.create(ok, parseStageSpec(ok, ok.root(), "detector")), nullptr);
  const Config bad = Config::fromString("{type: apriltag, params: {max_hamming: 3}}");
  EXPECT_THROW(detectors.create(bad, parseStageSpec(bad, bad.root(), "detector")), ConfigError);
}

}  // namespace
}  // namespace mapfuse::detection
