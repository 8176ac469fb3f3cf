#include "mapfuse/mapping/map_quality.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/stats.hpp"

namespace mapfuse::mapping {

std::string MapQualityOptions::validate() const {
  if (!(threshold_m > 0.0) || !std::isfinite(threshold_m))
    return "threshold_m must be > 0 (got " + std::to_string(threshold_m) + ")";
  if (reference_samples < 1) return "reference_samples must be >= 1";
  if (!(outlier_distance_m > 0.0) || !std::isfinite(outlier_distance_m))
    return "outlier_distance_m must be > 0 (got " + std::to_string(outlier_distance_m) + ")";
  if (surface.neighbours < 0 || surface.neighbours == 1 || surface.neighbours == 2 ||
      surface.neighbours > 64)
    return "surface.neighbours must be 0 (nearest sample) or in [3, 64]";
  if (!(surface.max_rms_m >= 0.0) || !std::isfinite(surface.max_rms_m))
    return "surface.max_rms_m must be >= 0";
  return "";
}

std::vector<Eigen::Vector3f> sampleSurface(const TriangleMesh& mesh, std::size_t count,
                                           std::uint64_t seed,
                                           std::vector<Eigen::Vector3f>* normals) {
  const auto& P = mesh.vertices.points;
  if (normals) normals->clear();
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
  if (normals) normals->reserve(count);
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
    if (normals) normals->push_back((P[t[1]] - P[t[0]]).cross(P[t[2]] - P[t[0]]).normalized());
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

/// Distance from every query point to the reference surface (SurfaceDistanceOptions); `nearest`
/// gets the distance to the nearest sample.
std::vector<float> surfaceDistances(const pcl::KdTreeFLANN<pcl::PointXYZ>& tree,
                                    const Cloud& reference, const Cloud& queries,
                                    const SurfaceDistanceOptions& o, std::vector<float>& nearest) {
  const int k = std::min<int>(o.neighbours, static_cast<int>(reference.size()));
  nearest.resize(queries.size());
  std::vector<float> out(queries.size());
  pcl::Indices idx(static_cast<std::size_t>(std::max(1, k)));
  std::vector<float> sq(idx.size());
  const double max_var = o.max_rms_m * o.max_rms_m;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Eigen::Vector3d p = queries[i].getVector3fMap().cast<double>();
    const int found = tree.nearestKSearch(queries[i], std::max(1, k), idx, sq);
    const float d_nearest = std::sqrt(sq[0]);
    nearest[i] = d_nearest;
    out[i] = d_nearest;
    if (k < 3 || found < 3) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int j = 0; j < found; ++j) c += reference[idx[j]].getVector3fMap().cast<double>();
    c /= found;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int j = 0; j < found; ++j) {
      const Eigen::Vector3d e = reference[idx[j]].getVector3fMap().cast<double>() - c;
      C += e * e.transpose();
    }
    C /= found;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(C);
    if (!(eig.eigenvalues()(0) <= max_var)) continue;  // not one plane: keep the sample distance
    const Eigen::Vector3d n = eig.eigenvectors().col(0);
    // The foot of p on the plane must lie among the samples: beyond them (the edge of a face, of
    // the seen crop) the distance grows again by how far beyond. On the surface a point's
    // nearest sample lies within about 1/sqrt(density) = twice the samples' mean spacing (for
    // uniform samples farther in 4 % of places, and then by little).
    const auto tangential = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      const Eigen::Vector3d e = a - b;
      return (e - n.dot(e) * n).norm();
    };
    double nearest_foot = std::numeric_limits<double>::infinity(), spacing = 0;
    for (int j = 0; j < found; ++j) {
      const Eigen::Vector3d s = reference[idx[j]].getVector3fMap().cast<double>();
      nearest_foot = std::min(nearest_foot, tangential(p, s));
      double nn = std::numeric_limits<double>::infinity();
      for (int l = 0; l < found; ++l)
        if (l != j)
          nn = std::min(nn, (reference[idx[l]].getVector3fMap().cast<double>() - s).norm());
      spacing += nn;
    }
    const double gap = 2.0 * spacing / found;
    const double normal = n.dot(p - c);
    const double beyond = std::max(0.0, nearest_foot - gap);
    out[i] = std::min(d_nearest, static_cast<float>(std::sqrt(normal * normal + beyond * beyond)));
  }
  return out;
}

}  // namespace

MapQuality evaluateMapPoints(const std::vector<Eigen::Vector3f>& map,
                             const std::vector<Eigen::Vector3f>& reference, double threshold_m,
                             const SurfaceDistanceOptions& surface, double outlier_distance_m) {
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
  std::vector<float> to_sample;
  q.map_errors_m = surfaceDistances(ref_tree, *ref_cloud, *map_cloud, surface, to_sample);
  const std::vector<float> ref_to_map = nearestDistances(map_tree, *ref_cloud);
  double sample_sum = 0;
  for (float d : to_sample) sample_sum += d;
  q.sample_accuracy_mean_m = sample_sum / static_cast<double>(to_sample.size());
  q.sample_accuracy_median_m = percentile(to_sample, 50.0);
  q.sample_accuracy_p90_m = percentile(to_sample, 90.0);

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
  q.outlier_distance_m = outlier_distance_m;
  q.outliers =
      static_cast<std::size_t>(std::count_if(q.map_errors_m.begin(), q.map_errors_m.end(),
                                             [&](float d) { return d > outlier_distance_m; }));
  q.outlier_fraction = static_cast<double>(q.outliers) / static_cast<double>(q.map_errors_m.size());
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
  return evaluateMapPoints(map_pts, ref_pts, options.threshold_m, options.surface,
                           options.outlier_distance_m);
}

std::size_t countOutliers(const std::vector<Eigen::Vector3f>& map,
                          const std::vector<Eigen::Vector3f>& reference, double distance_m,
                          const SurfaceDistanceOptions& surface) {
  const auto map_cloud = toPcl(map), ref_cloud = toPcl(reference);
  if (ref_cloud->empty()) throw InputError("map outliers: the reference has no (finite) points");
  if (map_cloud->empty()) return 0;
  pcl::KdTreeFLANN<pcl::PointXYZ> ref_tree;
  ref_tree.setInputCloud(ref_cloud);
  std::vector<float> nearest;
  const std::vector<float> d = surfaceDistances(ref_tree, *ref_cloud, *map_cloud, surface, nearest);
  return static_cast<std::size_t>(
      std::count_if(d.begin(), d.end(), [&](float x) { return x > distance_m; }));
}

std::string SeenOptions::validate() const {
  if (!(tolerance_m >= 0.0) || !std::isfinite(tolerance_m)) return "tolerance_m must be >= 0";
  if (!(tolerance_per_m2 >= 0.0) || !std::isfinite(tolerance_per_m2))
    return "tolerance_per_m2 must be >= 0";
  if (!(min_depth_m >= 0.0)) return "min_depth_m must be >= 0";
  if (!(max_depth_m >= 0.0)) return "max_depth_m must be >= 0 (0: no limit)";
  if (max_depth_m > 0.0 && !(max_depth_m > min_depth_m)) return "max_depth_m must be > min_depth_m";
  if (min_views < 1) return "min_views must be >= 1";
  return "";
}

std::size_t accumulateSeen(const std::vector<Eigen::Vector3f>& samples, const DepthImage& depth,
                           const Intrinsics& K, const Eigen::Isometry3d& T_world_camera,
                           const SeenOptions& o, std::vector<std::uint16_t>& seen_count,
                           const std::vector<Eigen::Vector3f>* normals) {
  const std::string problem = o.validate();
  if (!problem.empty()) throw ConfigError("seen reference: " + problem);
  if (seen_count.size() != samples.size())
    throw InputError("seen reference: one count per sample expected");
  if (normals && normals->size() != samples.size())
    throw InputError("seen reference: one normal per sample expected");
  if (depth.width() != K.width || depth.height() != K.height)
    throw InputError("seen reference: depth image is " + std::to_string(depth.width()) + "x" +
                     std::to_string(depth.height()) + ", intrinsics say " +
                     std::to_string(K.width) + "x" + std::to_string(K.height));
  const Eigen::Isometry3f T_camera_world = T_world_camera.inverse().cast<float>();
  const Eigen::Matrix3f R = T_camera_world.linear();
  const Eigen::Vector3f t = T_camera_world.translation();
  const float fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy);
  const float cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
  const float d_min = static_cast<float>(o.min_depth_m);
  const float d_max = o.max_depth_m > 0 ? static_cast<float>(o.max_depth_m)
                                        : std::numeric_limits<float>::infinity();
  const float tol0 = static_cast<float>(o.tolerance_m);
  const float tol2 = static_cast<float>(o.tolerance_per_m2);
  const float w = static_cast<float>(K.width), h = static_cast<float>(K.height);
  std::size_t seen = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector3f q = R * samples[i] + t;
    if (!(q.z() > 0.0f)) continue;
    // Nearest pixel: round(u) in [0, w) <=> u in [-0.5, w - 0.5).
    const float u = fx * q.x() / q.z() + cx + 0.5f, v = fy * q.y() / q.z() + cy + 0.5f;
    if (!(u >= 0.0f && u < w && v >= 0.0f && v < h)) continue;
    const float d = depth.at(static_cast<int>(u), static_cast<int>(v));
    if (!(d > 0.0f) || !std::isfinite(d) || d < d_min || d > d_max) continue;
    if (std::abs(d - q.z()) > tol0 + tol2 * q.z() * q.z()) continue;
    // Rule 4: the face must look at the camera (the camera is at -q from the sample).
    if (normals && !((R * (*normals)[i]).dot(q) < 0.0f)) continue;
    ++seen;
    if (seen_count[i] < std::numeric_limits<std::uint16_t>::max()) ++seen_count[i];
  }
  return seen;
}

std::vector<Eigen::Vector3f> keepSeen(const std::vector<Eigen::Vector3f>& samples,
                                      const std::vector<std::uint16_t>& seen_count,
                                      const SeenOptions& options) {
  if (seen_count.size() != samples.size())
    throw InputError("seen reference: one count per sample expected");
  std::vector<Eigen::Vector3f> out;
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (seen_count[i] >= options.min_views) out.push_back(samples[i]);
  return out;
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
