#include "mapfuse/registration/front_end_registration.hpp"

#include "keypoint_frontend.hpp"

namespace mapfuse::registration {

RegistrationResult matchWithFrontEnd(const FeatureSet& target, const FeatureSet& source,
                                     const std::optional<Eigen::Isometry3d>& prior,
                                     const KeypointFrontEndParams& params) {
  return detail::matchAndEstimate(target, source, prior, params);
}

}  // namespace mapfuse::registration
