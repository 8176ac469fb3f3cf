#pragma once
// Keypoint registration with AKAZE (cv::AKAZE): nonlinear scale space, binary M-LDB descriptors.
#include <string>

#include "mapfuse/registration/keypoint_common.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"

namespace mapfuse::registration {

struct AkazeParams {
  double threshold = 0.001;  ///< detector response threshold (OpenCV's units)
  int octaves = 4;           ///< maximum octave evolution
  int octave_layers = 4;     ///< sublevels per octave
  int max_features = 1000;   ///< best keypoints kept (0 = all)
  KeypointFrontEndParams frontend;

  template <class V>
  void visit(V& v) {
    v.param("threshold", threshold, "", "Detector response threshold (smaller: more keypoints).");
    v.param("octaves", octaves, "", "Maximum octave evolution of the scale space.");
    v.param("octave_layers", octave_layers, "", "Sublevels per octave.");
    v.param("max_features", max_features, "", "Best keypoints kept per frame (0 = all).");
    frontend.visit(v);
  }
  std::string validate() const;
};

class AkazeRegistration final : public KeypointRegistration {
 public:
  using Params = AkazeParams;
  explicit AkazeRegistration(Params params);

 protected:
  FeatureSet doExtract(const Frame& frame) const override;
  RegistrationResult doMatch(const FeatureSet& target, const FeatureSet& source,
                             const std::optional<Eigen::Isometry3d>& prior) const override;

 private:
  Params p_;
};

}  // namespace mapfuse::registration
