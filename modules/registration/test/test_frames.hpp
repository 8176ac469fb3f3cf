#pragma once
// Test fixtures of the registration module: 7-Scenes frames read with OpenCV directly (16-bit
// millimetre depth, 0 and 65535 invalid, fx = fy = 585, cx = 320, cy = 240), and an analytic
// scene rendered to depth for exact known motions.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/se3.hpp"

namespace mapfuse::test {

inline Intrinsics sevenScenesIntrinsics() {
  Intrinsics K;
  K.fx = K.fy = 585.0;
  K.cx = 320.0;
  K.cy = 240.0;
  return K;
}

inline Frame loadSevenScenes(const std::filesystem::path& dir, int index) {
  char stem[32];
  std::snprintf(stem, sizeof(stem), "frame-%06d", index);
  const std::string base = (dir / stem).string();
  const cv::Mat bgr = cv::imread(base + ".color.jpg", cv::IMREAD_COLOR);
  const cv::Mat mm = cv::imread(base + ".depth.png", cv::IMREAD_UNCHANGED);
  Frame f;
  f.sequence = index;
  f.source = base;
  f.intrinsics = sevenScenesIntrinsics();
  if (bgr.empty() || mm.empty() || mm.type() != CV_16UC1) return f;
  f.color = ColorImage(bgr.cols, bgr.rows);
  for (int v = 0; v < bgr.rows; ++v)
    for (int u = 0; u < bgr.cols; ++u) {
      const auto& px = bgr.at<cv::Vec3b>(v, u);
      f.color.at(u, v, 0) = px[2];
      f.color.at(u, v, 1) = px[1];
      f.color.at(u, v, 2) = px[0];
    }
  f.depth = DepthImage(mm.cols, mm.rows);
  for (int v = 0; v < mm.rows; ++v)
    for (int u = 0; u < mm.cols; ++u) {
      const std::uint16_t d = mm.at<std::uint16_t>(v, u);
      f.depth.at(u, v) = (d == 0 || d == 65535) ? 0.f : static_cast<float>(d) * 1e-3f;
    }
  std::ifstream pose(base + ".pose.txt");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) pose >> M(r, c);
  if (pose) f.T_world_camera_gt = orthonormalized(Eigen::Isometry3d(M));
  return f;
}

/// Ground truth T_target_source = T_w_target^-1 · T_w_source.
inline Eigen::Isometry3d relativeGroundTruth(const Frame& target, const Frame& source) {
  return target.T_world_camera_gt->inverse() * *source.T_world_camera_gt;
}

/// Translation (m) and rotation (deg) of A^-1 B.
inline std::pair<double, double> poseError(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  const Eigen::Isometry3d E = A.inverse() * B;
  return {E.translation().norm(), rotationAngle(E) * 180.0 / M_PI};
}

/// Depth of a room corner (floor, back and side walls, a slanted panel, a ball) seen from a camera
/// at T_scene_camera; the scene frame is the identity camera's. Exact, noise-free.
inline Frame renderSyntheticDepth(const Eigen::Isometry3d& T_scene_camera) {
  Frame f;
  f.intrinsics = Intrinsics::kinectV1();
  f.source = "synthetic";
  f.depth = DepthImage(640, 480);
  f.color = ColorImage(640, 480, 128);
  struct Plane {
    Eigen::Vector3d n;
    double d;
  };  // n·x = d
  // Offsets off the 2 cm voxel lattice, so no surface lies exactly on a voxel boundary.
  const Plane planes[] = {{{0, 0, 1}, 3.013},  {{0, 1, 0}, 1.007},
                          {{1, 0, 0}, -1.603}, {{1, 0, 0}, 1.709},
                          {{0, -1, 0}, 1.211}, {Eigen::Vector3d(1, 0, 1).normalized(), 2.2}};
  const Eigen::Vector3d ball(0.3, 0.3, 2.0);
  const double radius = 0.35;
  const Eigen::Matrix3d R = T_scene_camera.linear();
  const Eigen::Vector3d o = T_scene_camera.translation();
  const Intrinsics& K = f.intrinsics;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      // Ray with unit z in the camera: its parameter is the depth.
      const Eigen::Vector3d d = R * Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      double best = 1e9;
      for (const auto& pl : planes) {
        const double den = pl.n.dot(d);
        if (std::abs(den) < 1e-9) continue;
        const double t = (pl.d - pl.n.dot(o)) / den;
        if (t > 0.1 && t < best) best = t;
      }
      const Eigen::Vector3d oc = o - ball;
      const double b = oc.dot(d), a = d.squaredNorm(), c = oc.squaredNorm() - radius * radius;
      const double disc = b * b - a * c;
      if (disc > 0) {
        const double t = (-b - std::sqrt(disc)) / a;
        if (t > 0.1 && t < best) best = t;
      }
      f.depth.at(u, v) = best < 6.0 ? static_cast<float>(best) : 0.f;
    }
  return f;
}

}  // namespace mapfuse::test
