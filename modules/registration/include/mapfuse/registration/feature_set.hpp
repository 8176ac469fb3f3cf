#pragma once
// The features of one frame, extracted once and matched many times: the graph builder keeps the
// FeatureSet of each keyframe so a new frame is only detected, never its keyframe again.
// Plain data (no OpenCV types), so it can be stored, copied and sent between threads.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/registration/result.hpp"

namespace mapfuse {

enum class DescriptorKind {
  kBinary,   ///< bit strings compared by Hamming distance (ORB, AKAZE)
  kFloat32,  ///< float vectors compared by L2 distance (SIFT)
};

struct FeatureSet {
  std::string extractor;  ///< registry type that made it ("orb"); match() refuses other types'
  /// kOk, or why this frame cannot be registered (kInvalidInput, kNoDepth, kTooFewFeatures).
  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  DescriptorKind kind = DescriptorKind::kBinary;
  int descriptor_bytes = 0;  ///< bytes per descriptor row

  std::vector<Eigen::Vector2f> pixels;    ///< keypoint in the colour image, px
  std::vector<Eigen::Vector3f> points;    ///< lifted keypoint in the depth camera frame, m
  std::vector<std::uint8_t> descriptors;  ///< size() rows of descriptor_bytes, row-major
  double fx = 0.0, fy = 0.0;  ///< focal lengths of the camera the points are in (depth), px
  std::size_t detected = 0;   ///< keypoints detected before depth lifting
  double extract_ms = 0.0;    ///< time extract() took

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  const std::uint8_t* descriptor(std::size_t i) const {
    return descriptors.data() + i * static_cast<std::size_t>(descriptor_bytes);
  }
};

}  // namespace mapfuse
