#pragma once
// Which robot a point of the fused map is drawn with, so the viewer's per-robot switch can hide
// "that robot's points". The fused map does not record who saw a point, so it is inferred:
// - the candidates are the robots whose own map (map_<robot>.ply, written with the final
//   outputs) has a point in the same 10 cm cell; none known (a live folder has no robot maps, or
//   no robot map has that cell): every robot;
// - of the candidates, the one whose camera path passes nearest to the point.
// Deterministic; cost: one hash look-up per point and robot, plus a nearest-camera search per
// occupied 25 cm cell.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::web {

struct RobotPoints {
  std::vector<Eigen::Vector3f> cameras;    ///< camera positions along its path (map frame)
  const PointCloudRGB* own_map = nullptr;  ///< its own map in the same frame, or none
};

/// For each point of `map`: the index in `robots` of its robot, or -1 when no robot has a
/// camera position.
std::vector<int> assignOwners(const PointCloudRGB& map, const std::vector<RobotPoints>& robots);

}  // namespace mapfuse::web
