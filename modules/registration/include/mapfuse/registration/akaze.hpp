#pragma once
// Keypoint registration with AKAZE (cv::AKAZE): nonlinear scale space, binary M-LDB descriptors.
#include <string>

#include "mapfuse/registration/front_end_registration.hpp"
#include "mapfuse/registration/keypoint_common.hpp"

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

class AkazeRegistration final : public FrontEndRegistration<AkazeParams> {
 public:
  using FrontEndRegistration::FrontEndRegistration;

 protected:
  FeatureSet doExtract(const Frame& frame) const override;
};

}  // namespace mapfuse::registration
