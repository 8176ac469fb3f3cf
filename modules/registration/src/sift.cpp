#include "mapfuse/registration/sift.hpp"

#include "keypoint_frontend.hpp"

namespace mapfuse::registration {

std::string SiftParams::validate() const {
  if (max_features < 0) return "max_features must be >= 0";
  if (octave_layers < 1) return "octave_layers must be >= 1";
  if (!(contrast_threshold > 0)) return "contrast_threshold must be > 0";
  if (!(edge_threshold > 0)) return "edge_threshold must be > 0";
  if (!(sigma > 0)) return "sigma must be > 0";
  return frontend.validate();
}

FeatureSet SiftRegistration::doExtract(const Frame& frame) const {
  auto sift = cv::SIFT::create(p_.max_features, p_.octave_layers, p_.contrast_threshold,
                               p_.edge_threshold, p_.sigma);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  sift->detectAndCompute(detail::grayImage(frame.color),
                         detail::depthDetectionMask(frame, p_.frontend), keypoints, descriptors);
  return detail::liftFeatures(frame, keypoints, descriptors, p_.frontend, "sift");
}

}  // namespace mapfuse::registration
