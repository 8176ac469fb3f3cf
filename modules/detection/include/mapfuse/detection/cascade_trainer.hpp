#pragma once
// Viola–Jones cascade training (paper §III.B, refs [16], [17]): Haar-like features on integral
// images, Gentle AdaBoost with regression stumps per stage, each stage's threshold set for a target
// hit rate, and hard negatives mined between stages by running the cascade trained so far over
// images without robots. The result is written in OpenCV's cascade XML format (opencv_storage /
// cascade, stageType BOOST, featureType HAAR), which the stock cv::CascadeClassifier loads.
//
//   CascadeTrainingSet set;  // positives: window-sized grey crops; negatives: whole images
//   CascadeModel model = trainCascade(set, CascadeTrainerParams{}, &log);
//   writeCascadeXml(model, "robot_haar.xml");
//
// A window's feature value is normalised exactly as OpenCV's HaarEvaluator does it (the weighted
// rectangle sums divided by area·σ over the window shrunk by one pixel), so the stumps learnt here
// decide the same way inside cv::CascadeClassifier.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::detection {

/// One Haar-like feature: up to three weighted rectangles in window coordinates (px).
struct HaarRect {
  int x = 0, y = 0, width = 0, height = 0;
  float weight = 0.f;
};
struct HaarFeature {
  std::array<HaarRect, 3> rects{};
  int count = 0;  ///< rectangles used
};

/// A regression stump: value < threshold ? left : right (OpenCV's convention).
struct Stump {
  int feature = 0;  ///< index into CascadeModel::features
  float threshold = 0.f;
  float left = 0.f, right = 0.f;
};

struct CascadeStage {
  std::vector<Stump> stumps;
  float threshold = 0.f;  ///< the window passes when the sum of the stump values >= threshold
};

struct CascadeModel {
  int window_width = 0, window_height = 0;  ///< px
  std::vector<HaarFeature> features;
  std::vector<CascadeStage> stages;
};

/// An image with regions that must not be used as negatives (robots that are in it).
struct NegativeImage {
  GrayImage image;
  std::vector<std::array<int, 4>> forbidden;  ///< boxes x, y, width, height (px)
};

struct CascadeTrainingSet {
  std::vector<GrayImage> positives;  ///< each window_width x window_height
  std::vector<NegativeImage> negatives;
};

struct CascadeTrainerParams {
  int window_width = 18;                ///< px
  int window_height = 24;               ///< px
  int stages = 14;                      ///< maximum number of stages
  double min_hit_rate = 0.995;          ///< per stage, on the stage's positives
  double max_false_alarm = 0.4;         ///< per stage, on the stage's negatives
  int max_weak_per_stage = 60;          ///< stumps per stage at most
  int features_per_stage = 3000;        ///< features sampled from the full pool for each stage
  int feature_step_px = 1;              ///< position/size grid of the feature pool
  double negatives_per_positive = 1.5;  ///< negatives mined per stage relative to positives
  int max_negatives = 6000;             ///< cap on negatives per stage
  double min_acceptance = 2e-5;         ///< stop when the cascade accepts fewer mined windows
  double scale_factor = 1.25;           ///< pyramid step when mining negatives
  int min_window_scale_px = 24;         ///< smallest mined window height (px in the image)
  std::uint64_t seed = 1;
  /// "" when valid, else what is wrong.
  std::string validate() const;
};

/// Sample standard deviation below which OpenCV's HaarEvaluator skips a window (σ ≤ 10 grey
/// levels: `area * varianceNormFactor < 0.1` in cascadedetect.cpp); such windows never reach the
/// stages, so the trainer neither trains nor mines on them.
inline constexpr double kMinWindowStdDev = 10.0;

/// Every feature of the five basic Viola–Jones shapes (OpenCV mode BASIC) in a window, on a grid.
std::vector<HaarFeature> enumerateHaarFeatures(int window_width, int window_height, int step_px);

/// Progress messages ("stage 3: 42 stumps, hit 0.996, false alarm 0.38, ...").
using TrainerLog = std::function<void(const std::string&)>;

/// Trains the cascade. Throws InputError when positives are missing or of the wrong size or no
/// negative window can be sampled; stops early (fewer stages) when mining finds (almost) no false
/// positives, logging why.
CascadeModel trainCascade(const CascadeTrainingSet& set, const CascadeTrainerParams& params,
                          const TrainerLog& log = {});

/// Number of stages a window-sized grey patch passes (== stages.size() when accepted); windows
/// with σ ≤ kMinWindowStdDev give 0 as in OpenCV.
int evaluateCascade(const CascadeModel& model, const GrayImage& window);

/// Writes OpenCV's cascade XML (atomically). Throws IoError naming the file on failure.
void writeCascadeXml(const CascadeModel& model, const std::string& path,
                     const CascadeTrainerParams& params = {});

}  // namespace mapfuse::detection
