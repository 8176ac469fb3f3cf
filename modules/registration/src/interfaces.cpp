// The public, non-virtual calls of KeypointRegistration and Refiner: input checks and timing
// around the protected implementations (PCL's Registration::align -> computeTransformation).
#include <chrono>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse {
namespace {

void checkIntrinsics(const Frame& frame, const char* stage) {
  const std::string problem = frame.intrinsics.validate();
  if (!problem.empty())
    throw InputError(std::string(stage) + ": frame " + std::to_string(frame.sequence) + " of '" +
                     frame.source + "' has invalid intrinsics: " + problem);
}

}  // namespace

const char* toString(RegistrationStatus status) {
  switch (status) {
    case RegistrationStatus::kOk:
      return "ok";
    case RegistrationStatus::kInvalidInput:
      return "invalid_input";
    case RegistrationStatus::kNoDepth:
      return "no_depth";
    case RegistrationStatus::kTooFewFeatures:
      return "too_few_features";
    case RegistrationStatus::kTooFewMatches:
      return "too_few_matches";
    case RegistrationStatus::kRansacFailed:
      return "ransac_failed";
    case RegistrationStatus::kTooFewPoints:
      return "too_few_points";
    case RegistrationStatus::kNotConverged:
      return "not_converged";
  }
  return "unknown";
}

// --- KeypointRegistration ---------------------------------------------------------------------

FeatureSet KeypointRegistration::extract(const Frame& frame) const {
  checkIntrinsics(frame, "keypoint registration");
  const auto start = std::chrono::steady_clock::now();
  FeatureSet features;
  if (frame.color.empty()) {
    features.status = RegistrationStatus::kInvalidInput;
  } else if (frame.depth.empty()) {
    features.status = RegistrationStatus::kNoDepth;
  } else {
    features = doExtract(frame);
  }
  features.extract_ms = msSince(start);
  return features;
}

RegistrationResult KeypointRegistration::match(
    const FeatureSet& target, const FeatureSet& source,
    const std::optional<Eigen::Isometry3d>& T_target_source_prior) const {
  RegistrationResult result;
  if (target.status != RegistrationStatus::kOk || source.status != RegistrationStatus::kOk) {
    const bool target_bad = target.status != RegistrationStatus::kOk;
    result.status = target_bad ? target.status : source.status;
    result.message =
        std::string(target_bad ? "target" : "source") + " features: " + toString(result.status);
  } else if (target.extractor != source.extractor || target.kind != source.kind ||
             target.descriptor_bytes != source.descriptor_bytes) {
    result.status = RegistrationStatus::kInvalidInput;
    result.message = "feature sets of different extractors ('" + target.extractor + "', '" +
                     source.extractor + "')";
  } else if (T_target_source_prior && !isValidPose(*T_target_source_prior, 1e-4)) {
    throw InputError("keypoint registration: the prior transform is not a valid pose");
  } else {
    result = doMatch(target, source, T_target_source_prior);
  }
  result.target_features = target.size();
  result.source_features = source.size();
  result.time.features_ms = source.extract_ms;
  return result;
}

RegistrationResult KeypointRegistration::registerFrames(
    const Frame& target, const Frame& source,
    const std::optional<Eigen::Isometry3d>& T_target_source_prior) const {
  const FeatureSet t = extract(target);
  const FeatureSet s = extract(source);
  RegistrationResult result = match(t, s, T_target_source_prior);
  result.time.features_ms = t.extract_ms + s.extract_ms;
  return result;
}

// --- Refiner ----------------------------------------------------------------------------------

RefinerFrame Refiner::prepare(const Frame& frame) const {
  checkIntrinsics(frame, "refiner");
  const auto start = std::chrono::steady_clock::now();
  if (frame.depth.empty())
    return RefinerFrame(doName(), nullptr, RegistrationStatus::kInvalidInput, msSince(start));
  RegistrationStatus status = RegistrationStatus::kOk;
  auto data = doPrepare(frame, status);
  return RefinerFrame(doName(), std::move(data), status, msSince(start));
}

RegistrationResult Refiner::refine(const RefinerFrame& target, const RefinerFrame& source,
                                   const Eigen::Isometry3d& T_target_source_guess) const {
  return refine(target, source, T_target_source_guess, FeatureConstraints{});
}

RegistrationResult Refiner::refine(const RefinerFrame& target, const RefinerFrame& source,
                                   const Eigen::Isometry3d& T_target_source_guess,
                                   const FeatureConstraints& features) const {
  if (!isValidPose(T_target_source_guess, 1e-4))
    throw InputError("refiner '" + doName() + "': the initial guess is not a valid pose");
  RegistrationResult result;
  result.T_target_source = T_target_source_guess;
  const std::string name = doName();
  if (target.refiner() != name || source.refiner() != name) {
    result.status = RegistrationStatus::kInvalidInput;
    result.message = "frames prepared by '" + target.refiner() + "' / '" + source.refiner() +
                     "', not by '" + name + "'";
    return result;
  }
  if (target.status() != RegistrationStatus::kOk || source.status() != RegistrationStatus::kOk ||
      !target.data() || !source.data()) {
    const bool target_bad = target.status() != RegistrationStatus::kOk || !target.data();
    result.status = target_bad ? target.status() : source.status();
    if (result.status == RegistrationStatus::kOk) result.status = RegistrationStatus::kInvalidInput;
    result.message =
        std::string(target_bad ? "target" : "source") + " frame: " + toString(result.status);
    return result;
  }
  const auto start = std::chrono::steady_clock::now();
  result = features.empty() ? doRefine(*target.data(), *source.data(), T_target_source_guess)
                            : doRefineWithFeatures(*target.data(), *source.data(),
                                                   T_target_source_guess, features);
  if (result.time.refine_ms == 0.0)
    result.time.refine_ms = msSince(start) - result.time.information_ms;
  return result;
}

RegistrationResult Refiner::refine(const Frame& target, const Frame& source,
                                   const Eigen::Isometry3d& T_target_source_guess) const {
  const RefinerFrame t = prepare(target);
  const RefinerFrame s = prepare(source);
  RegistrationResult result = refine(t, s, T_target_source_guess);
  result.time.preprocess_ms = t.prepareMs() + s.prepareMs();
  return result;
}

}  // namespace mapfuse
