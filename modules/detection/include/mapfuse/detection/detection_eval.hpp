#pragma once
// Scoring detections against the simulator's visibility.txt (docs/detection.md, "Evaluation").
//
// Target set: robots in_view, visible_fraction >= min_visible_fraction, body centre between
// min_distance_m and max_distance_m from the camera. A detection that matches a target's box
// (IoU of the detection box with the target's crop box >= min_iou) is a true positive (each target
// once); one that matches any other visible robot is neither; one that matches no robot is a false
// positive. Position error: |position_camera - c| with c the ground-truth base raised by half the
// robot's height (the body centre), T_camera_base · (0, 0, robot_height_m / 2). A detector that
// names the robot (robot_id >= 0) has its id checked on true positives; one that gives
// T_camera_robot has its rotation compared with T_camera_base's.
#include <string>
#include <vector>

#include "mapfuse/detection/detector.hpp"
#include "mapfuse/detection/training_data.hpp"

namespace mapfuse::detection {

struct DetectionEvalOptions {
  double min_visible_fraction = 0.7;
  double min_distance_m = 0.8;
  double max_distance_m = 4.0;
  double min_iou = 0.4;
  double robot_height_m = 0.47;  ///< TurtleBot-like model of the simulator (docs/simulator.md)
  std::vector<double> band_edges_m{0.8, 2.0, 3.0, 4.0};
  double box_margin = 0.08;  ///< crop convention of the trainer (TrainingDataParams::box_margin)
  int window_width = 18, window_height = 24;
};

struct BandScore {
  double from_m = 0, to_m = 0;
  std::size_t targets = 0, tp = 0, fp = 0;
  std::vector<double> position_errors_m;
};

struct DetectionScore {
  std::size_t frames = 0, targets = 0, tp = 0, fp = 0, ignored = 0;
  std::vector<double> position_errors_m;
  /// Detectors that tell robots apart (robot_id >= 0): true positives checked, wrong ids.
  std::size_t id_checked = 0, id_wrong = 0;
  /// Detectors with a full pose (T_camera_robot): angle between it and T_camera_base, degrees.
  std::vector<double> rotation_errors_deg;
  std::vector<double> ms;
  std::vector<BandScore> bands;
  double precision() const { return tp + fp ? static_cast<double>(tp) / (tp + fp) : 1.0; }
  double recall() const { return targets ? static_cast<double>(tp) / targets : 0.0; }
};

/// What one detection of a frame was scored as (DetectionScorer::add), with the distance of the
/// robot it matched (ground truth, m; NaN for a false positive).
struct DetectionOutcome {
  enum Kind { kFalsePositive, kTruePositive, kIgnored } kind = kFalsePositive;
  double distance_m = 0;
};

/// Ground-truth body centre of a seen robot in the camera frame.
Eigen::Vector3d bodyCentre(const VisibilityRecord& r, double robot_height_m);

class DetectionScorer {
 public:
  explicit DetectionScorer(DetectionEvalOptions o);
  /// One frame: the visibility records of that frame and the detector's result; returns what
  /// each of result.detections was scored as, in their order.
  std::vector<DetectionOutcome> add(const std::vector<VisibilityRecord>& seen,
                                    const DetectionResult& result);
  const DetectionScore& score() const { return s_; }

 private:
  DetectionEvalOptions o_;
  DetectionScore s_;
};

/// Scores against annotated photos (AnnotatedImage: boxes an annotator drew, no depth or pose
/// needed). Each annotated box is grown to the detector's box convention (cropForBox with
/// DetectionEvalOptions::box_margin and the window aspect) before matching, as in
/// DetectionScorer. A box lower than min_box_height_px is not a target: detections on it count
/// neither way (the detector is not asked to find robots that small). A detection overlapping a
/// target with IoU >= min_iou is a true positive (each target once, best IoU first); any other is
/// a false positive.
struct AnnotatedScore {
  std::size_t images = 0, targets = 0, tp = 0, fp = 0, ignored = 0;
  std::vector<double> ious;  ///< IoU of every true positive with its target
  std::vector<double> ms;
  double precision() const { return tp + fp ? static_cast<double>(tp) / (tp + fp) : 1.0; }
  double recall() const { return targets ? static_cast<double>(tp) / targets : 0.0; }
  double meanIou() const;  ///< NaN without true positives
};

class AnnotatedScorer {
 public:
  AnnotatedScorer(DetectionEvalOptions o, int min_box_height_px);
  std::vector<DetectionOutcome> add(const AnnotatedImage& image, const DetectionResult& result);
  const AnnotatedScore& score() const { return s_; }

 private:
  DetectionEvalOptions o_;
  int min_box_height_px_;
  AnnotatedScore s_;
};

}  // namespace mapfuse::detection
