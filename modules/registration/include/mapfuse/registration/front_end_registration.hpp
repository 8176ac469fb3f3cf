#pragma once
// The keypoint plugins built on the shared front-end (orb, sift, akaze): each extracts its own
// keypoints and descriptors; matching, RANSAC and the refit on the inliers are the front-end's,
// configured by the plugin's Params::frontend (keypoint_common.hpp).
#include <optional>
#include <utility>

#include "mapfuse/registration/keypoint_common.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"

namespace mapfuse::registration {

/// The front-end's matching of two feature sets: descriptor matching, RANSAC, refit.
RegistrationResult matchWithFrontEnd(const FeatureSet& target, const FeatureSet& source,
                                     const std::optional<Eigen::Isometry3d>& prior,
                                     const KeypointFrontEndParams& params);

/// Base of a front-end plugin: P is its Params, with a `KeypointFrontEndParams frontend`.
template <class P>
class FrontEndRegistration : public KeypointRegistration {
 public:
  using Params = P;
  explicit FrontEndRegistration(Params params) : p_(std::move(params)) {}

 protected:
  RegistrationResult doMatch(const FeatureSet& target, const FeatureSet& source,
                             const std::optional<Eigen::Isometry3d>& prior) const final {
    return matchWithFrontEnd(target, source, prior, p_.frontend);
  }

  Params p_;
};

}  // namespace mapfuse::registration
