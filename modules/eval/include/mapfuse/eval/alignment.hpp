#pragma once
// Least-squares alignment of two corresponding point sets (Umeyama, "Least-squares estimation of
// transformation parameters between two point patterns", PAMI 1991; Horn 1987 without scale).
// Used to express an estimated trajectory in the ground truth's frame before computing ATE.
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace mapfuse::eval {

/// How the estimate is brought into the ground truth's frame.
enum class Alignment {
  kNone,  ///< compare as given
  kSE3,   ///< rotation + translation (Horn / Umeyama without scale)
  kSim3,  ///< rotation + translation + scale (Umeyama with scale; monocular estimates)
};

/// "none", "se3", "sim3".
const char* alignmentName(Alignment a);
/// Parses a name above; throws ConfigError listing the valid names.
Alignment alignmentFromName(const std::string& name);

/// x_gt = scale * T_gt_est.linear() * x_est + T_gt_est.translation().
struct SimilarityTransform {
  Eigen::Isometry3d T_gt_est = Eigen::Isometry3d::Identity();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& x_est) const {
    return scale * (T_gt_est.linear() * x_est) + T_gt_est.translation();
  }
  /// A camera-to-world pose of the estimate, expressed in the ground truth's world frame.
  Eigen::Isometry3d apply(const Eigen::Isometry3d& T_est_camera) const;
};

/// The transform minimising sum_i |gt_i - (s R est_i + t)|^2 (s = 1 unless mode is kSim3;
/// identity for kNone). Throws InputError when the sizes differ, fewer than 3 points are given
/// for kSE3/kSim3, or the estimate's points all coincide (kSim3: scale undefined).
SimilarityTransform umeyamaAlignment(const std::vector<Eigen::Vector3d>& est,
                                     const std::vector<Eigen::Vector3d>& gt, Alignment mode);

}  // namespace mapfuse::eval
