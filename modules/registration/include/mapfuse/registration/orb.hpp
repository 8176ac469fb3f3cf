#pragma once
// Keypoint registration with ORB (cv::ORB): oriented FAST + rotated BRIEF, binary descriptors.
// Fast enough for every frame; the default front-end.
#include <string>

#include "mapfuse/registration/front_end_registration.hpp"
#include "mapfuse/registration/keypoint_common.hpp"

namespace mapfuse::registration {

struct OrbParams {
  int max_features = 1000;    ///< keypoints kept per frame (best FAST score)
  double scale_factor = 1.2;  ///< pyramid decimation ratio
  int levels = 8;             ///< pyramid levels
  int fast_threshold = 20;    ///< FAST corner threshold, grey levels
  /// Low-contrast frames (ORB-SLAM's minThFAST): when fewer than retry_below keypoints are
  /// lifted at fast_threshold, detect again at this lower threshold. 0 = off.
  int low_fast_threshold = 0;
  int retry_below = 100;
  KeypointFrontEndParams frontend;

  template <class V>
  void visit(V& v) {
    v.param("max_features", max_features, "", "Keypoints kept per frame.");
    v.param("scale_factor", scale_factor, "", "Pyramid decimation ratio (> 1).");
    v.param("levels", levels, "", "Number of pyramid levels.");
    v.param("fast_threshold", fast_threshold, "grey levels", "FAST corner threshold.");
    v.param("low_fast_threshold", low_fast_threshold, "grey levels",
            "Low-contrast frames: detect again at this FAST threshold when fewer than "
            "retry_below keypoints were lifted (0 = off).");
    v.param("retry_below", retry_below, "",
            "Lifted keypoints below which low_fast_threshold is tried.");
    frontend.visit(v);
  }
  std::string validate() const;
};

class OrbRegistration final : public FrontEndRegistration<OrbParams> {
 public:
  using FrontEndRegistration::FrontEndRegistration;

 protected:
  FeatureSet doExtract(const Frame& frame) const override;
};

}  // namespace mapfuse::registration
