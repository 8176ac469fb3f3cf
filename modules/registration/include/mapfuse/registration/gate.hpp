#pragma once
// The one rule that accepts a registration, whoever registers: tracking and loop closures in a
// robot's graph, its dense pass, the links between robots and the server's dense refinement.
// A registration is accepted when
//   1. the keypoint stage (where there is one) found at least min_inliers RANSAC inliers,
//   2. the refiner's result is usable (kOk; kNotConverged too where accept_not_converged),
//   3. it overlaps: fitness >= min_fitness and inlier RMSE <= max_rmse_m,
//   4. it agrees with the guess it started from: the correction guess^-1 * T moves by at most
//      max_correction_m and turns by at most max_correction_deg (a refiner that slid to another
//      surface moves far from a good keypoint or pose-graph guess).
// Each stage has its own gate (its own YAML section with its own defaults).
#include <limits>
#include <string>

#include <Eigen/Geometry>

#include "mapfuse/registration/result.hpp"

namespace mapfuse {

struct RegistrationGate {
  int min_inliers = 0;  ///< keypoint RANSAC inliers at least (0 where there is no keypoint stage)
  double min_fitness = 0.0;  ///< refiner inliers / source points at least
  double max_rmse_m = std::numeric_limits<double>::infinity();  ///< refiner inlier RMSE at most
  double max_correction_m = std::numeric_limits<double>::infinity();    ///< refined vs guess
  double max_correction_deg = std::numeric_limits<double>::infinity();  ///< refined vs guess
  /// A refinement that hit its iteration limit still counts when it passes the other tests
  /// (a robot's own tracking and loops); links and the server's refinement want kOk. Set by the
  /// stage, not a YAML key.
  bool accept_not_converged = false;

  template <class V>
  void visit(V& v) {
    v.param("min_inliers", min_inliers, "", "keypoint RANSAC inliers at least");
    v.param("min_fitness", min_fitness, "", "refiner fitness (inlier share) at least");
    v.param("max_rmse_m", max_rmse_m, "m", "refiner inlier RMSE at most");
    v.param("max_correction_m", max_correction_m, "m",
            "the refined transform moves the guess it started from by at most this ...");
    v.param("max_correction_deg", max_correction_deg, "deg", "... and turns it by at most this");
  }
  /// "" or what is wrong, e.g. "min_fitness must be in 0..1".
  std::string validate() const;
};

enum class GateVerdict {
  kAccepted,
  kTooFewInliers,    ///< the keypoint stage failed or found fewer than min_inliers inliers
  kRefinerFailed,    ///< the refiner's status is not usable
  kLowOverlap,       ///< fitness or RMSE out of bounds
  kLargeCorrection,  ///< the refined transform is too far from the guess
};

struct GateCheck {
  GateVerdict verdict = GateVerdict::kAccepted;
  double correction_m = 0.0;  ///< of the refined transform from the guess (when compared)
  double correction_deg = 0.0;
  bool accepted() const { return verdict == GateVerdict::kAccepted; }
};

/// Step 1: the keypoint result `kp` (its status and inliers).
GateCheck checkKeypoints(const RegistrationResult& kp, const RegistrationGate& gate);

/// Steps 2-3: the refined result alone (a guess it need not agree with, e.g. a motion model).
GateCheck checkOverlap(const RegistrationResult& refined, const RegistrationGate& gate);

/// Steps 2-4: the refined result and the guess it started from.
GateCheck verifyRefinement(const Eigen::Isometry3d& guess, const RegistrationResult& refined,
                           const RegistrationGate& gate);

}  // namespace mapfuse
