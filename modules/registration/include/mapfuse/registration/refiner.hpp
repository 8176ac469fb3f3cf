#pragma once
// Refiner (DESIGN §1.3): refines an initial T_target_source on the depth of two frames and
// returns it with an information matrix for the pose-graph edge. Like features, the per-frame
// preprocessing (clouds, covariances, index images) is reusable:
//
//   RefinerFrame kf = refiner.prepare(keyframe);    // once per keyframe
//   RegistrationResult r = refiner.refine(kf, refiner.prepare(frame), T_kf_frame_guess);
#include <cstddef>
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/registration/result.hpp"

namespace mapfuse {

/// Implementation-specific data of one prepared frame (each refiner derives its own).
struct RefinerFrameData {
  virtual ~RefinerFrameData() = default;
  std::size_t points = 0;  ///< points the refiner will use
};

/// A frame prepared by one refiner: opaque, cheap to copy (shared, immutable), thread-safe to read.
class RefinerFrame {
 public:
  RefinerFrame() = default;
  RefinerFrame(std::string refiner, std::shared_ptr<const RefinerFrameData> data,
               RegistrationStatus status, double prepare_ms)
      : refiner_(std::move(refiner)),
        data_(std::move(data)),
        status_(status),
        prepare_ms_(prepare_ms) {}

  const std::string& refiner() const { return refiner_; }  ///< type that prepared it
  RegistrationStatus status() const { return status_; }    ///< kOk, kInvalidInput or kNoDepth
  std::size_t pointCount() const { return data_ ? data_->points : 0; }
  double prepareMs() const { return prepare_ms_; }
  const RefinerFrameData* data() const { return data_.get(); }

 private:
  std::string refiner_;
  std::shared_ptr<const RefinerFrameData> data_;
  RegistrationStatus status_ = RegistrationStatus::kInvalidInput;
  double prepare_ms_ = 0.0;
};

class Refiner {
 public:
  static constexpr const char* kInterfaceName = "refiner";
  virtual ~Refiner() = default;

  /// Preprocesses one frame's depth. Empty depth gives status kInvalidInput, too few valid
  /// pixels kNoDepth; invalid intrinsics throw InputError.
  RefinerFrame prepare(const Frame& frame) const;

  /// Refines `T_target_source_guess` (e.g. the keypoint result). Both frames must come from this
  /// refiner's prepare() (else status kInvalidInput); a non-finite guess throws InputError.
  RegistrationResult refine(const RefinerFrame& target, const RefinerFrame& source,
                            const Eigen::Isometry3d& T_target_source_guess) const;

  /// As above, with the keypoint correspondences of the guess (RegistrationResult::features):
  /// a refiner may weigh them into its cost (fast_gicp with feature_weight > 0); the others
  /// ignore them, and empty constraints give exactly the call above.
  RegistrationResult refine(const RefinerFrame& target, const RefinerFrame& source,
                            const Eigen::Isometry3d& T_target_source_guess,
                            const FeatureConstraints& features) const;

  /// prepare() both frames, then refine(); preprocess_ms holds both preparations.
  RegistrationResult refine(const Frame& target, const Frame& source,
                            const Eigen::Isometry3d& T_target_source_guess) const;

 protected:
  /// The registry type name the implementation was registered under (tags RefinerFrames).
  virtual std::string doName() const = 0;
  /// Returns the data and its status; prepare() wraps and times it.
  virtual std::shared_ptr<const RefinerFrameData> doPrepare(const Frame& frame,
                                                            RegistrationStatus& status) const = 0;
  /// Called only with two usable frames prepared by this refiner.
  virtual RegistrationResult doRefine(const RefinerFrameData& target,
                                      const RefinerFrameData& source,
                                      const Eigen::Isometry3d& guess) const = 0;
  /// With non-empty feature constraints; the default ignores them.
  virtual RegistrationResult doRefineWithFeatures(const RefinerFrameData& target,
                                                  const RefinerFrameData& source,
                                                  const Eigen::Isometry3d& guess,
                                                  const FeatureConstraints& /*features*/) const {
    return doRefine(target, source, guess);
  }
};

}  // namespace mapfuse
