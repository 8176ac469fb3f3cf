#include "mapfuse/registration/gate.hpp"

#include <cmath>

#include "mapfuse/core/se3.hpp"

namespace mapfuse {

std::string RegistrationGate::validate() const {
  if (min_inliers < 0) return "min_inliers must be >= 0";
  if (!(min_fitness >= 0 && min_fitness <= 1)) return "min_fitness must be in 0..1";
  if (!(max_rmse_m > 0)) return "max_rmse_m must be > 0";
  if (!(max_correction_m > 0 && max_correction_deg > 0))
    return "max_correction_m and max_correction_deg must be > 0";
  return "";
}

GateCheck checkKeypoints(const RegistrationResult& kp, const RegistrationGate& gate) {
  GateCheck c;
  if (!kp.ok() || static_cast<int>(kp.inliers) < gate.min_inliers)
    c.verdict = GateVerdict::kTooFewInliers;
  return c;
}

GateCheck checkOverlap(const RegistrationResult& refined, const RegistrationGate& gate) {
  GateCheck c;
  const bool usable = refined.ok() || (gate.accept_not_converged &&
                                       refined.status == RegistrationStatus::kNotConverged);
  if (!usable)
    c.verdict = GateVerdict::kRefinerFailed;
  else if (refined.fitness < gate.min_fitness || refined.inlier_rmse_m > gate.max_rmse_m)
    c.verdict = GateVerdict::kLowOverlap;
  return c;
}

GateCheck verifyRefinement(const Eigen::Isometry3d& guess, const RegistrationResult& refined,
                           const RegistrationGate& gate) {
  GateCheck c = checkOverlap(refined, gate);
  const Eigen::Isometry3d correction = guess.inverse() * refined.T_target_source;
  c.correction_m = correction.translation().norm();
  c.correction_deg = rotationAngle(correction) * (180.0 / M_PI);
  if (c.accepted() &&
      (c.correction_m > gate.max_correction_m || c.correction_deg > gate.max_correction_deg))
    c.verdict = GateVerdict::kLargeCorrection;
  return c;
}

}  // namespace mapfuse
