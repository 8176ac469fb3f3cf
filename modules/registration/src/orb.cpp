#include "mapfuse/registration/orb.hpp"

#include "keypoint_frontend.hpp"

namespace mapfuse::registration {

std::string OrbParams::validate() const {
  if (max_features < 10) return "max_features must be >= 10";
  if (!(scale_factor > 1.0 && scale_factor <= 2.0)) return "scale_factor must be in (1, 2]";
  if (levels < 1 || levels > 16) return "levels must be in 1..16";
  if (fast_threshold < 1 || fast_threshold > 255) return "fast_threshold must be in 1..255";
  if (low_fast_threshold < 0 || low_fast_threshold >= fast_threshold)
    return "low_fast_threshold must be in 0..fast_threshold-1 (0 = off)";
  if (retry_below < 0) return "retry_below must be >= 0";
  return frontend.validate();
}

FeatureSet OrbRegistration::doExtract(const Frame& frame) const {
  const cv::Mat gray = detail::grayImage(frame.color);
  const cv::Mat mask = detail::depthDetectionMask(frame, p_.frontend);
  const auto extract = [&](int threshold) {
    // A detector per call: cheap, and keeps the stage free of mutable state (thread-safe).
    auto orb = cv::ORB::create(p_.max_features, static_cast<float>(p_.scale_factor), p_.levels, 31,
                               0, 2, cv::ORB::HARRIS_SCORE, 31, threshold);
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    orb->detectAndCompute(gray, mask, keypoints, descriptors);
    return detail::liftFeatures(frame, keypoints, descriptors, p_.frontend, "orb");
  };
  FeatureSet out = extract(p_.fast_threshold);
  if (p_.low_fast_threshold > 0 && static_cast<int>(out.size()) < p_.retry_below) {
    FeatureSet low = extract(p_.low_fast_threshold);
    if (low.size() > out.size()) out = std::move(low);
  }
  return out;
}

}  // namespace mapfuse::registration
