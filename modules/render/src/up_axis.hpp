#pragma once
// Where "up" is in a map whose world frame is not gravity-aligned (a recording whose world is its
// first camera's frame: TUM without ground truth, Redwood, ICL-NUIM). Two cues, used by
// resolveUpAxis() in snapshot.cpp:
//  - the cameras: a camera held or mounted upright has level image rows (little roll), so each
//    camera's x axis is horizontal, and up is the direction most nearly perpendicular to all of
//    them (signed like the cameras' -y); with too little variety in heading, the cameras' mean -y;
//  - the floor: the largest plane in the map within 30 degrees of that estimate (RANSAC), whose
//    normal is the precise answer (a table top is parallel to it and serves as well).
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse::render::detail {

/// Up as the cameras see it, or nullopt without cameras.
std::optional<Eigen::Vector3d> camerasUp(const std::vector<TrajectoryOverlay>& trajs);

/// The unit normal (signed like `rough`) of the largest plane of `map` whose normal lies within
/// `max_angle_deg` of `rough` and that holds at least 5 % of the map; nullopt when there is none.
/// Deterministic (seeded RANSAC, 2000 tries, over at most 20 000 evenly spaced points).
std::optional<Eigen::Vector3d> floorNormal(const PointCloudRGB& map, const Eigen::Vector3d& rough,
                                           double max_angle_deg = 30.0);

}  // namespace mapfuse::render::detail
