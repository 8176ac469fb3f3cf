#include "mapfuse/mapping/map_quality.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "mapfuse/core/error.hpp"

namespace mapfuse::mapping {

std::string MapQualityOptions::validate() const {
  if (!(threshold_m > 0.0) || !std::isfinite(threshold_m))
    return "threshold_m must be > 0 (got " + std::to_string(threshold_m) + ")";
  if (reference_samples < 1) return "reference_samples must be >= 1";
  return "";
}

std::vector<Eigen::Vector3f> sampleSurface(const TriangleMesh& mesh, std::size_t count,
                                           std::uint64_t seed) {
  const auto& P = mesh.vertices.points;
  if (mesh.triangles.empty()) return P;
  // Cumulative areas, then each sample picks a triangle by area and a point uniformly inside it
  // (r1, r2 folded into the triangle: Osada et al. 2002, eq. 1).
  std::vector<double> cumulative;
  cumulative.reserve(mesh.triangles.size());
  double total = 0;
  for (const auto& t : mesh.triangles) {
    total += 0.5 * (P[t[1]] - P[t[0]]).cross(P[t[2]] - P[t[0]]).cast<double>().norm();
    cumulative.push_back(total);
  }
  if (!(total > 0)) return P;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Eigen::Vector3f> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double a = uni(rng) * total;
    const std::size_t k = std::min<std::size_t>(
        mesh.triangles.size() - 1,
        std::upper_bound(cumulative.begin(), cumulative.end(), a) - cumulative.begin());
    const auto& t = mesh.triangles[k];
    const double s = std::sqrt(uni(rng)), r = uni(rng);
    const Eigen::Vector3d p = (1 - s) * P[t[0]].cast<double>() +
                              s * (1 - r) * P[t[1]].cast<double>() + s * r * P[t[2]].cast<double>();
    out.push_back(p.cast<float>());
  }
  return out;
}

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Cloud::Ptr toPcl(const std::vector<Eigen::Vector3f>& pts) {
  auto cloud = pcl::make_shared<Cloud>();
  cloud->reserve(pts.size());
  for (const auto& p : pts)
    if (p.allFinite()) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return cloud;
}

/// Distance from every query point to its nearest neighbour in `tree`.
std::vector<float> nearestDistances(const pcl::KdTreeFLANN<pcl::PointXYZ>& tree,
                                    const Cloud& queries) {
  std::vector<float> out(queries.size());
  pcl::Indices idx(1);
  std::vector<float> sq(1);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    tree.nearestKSearch(queries[i], 1, idx, sq);
    out[i] = std::sqrt(sq[0]);
  }
  return out;
}

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0;
  const double pos = q / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(v.size() - 1, lo + 1);
  std::nth_element(v.begin(), v.begin() + lo, v.end());
  const double a = v[lo];
  const double b = hi == lo ? a : *std::min_element(v.begin() + lo + 1, v.end());
  return a + (pos - lo) * (b - a);
}

}  // namespace

MapQuality evaluateMapPoints(const std::vector<Eigen::Vector3f>& map,
                             const std::vector<Eigen::Vector3f>& reference, double threshold_m) {
  const auto map_cloud = toPcl(map), ref_cloud = toPcl(reference);
  if (map_cloud->empty()) throw InputError("map quality: the map has no (finite) points");
  if (ref_cloud->empty()) throw InputError("map quality: the reference has no (finite) points");
  MapQuality q;
  q.threshold_m = threshold_m;
  q.map_points = map_cloud->size();
  q.reference_points = ref_cloud->size();

  pcl::KdTreeFLANN<pcl::PointXYZ> ref_tree, map_tree;
  ref_tree.setInputCloud(ref_cloud);
  map_tree.setInputCloud(map_cloud);
  q.map_errors_m = nearestDistances(ref_tree, *map_cloud);
  const std::vector<float> ref_to_map = nearestDistances(map_tree, *ref_cloud);

  double sum = 0;
  std::size_t close = 0;
  for (float d : q.map_errors_m) {
    sum += d;
    close += d <= threshold_m;
  }
  q.accuracy_mean_m = sum / static_cast<double>(q.map_errors_m.size());
  q.accuracy_median_m = percentile(q.map_errors_m, 50.0);
  q.accuracy_p90_m = percentile(q.map_errors_m, 90.0);
  q.precision = static_cast<double>(close) / static_cast<double>(q.map_errors_m.size());
  std::size_t covered = 0;
  for (float d : ref_to_map) covered += d <= threshold_m;
  q.completeness = static_cast<double>(covered) / static_cast<double>(ref_to_map.size());
  q.fscore = q.precision + q.completeness > 0
                 ? 2 * q.precision * q.completeness / (q.precision + q.completeness)
                 : 0.0;
  q.map_samples.reserve(map_cloud->size());
  for (const auto& p : map_cloud->points) q.map_samples.emplace_back(p.x, p.y, p.z);
  return q;
}

MapQuality evaluateMap(const TriangleMesh& map, const TriangleMesh& reference,
                       const MapQualityOptions& options) {
  const std::string problem = options.validate();
  if (!problem.empty()) throw ConfigError("map quality: " + problem);
  const std::vector<Eigen::Vector3f> map_pts =
      options.map_samples > 0 ? sampleSurface(map, options.map_samples, options.seed + 1)
                              : map.vertices.points;
  const std::vector<Eigen::Vector3f> ref_pts =
      sampleSurface(reference, options.reference_samples, options.seed);
  return evaluateMapPoints(map_pts, ref_pts, options.threshold_m);
}

std::array<std::uint8_t, 3> errorColor(float distance_m, float max_m) {
  const float t = std::clamp(max_m > 0 ? distance_m / max_m : 1.0f, 0.0f, 1.0f);
  // Piecewise-linear "jet": blue -> cyan -> green -> yellow -> red.
  const float r = std::clamp(std::min(4 * t - 1.5f, -4 * t + 4.5f), 0.0f, 1.0f);
  const float g = std::clamp(std::min(4 * t - 0.5f, -4 * t + 3.5f), 0.0f, 1.0f);
  const float b = std::clamp(std::min(4 * t + 0.5f, -4 * t + 2.5f), 0.0f, 1.0f);
  return {static_cast<std::uint8_t>(255 * r + 0.5f), static_cast<std::uint8_t>(255 * g + 0.5f),
          static_cast<std::uint8_t>(255 * b + 0.5f)};
}

}  // namespace mapfuse::mapping
