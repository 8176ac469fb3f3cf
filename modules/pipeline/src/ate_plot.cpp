#include "mapfuse/pipeline/ate_plot.hpp"

#include <cstdio>

#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/render/trajectory_plot.hpp"

namespace mapfuse {

void writeAtePlot(const Trajectory& gt, const Trajectory& est, const eval::AteOptions& options,
                  const eval::AteResult& ate, const std::string& label,
                  const std::string& png_path) {
  render::TrajectoryPlotData d;
  for (const auto& p : gt) d.ground_truth_m.push_back(p.T_world_camera.translation());
  for (const eval::MatchedPair& m : eval::associate(gt, est, options.association)) {
    const Eigen::Vector3d g = gt[m.gt_index].T_world_camera.translation();
    const Eigen::Vector3d e =
        ate.transform.apply(Eigen::Vector3d(est[m.est_index].T_world_camera.translation()));
    d.estimate_m.push_back(e);
    d.error_m.push_back((g - e).norm());
  }
  render::TrajectoryOverlay truth;
  truth.poses = gt;
  d.up = render::resolveUpAxis(PointCloudRGB{}, {truth}, std::nullopt);
  char title[256];
  std::snprintf(title, sizeof(title), "%s  ATE %.4f m (%s, %zu poses)", label.c_str(),
                ate.translation_m.rmse, eval::alignmentName(ate.alignment), ate.matched);
  d.title = title;
  render::writeTrajectoryPlot(d, png_path);
}

}  // namespace mapfuse
