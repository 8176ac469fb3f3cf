#pragma once
// Which way is up in a map: what the run says (report.json "up", or "gravity" pointing down),
// else the floor: the largest plane that bounds the map from below, i.e. with the cameras above
// it (or, without cameras, with nearly all the map on one side).
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/core/trajectory.hpp"

namespace mapfuse::web {

struct UpDirection {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< unit length
  std::string source = "default";                 ///< "report", "floor", "cameras" or "default"
  double floor_offset_m = 0;  ///< floor plane: up . x = floor_offset_m (source "floor")
  std::size_t floor_inliers = 0;
};

/// `sample`: the map (a few tens of thousands of points are plenty); deterministic.
UpDirection estimateUp(const nlohmann::json& report, const PointCloudRGB& sample,
                       const std::vector<Trajectory>& trajectories);

}  // namespace mapfuse::web
