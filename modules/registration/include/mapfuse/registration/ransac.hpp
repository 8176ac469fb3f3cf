#pragma once
// RANSAC on 3D-3D correspondences with the closed-form rigid solver of Umeyama (1991, without
// scale; equivalent to Horn 1987). Seeded and deterministic: the same input and seed give the
// same output on every run.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace mapfuse::registration {

/// Least-squares rigid transform T with target[i] ≈ T · source[i] over `subset` (all pairs when
/// empty). Needs 3 non-collinear pairs; returns false (T untouched) when degenerate.
bool alignRigid(const std::vector<Eigen::Vector3d>& target,
                const std::vector<Eigen::Vector3d>& source, const std::vector<int>& subset,
                Eigen::Isometry3d& T_target_source);

struct RansacParams {
  int max_iterations = 300;          ///< hypotheses at most
  double inlier_threshold_m = 0.03;  ///< 3D distance for a correspondence to count as inlier
  int min_inliers = 12;              ///< fewer inliers than this is a failure
  double confidence = 0.999;         ///< stop early once this success probability is reached
  int seed = 1;                      ///< random generator seed (deterministic)
  int refit_rounds = 3;              ///< least-squares refit on inliers, re-scoring each time

  template <class V>
  void visit(V& v) {
    v.param("ransac_iterations", max_iterations, "", "Maximum number of RANSAC hypotheses.");
    v.param("ransac_threshold_m", inlier_threshold_m, "m",
            "3D distance below which a correspondence is an inlier.");
    v.param("min_inliers", min_inliers, "", "Fewer RANSAC inliers than this is a failure.");
    v.param("ransac_confidence", confidence, "",
            "Stop early when a better hypothesis is this unlikely (0..1).");
    v.param("seed", seed, "", "Seed of the RANSAC random generator (same seed, same result).");
    v.param("refit_rounds", refit_rounds, "",
            "Least-squares refits on the inliers after RANSAC (each re-scores the inliers).");
  }
  std::string validate() const;
};

struct RansacOutcome {
  bool ok = false;
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  std::vector<int> inliers;  ///< indices into the correspondence list
  double inlier_rmse_m = 0.0;
  int iterations = 0;  ///< hypotheses drawn
};

/// RANSAC over the pairs (target[i], source[i]); 3-point samples, Umeyama hypotheses, then
/// refit_rounds least-squares refits on the inliers.
RansacOutcome ransacRigid(const std::vector<Eigen::Vector3d>& target,
                          const std::vector<Eigen::Vector3d>& source, const RansacParams& params);

}  // namespace mapfuse::registration
