// "Up" for a map whose world is its first camera's frame (tilted): a synthetic room, tilted by a
// known rotation, scanned by a hand-held camera sweeping up and down in front of a wall. The
// trajectory's best-fit plane is vertical there (its normal points at the wall, the "top" view
// of old showed that wall face-on); the floor gives the true up.
#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "mapfuse/render/snapshot.hpp"

namespace mapfuse::render {
namespace {

double degreesBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

struct Scan {
  PointCloudRGB map;
  TrajectoryOverlay cameras;
  Eigen::Vector3d true_up;
};

/// A 4 m x 3 m room, 2.5 m high (z up), with a table; the camera at y = 1 sweeps x in [1, 3] and
/// z in [0.6, 2.0], looking at the back wall, pitched 15 deg down, heading +-30 deg, roll +-5 deg.
/// Everything then moved by `T_tilt` (as if the first camera's frame were the world).
Scan tiltedRoomScan(const Eigen::Isometry3d& T_tilt) {
  Scan s;
  auto add = [&](double x, double y, double z) {
    s.map.points.push_back((T_tilt * Eigen::Vector3d(x, y, z)).cast<float>());
    s.map.colors.push_back({128, 128, 128});
  };
  for (double x = 0; x <= 4.0; x += 0.02)
    for (double y = 0; y <= 3.0; y += 0.02) add(x, y, 0.0);  // floor
  for (double x = 0; x <= 4.0; x += 0.02)
    for (double z = 0; z <= 2.5; z += 0.02) add(x, 3.0, z);  // back wall
  for (double y = 0; y <= 3.0; y += 0.02)
    for (double z = 0; z <= 2.5; z += 0.02) add(0.0, y, z), add(4.0, y, z);  // side walls
  for (double x = 1.5; x <= 2.5; x += 0.02)
    for (double y = 2.0; y <= 2.6; y += 0.02) add(x, y, 0.75);  // table top
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> roll(-5.0, 5.0);
  for (int i = 0; i < 200; ++i) {
    const double u = i / 199.0;
    const double x = 1.0 + 2.0 * u, z = 0.6 + 0.7 * (1.0 + std::sin(12.0 * M_PI * u));
    const double yaw = 30.0 * std::sin(4.0 * M_PI * u) * M_PI / 180.0, pitch = 15.0 * M_PI / 180.0;
    const Eigen::Vector3d f(std::sin(yaw) * std::cos(pitch), std::cos(yaw) * std::cos(pitch),
                            -std::sin(pitch));
    const Eigen::Vector3d right = f.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d down = f.cross(right);
    Eigen::Matrix3d R;
    R << right, down, f;
    R = Eigen::AngleAxisd(roll(rng) * M_PI / 180.0, f).toRotationMatrix() * R;
    StampedPose p;
    p.timestamp_s = i / 30.0;
    p.T_world_camera = T_tilt * (Eigen::Translation3d(x, 1.0, z) * Eigen::Isometry3d(R));
    s.cameras.poses.push_back(p);
  }
  s.true_up = T_tilt.linear() * Eigen::Vector3d::UnitZ();
  return s;
}

Eigen::Isometry3d tilt() {
  return Eigen::Translation3d(0.3, -1.2, 2.0) *
         Eigen::AngleAxisd(35.0 * M_PI / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized());
}

TEST(UpAxis, TiltedRoomScannedByAVerticalSweepLooksDownGravity) {
  const Scan s = tiltedRoomScan(tilt());
  const Eigen::Vector3d up = resolveUpAxis(s.map, {s.cameras}, std::nullopt);
  EXPECT_LT(degreesBetween(up, s.true_up), 0.5) << up.transpose();
}

TEST(UpAxis, WithoutAFloorTheCamerasGiveARoughUp) {
  const Scan s = tiltedRoomScan(tilt());
  const Eigen::Vector3d up = resolveUpAxis(PointCloudRGB{}, {s.cameras}, std::nullopt);
  EXPECT_LT(degreesBetween(up, s.true_up), 5.0) << up.transpose();
}

TEST(UpAxis, TheSweepsBestFitPlaneIsVertical) {
  // Why the trajectory's plane alone is not enough here: its normal is horizontal.
  const Scan s = tiltedRoomScan(tilt());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : s.cameras.poses) mean += p.T_world_camera.translation();
  mean /= static_cast<double>(s.cameras.poses.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : s.cameras.poses) {
    const Eigen::Vector3d d = p.T_world_camera.translation() - mean;
    cov += d * d.transpose();
  }
  const Eigen::Vector3d normal =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  EXPECT_GT(degreesBetween(normal, s.true_up), 80.0);
  EXPECT_LT(degreesBetween(normal, s.true_up), 100.0);
}

}  // namespace
}  // namespace mapfuse::render
