#pragma once
// Internal: what orb, sift and akaze share once keypoints and descriptors exist — lifting to 3D
// through the depth image, descriptor matching, RANSAC. OpenCV types stay in this module's src/.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/registration/feature_set.hpp"
#include "mapfuse/registration/keypoint_common.hpp"

namespace mapfuse::registration::detail {

/// 8-bit grey view of an RGB colour image (copy; BT.601 weights as cv::cvtColor).
cv::Mat grayImage(const ColorImage& color);

/// Detection mask in colour pixels (255 where the depth pixel the keypoint would be lifted from
/// has a depth in min..max_depth_m), or an empty Mat (no mask) when detect_with_depth_only is
/// off. Colour pixels map to depth as in liftFeatures.
cv::Mat depthDetectionMask(const Frame& frame, const KeypointFrontEndParams& p);

/// Keeps the keypoints with a usable depth and packs them with their descriptor rows.
/// Status kTooFewFeatures when fewer than min_features survive.
FeatureSet liftFeatures(const Frame& frame, const std::vector<cv::KeyPoint>& keypoints,
                        const cv::Mat& descriptors, const KeypointFrontEndParams& p,
                        const std::string& extractor);

/// Best and second-best target row for each source row of packed binary descriptors (`bytes`
/// per row, rows back to back), by Hamming distance; ties go to the lower target index, as in
/// cv::BFMatcher(NORM_HAMMING).knnMatch(k = 2). second = -1 when the target has one row.
/// Runs on the popcnt instruction where the CPU has it.
struct HammingMatch {
  int best = -1, second = -1;
  int best_distance = 0, second_distance = 0;
};
std::vector<HammingMatch> hammingKnn2(const std::uint8_t* source, std::size_t source_rows,
                                      const std::uint8_t* target, std::size_t target_rows,
                                      int bytes);

/// Matching + RANSAC + refit between two usable feature sets.
RegistrationResult matchAndEstimate(const FeatureSet& target, const FeatureSet& source,
                                    const std::optional<Eigen::Isometry3d>& prior,
                                    const KeypointFrontEndParams& p);

}  // namespace mapfuse::registration::detail
