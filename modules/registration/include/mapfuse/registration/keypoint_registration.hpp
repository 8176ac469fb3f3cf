#pragma once
// Keypoint registration (DESIGN §1.2, paper §III.A): 2D features in colour, lifted to 3D with
// depth, matched, RANSAC for T_target_source. Split in two so features are reusable:
//
//   FeatureSet kf = reg.extract(keyframe);          // once per keyframe, kept by the graph builder
//   FeatureSet f  = reg.extract(frame);             // once per frame
//   RegistrationResult r = reg.match(kf, f);        // r.T_target_source maps frame -> keyframe
//
// The public calls check inputs and time the phases; implementations override the protected ones.
#include <optional>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/registration/feature_set.hpp"
#include "mapfuse/registration/result.hpp"

namespace mapfuse {

class KeypointRegistration {
 public:
  static constexpr const char* kInterfaceName = "keypoint_registration";
  virtual ~KeypointRegistration() = default;

  /// Detects, describes and lifts the features of `frame`. Never throws for per-frame problems:
  /// an empty colour or depth image gives status kInvalidInput / kNoDepth, no texture
  /// kTooFewFeatures. Throws InputError when the intrinsics are invalid.
  FeatureSet extract(const Frame& frame) const;

  /// Estimates T_target_source from two feature sets of this extractor. When a prior is given,
  /// implementations may use it to gate matches (see their params).
  RegistrationResult match(
      const FeatureSet& target, const FeatureSet& source,
      const std::optional<Eigen::Isometry3d>& T_target_source_prior = std::nullopt) const;

  /// extract() both frames, then match(): convenience for one-off pairs.
  RegistrationResult registerFrames(
      const Frame& target, const Frame& source,
      const std::optional<Eigen::Isometry3d>& T_target_source_prior = std::nullopt) const;

 protected:
  virtual FeatureSet doExtract(const Frame& frame) const = 0;
  /// Called only with two usable sets (status ok, same extractor). Fills everything but the
  /// feature counts and the features time, which match() sets.
  virtual RegistrationResult doMatch(const FeatureSet& target, const FeatureSet& source,
                                     const std::optional<Eigen::Isometry3d>& prior) const = 0;
};

}  // namespace mapfuse
