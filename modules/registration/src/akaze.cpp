#include "mapfuse/registration/akaze.hpp"

#include "keypoint_frontend.hpp"

namespace mapfuse::registration {

std::string AkazeParams::validate() const {
  if (!(threshold > 0)) return "threshold must be > 0";
  if (octaves < 1) return "octaves must be >= 1";
  if (octave_layers < 1) return "octave_layers must be >= 1";
  if (max_features < 0) return "max_features must be >= 0";
  return frontend.validate();
}

FeatureSet AkazeRegistration::doExtract(const Frame& frame) const {
  auto akaze = cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, static_cast<float>(p_.threshold),
                                 p_.octaves, p_.octave_layers);
  const cv::Mat gray = detail::grayImage(frame.color);
  std::vector<cv::KeyPoint> keypoints;
  akaze->detect(gray, keypoints, detail::depthDetectionMask(frame, p_.frontend));
  // AKAZE has no feature budget of its own: keep the strongest before describing.
  if (p_.max_features > 0) cv::KeyPointsFilter::retainBest(keypoints, p_.max_features);
  cv::Mat descriptors;
  akaze->compute(gray, keypoints, descriptors);
  return detail::liftFeatures(frame, keypoints, descriptors, p_.frontend, "akaze");
}

}  // namespace mapfuse::registration
