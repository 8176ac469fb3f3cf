#pragma once
// A top-down plot (PNG) of an estimated trajectory against its ground truth, the estimate
// coloured by its error at each pose and the ATE in the title: what `eval ate --png` writes and
// what a run writes beside its trajectories (ate_<robot>.png) when ground truth is known.
// Drawn with OpenCV on a plain canvas: no display needed.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace mapfuse::render {

struct TrajectoryPlotData {
  std::vector<Eigen::Vector3d> ground_truth_m;  ///< the ground-truth path, in its world frame
  std::vector<Eigen::Vector3d> estimate_m;      ///< aligned estimate at the matched poses
  std::vector<double> error_m;                  ///< per estimate point: |gt - aligned estimate|
  Eigen::Vector3d up{0, 0, 1};                  ///< the plot looks down this axis
  std::string title;                            ///< e.g. "ATE 0.026 m (se3, 30 poses)"
};

struct TrajectoryPlotOptions {
  int width_px = 1000;
  int height_px = 800;
  /// Error at the top of the colour scale, metres; 0 = the largest error.
  double max_error_m = 0.0;
};

/// Where things landed, for callers and tests: pixel (column, row) of each estimate point.
struct TrajectoryPlotLayout {
  std::vector<Eigen::Vector2i> estimate_px;
  double metres_per_px = 0.0;
};

/// Writes the plot atomically as PNG. Throws InputError when there is nothing to draw or the
/// sizes disagree, ConfigError on a bad size, IoError when the file cannot be written.
TrajectoryPlotLayout writeTrajectoryPlot(const TrajectoryPlotData& data,
                                         const std::string& png_path,
                                         const TrajectoryPlotOptions& options = {});

}  // namespace mapfuse::render
