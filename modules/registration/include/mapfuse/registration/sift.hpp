#pragma once
// Keypoint registration with SIFT (cv::SIFT): float descriptors, slower but more distinctive.
#include <string>

#include "mapfuse/registration/front_end_registration.hpp"
#include "mapfuse/registration/keypoint_common.hpp"

namespace mapfuse::registration {

struct SiftParams {
  int max_features = 1000;           ///< best keypoints kept (0 = all)
  int octave_layers = 3;             ///< layers per octave
  double contrast_threshold = 0.04;  ///< weak-feature filter (OpenCV's units)
  double edge_threshold = 10.0;      ///< edge-like feature filter
  double sigma = 1.6;                ///< Gaussian of octave 0, px
  KeypointFrontEndParams frontend;

  template <class V>
  void visit(V& v) {
    v.param("max_features", max_features, "", "Best keypoints kept per frame (0 = all).");
    v.param("octave_layers", octave_layers, "", "Layers per octave.");
    v.param("contrast_threshold", contrast_threshold, "", "Filters weak features (larger: fewer).");
    v.param("edge_threshold", edge_threshold, "", "Filters edge-like features (larger: more).");
    v.param("sigma", sigma, "px", "Gaussian sigma of the input at octave 0.");
    frontend.visit(v);
  }
  std::string validate() const;
};

class SiftRegistration final : public FrontEndRegistration<SiftParams> {
 public:
  using FrontEndRegistration::FrontEndRegistration;

 protected:
  FeatureSet doExtract(const Frame& frame) const override;
};

}  // namespace mapfuse::registration
