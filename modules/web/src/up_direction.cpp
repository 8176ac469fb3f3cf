#include "mapfuse/web/up_direction.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

namespace mapfuse::web {
namespace {

std::optional<Eigen::Vector3d> vectorIn(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_array() || j[key].size() != 3)
    return std::nullopt;
  Eigen::Vector3d v;
  for (int a = 0; a < 3; ++a) {
    if (!j[key][a].is_number()) return std::nullopt;
    v[a] = j[key][a].get<double>();
  }
  if (!v.allFinite() || v.norm() < 1e-9) return std::nullopt;
  return v.normalized();
}

struct Plane {
  Eigen::Vector3d n;  ///< unit normal, pointing to the side the map (or the cameras) is on
  double d = 0;       ///< n . x = d
  std::size_t inliers = 0;
};

/// Cameras: image rows point down, so each camera's -y is roughly up for a robot's camera. The
/// mean of those (zero without cameras) and the cameras' positions.
Eigen::Vector3d camerasUp(const std::vector<Trajectory>& trajectories,
                          std::vector<Eigen::Vector3d>& cameras) {
  Eigen::Vector3d camera_up = Eigen::Vector3d::Zero();
  for (const auto& t : trajectories)
    for (const auto& p : t)
      if (p.T_world_camera.matrix().allFinite()) {
        camera_up -= p.T_world_camera.linear().col(1);
        cameras.push_back(p.T_world_camera.translation());
      }
  if (camera_up.norm() > 1e-6) camera_up.normalize();
  return camera_up;
}

/// The floor candidate among RANSAC's planes, seen from the cameras when there are any.
class FloorSearch {
 public:
  FloorSearch(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& camera_up,
              bool have_cameras, const std::vector<Eigen::Vector3d>& cameras)
      : pts_(pts), camera_up_(camera_up), have_cameras_(have_cameras), cameras_(cameras) {}

  /// RANSAC over planes through three map points (seeded: the same map gives the same answer).
  std::optional<Plane> best() const {
    std::mt19937 rng(12345);
    std::optional<Plane> best;
    if (pts_.size() < 50) return best;
    std::uniform_int_distribution<std::size_t> pick(0, pts_.size() - 1);
    for (int it = 0; it < 1000; ++it) {
      const Eigen::Vector3d a = pts_[pick(rng)], b = pts_[pick(rng)], c = pts_[pick(rng)];
      Eigen::Vector3d n = (b - a).cross(c - a);
      if (n.norm() < 1e-9) continue;
      n.normalize();
      const std::optional<Plane> plane = floorLike(n, a);
      if (plane && (!best || plane->inliers > best->inliers)) best = plane;
    }
    return best;
  }

 private:
  /// The plane with normal n through a, oriented up, when it may be a floor: facing the cameras'
  /// up, bounding the map from below, with the cameras above it.
  std::optional<Plane> floorLike(Eigen::Vector3d n, const Eigen::Vector3d& a) const {
    const double tol_m = 0.02;
    if (have_cameras_ && n.dot(camera_up_) < 0) n = -n;
    // A floor-like plane: within 35 degrees of the cameras' up, when there are cameras.
    if (have_cameras_ && n.dot(camera_up_) < std::cos(35.0 * M_PI / 180.0)) return std::nullopt;
    const double d = n.dot(a);
    // Below means clearly below (10 cm): the sensor's noise spreads a far floor by a few
    // centimetres on both sides (sigma 2.6 cm at 4 m for a Kinect), which is no structure.
    const double far_m = 0.10;
    std::size_t inliers = 0, outliers = 0, far_above = 0, far_below = 0;
    for (const auto& p : pts_) {
      const double s = n.dot(p) - d;
      if (std::abs(s) < tol_m) {
        ++inliers;
        continue;
      }
      ++outliers;
      far_above += s > far_m ? 1 : 0;
      far_below += s < -far_m ? 1 : 0;
    }
    if (!have_cameras_ && far_below > far_above) {
      n = -n;
      std::swap(far_above, far_below);
    }
    // It bounds the map: at most 5 % of the rest clearly below it (a step, a hole's rim).
    if (far_below > 0.05 * static_cast<double>(outliers)) return std::nullopt;
    if (have_cameras_) {
      std::size_t cams_above = 0;
      for (const auto& c : cameras_) cams_above += n.dot(c) - d > 0 ? 1 : 0;
      if (cams_above * 2 < cameras_.size()) return std::nullopt;
    }
    return Plane{n, d, inliers};
  }

  const std::vector<Eigen::Vector3d>& pts_;
  const Eigen::Vector3d camera_up_;
  const bool have_cameras_;
  const std::vector<Eigen::Vector3d>& cameras_;
};

}  // namespace

UpDirection estimateUp(const nlohmann::json& report, const PointCloudRGB& sample,
                       const std::vector<Trajectory>& trajectories) {
  UpDirection out;
  if (auto up = vectorIn(report, "up")) {
    out.up = *up;
    out.source = "report";
    return out;
  }
  if (auto g = vectorIn(report, "gravity")) {
    out.up = -*g;
    out.source = "report";
    return out;
  }
  std::vector<Eigen::Vector3d> cameras;
  const Eigen::Vector3d camera_up = camerasUp(trajectories, cameras);
  const bool have_cameras = camera_up.norm() > 1e-6;
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : sample.points)
    if (p.allFinite()) pts.push_back(p.cast<double>());
  const std::optional<Plane> best = FloorSearch(pts, camera_up, have_cameras, cameras).best();
  // A floor needs to be a real part of the map, not three points of a wall's edge.
  if (best && best->inliers >= std::max<std::size_t>(50, pts.size() / 50)) {
    out.up = best->n;
    out.source = "floor";
    out.floor_offset_m = best->d;
    out.floor_inliers = best->inliers;
    return out;
  }
  if (have_cameras) {
    out.up = camera_up;
    out.source = "cameras";
  }
  return out;
}

}  // namespace mapfuse::web
