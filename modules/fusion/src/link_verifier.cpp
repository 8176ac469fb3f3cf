#include "mapfuse/fusion/link_verifier.hpp"

namespace mapfuse::fusion {

LinkVerifier::LinkVerifier(const KeypointRegistration& keypoints, const Refiner& refiner,
                           const RegistrationGate& gate)
    : keypoints_(keypoints), refiner_(refiner), gate_(gate) {}

LinkVerification LinkVerifier::verify(const FeatureSet& own_features, const FrameSource& own_frame,
                                      const FeatureSet& peer_features,
                                      const FrameSource& peer_frame) const {
  LinkVerification v;
  const RegistrationResult kp = keypoints_.match(own_features, peer_features);
  v.inliers = kp.inliers;
  if (!checkKeypoints(kp, gate_).accepted()) {
    v.reason = kp.ok() ? "too few keypoint inliers (" + std::to_string(kp.inliers) + ")"
                       : std::string("keypoints: ") + toString(kp.status);
    return v;
  }
  // The keypoint inliers go along: a refiner with a feature term (fast_gicp feature_weight)
  // weighs them beside the geometry, as in tracking; others ignore them.
  const RefinerFrame& target = own_frame();
  const RefinerFrame& source = peer_frame();
  const RegistrationResult r = refiner_.refine(target, source, kp.T_target_source, kp.features);
  v.fitness = r.fitness;
  v.rmse_m = r.inlier_rmse_m;
  const GateCheck check = verifyRefinement(kp.T_target_source, r, gate_);
  v.verdict = check.verdict;
  switch (check.verdict) {
    case GateVerdict::kRefinerFailed:
      v.reason = std::string("refiner: ") + toString(r.status);
      break;
    case GateVerdict::kLowOverlap:
      v.reason = "refiner fitness " + std::to_string(r.fitness) + ", rmse " +
                 std::to_string(r.inlier_rmse_m) + " m";
      break;
    case GateVerdict::kLargeCorrection:
      v.reason = "refined and keypoint transforms disagree (" + std::to_string(check.correction_m) +
                 " m, " + std::to_string(check.correction_deg) + " deg)";
      break;
    default:
      v.reason = "verified";
      v.T_own_peer = r.T_target_source;
      // A refiner without an information estimate: a fixed, moderate weight.
      v.information =
          r.information.isZero(0.0) ? Matrix6d(Matrix6d::Identity() * 1e3) : r.information;
  }
  return v;
}

}  // namespace mapfuse::fusion
