#pragma once
// Detector `haar_histogram` (paper §III.B): a trained Haar cascade proposes robots in the grey
// image at every scale; each proposal's grey histogram is compared with the template histogram
// (cv::compareHist, method by name); the best proposal is kept when its similarity exceeds δ
// (`min_similarity`), otherwise there is no robot in view. The position of the robot's body centre
// in the camera frame comes from the depth inside the box (depth_position.hpp).
//
//   detector: {type: haar_histogram, params: {histogram_method: correl, min_similarity: 0.6}}
#include <memory>
#include <string>
#include <vector>

#include "mapfuse/core/params.hpp"
#include "mapfuse/detection/depth_position.hpp"
#include "mapfuse/detection/detector.hpp"
#include "mapfuse/detection/grey_histogram.hpp"

namespace mapfuse::detection {

/// The directory holding the bundled detector files (robot_haar.xml, ...): $MAPFUSE_RESOURCE_DIR/
/// detector when that variable is set, else the source tree's resources/detector when it exists
/// (build trees), else the installed share/mapfuse/detector.
std::string detectorResourceDir();

/// Box height over the height a robot `robot_height_m` tall has at depth z (pinhole: fy·H/z).
/// The check_size test of haar_histogram: a whole robot in a cascade box (8 % margin) gives
/// about 1.25; a wall texture or a chair leg that the cascade takes for a robot gives whatever.
double depthSizeRatio(int box_height_px, double z_m, double fy_px, double robot_height_m);

struct HaarHistogramParams {
  std::string cascade_path;   ///< "" = the bundled robot_haar.xml
  std::string template_path;  ///< "" = the cascade's name with _histogram.yaml
  double scale_factor = 1.1;
  int min_neighbors = 3;
  int min_height_px = 48;
  int max_height_px = 0;
  bool verify_histogram = true;
  HistogramMethod histogram_method = HistogramMethod::kCorrel;
  double min_similarity = 0.35;
  int max_detections = 1;
  int downscale = 2;
  bool check_size = true;
  double robot_height_m = 0.47;
  double min_size_ratio = 0.8;
  double max_size_ratio = 1.6;
  DepthPositionParams depth;

  template <class V>
  void visit(V& v) {
    v.param("cascade_path", cascade_path, "",
            "OpenCV cascade XML; empty: the bundled resources/detector/robot_haar.xml.");
    v.param("template_path", template_path, "",
            "Grey-histogram template (YAML); empty: the cascade's path with _histogram.yaml "
            "instead of .xml.");
    v.param("scale_factor", scale_factor, "", "Pyramid step of the multi-scale search (> 1).");
    v.param("min_neighbors", min_neighbors, "",
            "Overlapping raw windows a candidate needs (cv::CascadeClassifier minNeighbors).");
    v.param("min_height_px", min_height_px, "px",
            "Smallest robot box searched (48 px: a 0.47 m robot at about 5 m, fy 525).");
    v.param("max_height_px", max_height_px, "px", "Largest robot box searched; 0: no limit.");
    v.param("verify_histogram", verify_histogram, "",
            "Verify candidates with the grey histogram (paper); false: keep the cascade's "
            "candidate with the most neighbours.");
    v.choice("histogram_method", histogram_method,
             EnumTable<HistogramMethod>{{"correl", HistogramMethod::kCorrel},
                                        {"chisqr", HistogramMethod::kChiSqr},
                                        {"intersect", HistogramMethod::kIntersect},
                                        {"bhattacharyya", HistogramMethod::kBhattacharyya}},
             "cv::compareHist method; similarities are 'higher is better' (chisqr: 1/(1+d), "
             "bhattacharyya: 1-d).");
    v.param("min_similarity", min_similarity, "",
            "Threshold delta on the similarity of the chosen method (the template file lists a "
            "suggested value per method).");
    v.param("max_detections", max_detections, "",
            "Detections kept per frame, best first (the paper keeps 1).");
    v.param("downscale", downscale, "",
            "Run the cascade on the grey image reduced by this factor (1 or 2; boxes are scaled "
            "back); min/max_height_px stay in full-image pixels.");
    v.param("check_size", check_size, "",
            "Reject candidates whose box height disagrees with the height a robot has at the "
            "depth measured in the box (needs depth; candidates without depth are kept).");
    v.param("robot_height_m", robot_height_m, "m",
            "Height of the robots looked for (simulator's TurtleBot-like model: 0.47 m).");
    v.param("min_size_ratio", min_size_ratio, "",
            "check_size: smallest accepted box height / (fy * robot_height_m / z).");
    v.param("max_size_ratio", max_size_ratio, "",
            "check_size: largest accepted box height / (fy * robot_height_m / z); the "
            "cascade's boxes carry an 8 % margin, so a whole robot gives about 1.25.");
    v.param("depth_central_fraction", depth.central_fraction, "",
            "Share of the box width and height whose depths are used.");
    v.param("depth_surface_band_m", depth.surface_band_m, "m",
            "Depths this far behind the near quantile still count as the robot's surface.");
    v.param("body_radius_m", depth.body_radius_m, "m",
            "Seen surface to body centre, along the ray (TurtleBot-like base: 0.175 m).");
    v.param("depth_model_sigma_m", depth.model_sigma_m, "m",
            "Std. dev. of the body model, added to the position covariance.");
  }
  std::string validate() const;
};

class HaarHistogramDetector final : public Detector {
 public:
  using Params = HaarHistogramParams;
  /// Loads the cascade and the template; throws IoError naming the file when either is missing or
  /// unreadable.
  explicit HaarHistogramDetector(Params params);
  ~HaarHistogramDetector() override;

  const Params& params() const { return p_; }
  /// The files actually loaded.
  const std::string& cascadePath() const { return cascade_path_; }
  const std::string& templatePath() const { return template_path_; }

 protected:
  DetectionResult doDetect(const Frame& frame) const override;

 private:
  struct Impl;
  Params p_;
  std::string cascade_path_, template_path_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::detection
