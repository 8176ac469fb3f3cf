#pragma once
// What every registration stage returns (STYLE §6, after small_gicp's RegistrationResult): the
// transform plus the diagnostics a caller needs to accept or reject it. Failures are statuses.
#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/registration/reprojection.hpp"

namespace mapfuse {

enum class RegistrationStatus {
  kOk,              ///< T_target_source is usable
  kInvalidInput,    ///< empty images, sizes that disagree, feature sets of another extractor
  kNoDepth,         ///< too few valid depth pixels to lift features or build a cloud
  kTooFewFeatures,  ///< too few keypoints with valid depth (e.g. a texture-less image)
  kTooFewMatches,   ///< descriptor matching left too few correspondences for RANSAC
  kRansacFailed,    ///< no hypothesis gathered min_inliers inliers
  kTooFewPoints,    ///< a refiner found too few points or correspondences
  kNotConverged,    ///< a refiner hit its iteration limit or diverged
};
/// "ok", "invalid_input", "no_depth", "too_few_features", "too_few_matches", "ransac_failed",
/// "too_few_points", "not_converged".
const char* toString(RegistrationStatus status);

/// Wall time of each phase in milliseconds; phases a stage does not have stay 0.
struct PhaseTimes {
  double features_ms = 0.0;     ///< detection, description, lifting to 3D
  double matching_ms = 0.0;     ///< descriptor matching
  double ransac_ms = 0.0;       ///< RANSAC and the least-squares refit
  double preprocess_ms = 0.0;   ///< refiner: clouds, covariances, index images from depth
  double refine_ms = 0.0;       ///< refiner: the iterations
  double information_ms = 0.0;  ///< refiner: information matrix at the solution
  double total_ms() const {
    return features_ms + matching_ms + ransac_ms + preprocess_ms + refine_ms + information_ms;
  }
};

struct RegistrationResult {
  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  /// Maps points from the source camera frame into the target camera frame.
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();

  std::size_t target_features = 0;  ///< keypoints with depth in the target (keypoint stages)
  std::size_t source_features = 0;  ///< keypoints with depth in the source (keypoint stages)
  std::size_t matches = 0;          ///< putative correspondences (descriptor matches / pairs)
  std::size_t inliers = 0;          ///< correspondences within the inlier threshold at the end
  double inlier_rmse_m = 0.0;       ///< RMS distance of the inliers (point-to-point or -plane), m
  /// inliers / matches for keypoint stages; inliers / source points for refiners.
  double fitness = 0.0;
  int iterations = 0;      ///< RANSAC hypotheses or refiner iterations actually run
  bool converged = false;  ///< refiners: the update fell below the tolerance
  /// Information of T_target_source in core's tangent order (translation, rotation; right
  /// perturbation T·Exp(δ), as PoseEdge and edgeResidual use). Zero when not computed.
  Matrix6d information = Matrix6d::Zero();
  PhaseTimes time;
  std::string message;  ///< detail for logs when status is not ok
  /// Keypoint stages: the RANSAC inliers with their noise model, for a refiner that weighs
  /// features too (fast_gicp's feature_weight); empty otherwise.
  FeatureConstraints features;

  bool ok() const { return status == RegistrationStatus::kOk; }
};

}  // namespace mapfuse
