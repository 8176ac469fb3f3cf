#pragma once
// The ATE as a picture: a top-down plot of the estimate, aligned to the ground truth as the ATE
// aligned it, coloured by its error, with the RMSE in the title (render/trajectory_plot.hpp).
#include <string>

#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/eval/trajectory_eval.hpp"

namespace mapfuse {

/// Writes the plot of `est` against `gt` for an ATE computed with `options` (the same association
/// and alignment). `label` starts the title (e.g. the robot or the file). "Up" is the ground
/// truth's vertical as render::resolveUpAxis finds it (the path's plane, the cameras' -y).
void writeAtePlot(const Trajectory& gt, const Trajectory& est, const eval::AteOptions& options,
                  const eval::AteResult& ate, const std::string& label,
                  const std::string& png_path);

}  // namespace mapfuse
