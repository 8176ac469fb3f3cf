#include "up_axis.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

namespace mapfuse::render::detail {

std::optional<Eigen::Vector3d> camerasUp(const std::vector<TrajectoryOverlay>& trajs) {
  Eigen::Vector3d minus_y = Eigen::Vector3d::Zero();
  Eigen::Matrix3d xx = Eigen::Matrix3d::Zero();
  int n = 0;
  for (const auto& t : trajs)
    for (const auto& p : t.poses) {
      const Eigen::Matrix3d R = p.T_world_camera.linear();
      if (!R.allFinite()) continue;
      minus_y -= R.col(1);
      xx += R.col(0) * R.col(0).transpose();
      ++n;
    }
  if (n == 0 || minus_y.norm() < 1e-6 * n) return std::nullopt;
  // The x axes span the horizontal plane when the headings vary by more than ~25 degrees
  // (second eigenvalue of sum x x^T above 5 % of n); then up is the remaining direction.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(xx);
  if (eig.eigenvalues()(1) > 0.05 * n) {
    const Eigen::Vector3d up = eig.eigenvectors().col(0).normalized();
    return up.dot(minus_y) < 0 ? Eigen::Vector3d(-up) : up;
  }
  return minus_y.normalized();
}

std::optional<Eigen::Vector3d> floorNormal(const PointCloudRGB& map, const Eigen::Vector3d& rough,
                                           double max_angle_deg) {
  std::vector<Eigen::Vector3d> pts;
  const std::size_t step = std::max<std::size_t>(1, map.size() / 20000);
  for (std::size_t i = 0; i < map.size(); i += step)
    if (map.points[i].allFinite()) pts.push_back(map.points[i].cast<double>());
  if (pts.size() < 100) return std::nullopt;
  const Eigen::Vector3d r = rough.normalized();
  const double min_cos = std::cos(max_angle_deg * M_PI / 180.0);
  // The inlier band: 2 cm, or 0.5 % of the map's size for maps far from metric scale.
  Eigen::Vector3d lo = pts.front(), hi = pts.front();
  for (const auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double band = std::max(0.02, 0.005 * (hi - lo).norm());

  std::mt19937 rng(20251222);
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  std::size_t best = 0;
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_d = 0;
  // 2000 tries: with the floor a tenth of the points, a triple on it comes up once in 1000.
  for (int it = 0; it < 2000; ++it) {
    const Eigen::Vector3d a = pts[pick(rng)], b = pts[pick(rng)], c = pts[pick(rng)];
    Eigen::Vector3d nrm = (b - a).cross(c - a);
    if (nrm.norm() < 1e-12) continue;
    nrm.normalize();
    if (std::abs(nrm.dot(r)) < min_cos) continue;  // not horizontal enough to be a floor
    const double d = nrm.dot(a);
    std::size_t inliers = 0;
    for (const auto& p : pts) inliers += std::abs(nrm.dot(p) - d) < band;
    if (inliers > best) best = inliers, best_n = nrm, best_d = d;
  }
  if (best < std::max<std::size_t>(50, pts.size() / 20)) return std::nullopt;
  // Least squares on the inliers (the normal is the direction of least spread), then once more on
  // a band a quarter as wide around that plane: what touches the floor (the foot of a wall) drops
  // out.
  Eigen::Vector3d nrm = best_n;
  double d = best_d;
  for (const double b : {band, 0.25 * band}) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> in;
    for (const auto& p : pts)
      if (std::abs(nrm.dot(p) - d) < b) in.push_back(p), mean += p;
    if (in.size() < 50) break;
    mean /= static_cast<double>(in.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : in) cov += (p - mean) * (p - mean).transpose();
    const Eigen::Vector3d refined =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0).normalized();
    if (std::abs(refined.dot(r)) < min_cos) break;
    nrm = refined;
    d = nrm.dot(mean);
  }
  return nrm.dot(r) < 0 ? Eigen::Vector3d(-nrm) : nrm;
}

}  // namespace mapfuse::render::detail
