#pragma once
// Verifying a link-node candidate (paper §III.C): "compares the received data with that at its
// own nodes until matching one of them". One own keyframe and one received keyframe are
// registered with the robot's own chain (keypoints + RANSAC, then the refiner seeded with the
// keypoint estimate and its inliers) and the result passes the links' registration gate.
// Which pairs to try and which accepted pair to keep is the caller's (the robot runner's).
#include <cstddef>
#include <functional>
#include <string>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/registration/feature_set.hpp"
#include "mapfuse/registration/gate.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse::fusion {

struct LinkVerification {
  GateVerdict verdict = GateVerdict::kTooFewInliers;
  std::string reason;       ///< "verified", or why not, in words (report.json link attempts)
  std::size_t inliers = 0;  ///< keypoint RANSAC inliers
  double fitness = 0.0;     ///< refiner fitness (0 when the keypoints failed)
  double rmse_m = 0.0;      ///< refiner inlier RMSE
  Eigen::Isometry3d T_own_peer = Eigen::Isometry3d::Identity();  ///< when accepted
  Matrix6d information = Matrix6d::Identity();                   ///< when accepted
  bool accepted() const { return verdict == GateVerdict::kAccepted; }
};

class LinkVerifier {
 public:
  /// The stages are borrowed and must outlive the verifier.
  LinkVerifier(const KeypointRegistration& keypoints, const Refiner& refiner,
               const RegistrationGate& gate);

  /// A refiner frame prepared on first use (preparing one costs a cloud).
  using FrameSource = std::function<const RefinerFrame&()>;

  /// Registers the peer's keyframe (source) against an own keyframe (target). The refiner
  /// frames are asked for only when the keypoints pass.
  LinkVerification verify(const FeatureSet& own_features, const FrameSource& own_frame,
                          const FeatureSet& peer_features, const FrameSource& peer_frame) const;

  const RegistrationGate& gate() const { return gate_; }

 private:
  const KeypointRegistration& keypoints_;
  const Refiner& refiner_;
  RegistrationGate gate_;
};

}  // namespace mapfuse::fusion
