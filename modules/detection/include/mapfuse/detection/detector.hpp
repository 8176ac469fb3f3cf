#pragma once
// Detector stage (DESIGN §1.5, interface "detector", paper §III.B): looks for other robots in one
// colour frame and gives a crude relative position from depth.
//
//   DetectionResult r = detector->detect(frame);
//   if (!r.detections.empty()) { const Detection& best = r.detections.front(); ... }
//
// The public call is non-virtual (checks the frame, times the call); plugins implement doDetect().
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"

namespace mapfuse {

struct Detection {
  int x = 0, y = 0, width = 0, height = 0;  ///< box in the colour image, px
  /// Verification score: histogram similarity for haar_histogram (higher is better, compared with
  /// the threshold δ), decision margin for apriltag.
  double score = 0.0;
  /// Robot id when the detector can tell robots apart (apriltag id, per-robot template); -1 when
  /// it only knows "a robot".
  int robot_id = -1;
  /// Centre of the detected robot's body in the camera frame (m), from the depth in the box.
  bool has_position = false;
  Eigen::Vector3d position_camera = Eigen::Vector3d::Zero();
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Identity();  ///< m²
  /// Full pose of the robot's body frame in the camera frame (apriltag only).
  std::optional<Eigen::Isometry3d> T_camera_robot;
};

struct DetectionResult {
  /// Verified detections, best first (haar_histogram keeps at most the best one, as the paper).
  std::vector<Detection> detections;
  std::size_t candidates = 0;  ///< proposals before verification (cascade windows, tag quads)
  std::size_t rejected = 0;    ///< proposals that failed verification
  double ms = 0.0;             ///< time of detect()
  std::string message;         ///< why nothing could be done (no colour image, ...), else ""
};

class Detector {
 public:
  static constexpr const char* kInterfaceName = "detector";
  virtual ~Detector() = default;

  /// Never throws for per-frame problems (empty colour: an empty result with a message); throws
  /// InputError for invalid intrinsics.
  DetectionResult detect(const Frame& frame) const;

 protected:
  virtual DetectionResult doDetect(const Frame& frame) const = 0;
};

}  // namespace mapfuse
