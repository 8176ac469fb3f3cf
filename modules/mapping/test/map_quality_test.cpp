// Map quality: a shifted copy gives the shift, completeness counts the covered part, uniform
// area sampling, brute-force oracle for the kd-tree distances, and the error colour map.
#include <random>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/map_quality.hpp"

namespace mapfuse::mapping {
namespace {

/// A 1 m x 1 m grid of points on z = 0, spacing `step`.
std::vector<Eigen::Vector3f> grid(float step, float x_max = 1.0f) {
  std::vector<Eigen::Vector3f> out;
  for (float x = 0; x <= x_max + 1e-6f; x += step)
    for (float y = 0; y <= 1.0f + 1e-6f; y += step) out.emplace_back(x, y, 0.0f);
  return out;
}

TEST(MapQuality, ShiftedCopyGivesTheShift) {
  const auto reference = grid(0.01f);
  auto map = reference;
  for (auto& p : map) p.z() += 0.005f;
  const MapQuality q = evaluateMapPoints(map, reference, 0.01);
  EXPECT_NEAR(q.accuracy_mean_m, 0.005, 1e-6);
  EXPECT_NEAR(q.accuracy_median_m, 0.005, 1e-6);
  EXPECT_NEAR(q.accuracy_p90_m, 0.005, 1e-6);
  EXPECT_DOUBLE_EQ(q.completeness, 1.0);
  EXPECT_DOUBLE_EQ(q.precision, 1.0);
  EXPECT_DOUBLE_EQ(q.fscore, 1.0);
  EXPECT_EQ(q.map_points, map.size());
  EXPECT_EQ(q.reference_points, reference.size());
  // Below the shift nothing counts.
  const MapQuality tight = evaluateMapPoints(map, reference, 0.004);
  EXPECT_DOUBLE_EQ(tight.completeness, 0.0);
  EXPECT_DOUBLE_EQ(tight.precision, 0.0);
}

TEST(MapQuality, CompletenessIsTheCoveredFraction) {
  const auto reference = grid(0.01f);    // x in [0, 1]
  const auto map = grid(0.01f, 0.495f);  // x in [0, 0.49]: half of the reference
  const MapQuality q = evaluateMapPoints(map, reference, 0.0201);
  // Reference columns x <= 0.51 are within 2 cm of the map: 52 of 101.
  EXPECT_NEAR(q.completeness, 52.0 / 101.0, 1e-9);
  EXPECT_DOUBLE_EQ(q.accuracy_mean_m, 0.0);
  EXPECT_DOUBLE_EQ(q.precision, 1.0);
}

TEST(MapQuality, KdTreeDistancesMatchBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> map(300), ref(500);
  for (auto& p : map) p = {u(rng), u(rng), u(rng)};
  for (auto& p : ref) p = {u(rng), u(rng), u(rng)};
  const MapQuality q = evaluateMapPoints(map, ref, 0.1);
  ASSERT_EQ(q.map_errors_m.size(), map.size());
  double mean = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    float best = 1e9f;
    for (const auto& r : ref) best = std::min(best, (r - map[i]).norm());
    EXPECT_NEAR(q.map_errors_m[i], best, 1e-5);
    mean += best;
  }
  EXPECT_NEAR(q.accuracy_mean_m, mean / map.size(), 1e-6);
}

TEST(MapQuality, PointsOnTheSurfaceScoreZeroDespiteTheSampleGaps) {
  // A 2 m x 1 m plate (two faces of a box corner: the floor z = 0 and a wall x = 0) sampled like
  // the room's reference (~6 mm apart), and a map of other points exactly on the same faces:
  // their distance to the surface is 0, to the nearest sample it is about half the gap.
  TriangleMesh corner;
  corner.vertices.points = {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}, {0, 0, 1}, {0, 1, 1}};
  corner.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 5}, {0, 5, 4}};
  const auto reference = sampleSurface(corner, 90000, 1);  // 3 m², one sample per 33 mm²
  const auto map = sampleSurface(corner, 20000, 2);
  const MapQuality q = evaluateMapPoints(map, reference, 0.02);
  EXPECT_GT(q.sample_accuracy_median_m, 0.002);  // the old figure: the gaps, not the map
  EXPECT_LT(q.accuracy_median_m, 1e-4);
  // Near the edge x = 0 the samples are not planar: the nearest-sample distance, so p90 > 0.
  EXPECT_LE(q.accuracy_p90_m, q.sample_accuracy_p90_m);
  EXPECT_DOUBLE_EQ(q.precision, 1.0);
  // Points 5 mm above the floor are 5 mm off, however the samples fall.
  auto lifted = map;
  std::vector<Eigen::Vector3f> floor_points;
  for (auto p : lifted)
    if (p.z() < 1e-6f && p.x() > 0.1f) floor_points.push_back(p + Eigen::Vector3f(0, 0, 0.005f));
  const MapQuality l = evaluateMapPoints(floor_points, reference, 0.02);
  EXPECT_NEAR(l.accuracy_median_m, 0.005, 2e-4);
  EXPECT_GT(l.sample_accuracy_median_m, 0.0053);
  // Beyond the plate's far edge (x = 2) on its plane: the distance beyond the samples counts
  // (less about one sample gap).
  const MapQuality beyond = evaluateMapPoints({{2.05f, 0.5f, 0.0f}}, reference, 0.02);
  EXPECT_GT(beyond.accuracy_median_m, 0.038);
  EXPECT_LE(beyond.accuracy_median_m, 0.05);
  // neighbours = 0 is the nearest-sample distance.
  const MapQuality old = evaluateMapPoints(map, reference, 0.02, SurfaceDistanceOptions{0, 0.001});
  EXPECT_DOUBLE_EQ(old.accuracy_median_m, q.sample_accuracy_median_m);
  EXPECT_DOUBLE_EQ(old.accuracy_median_m, old.sample_accuracy_median_m);
}

TEST(MapQuality, OutliersArePointsFarFromEverySurface) {
  // A floor of map points on the reference and a few "robot" points 0.09-0.5 m above it: the
  // ones beyond the outlier distance (10 cm) are counted, the 9 cm one and the floor are not.
  const auto reference = grid(0.01f);
  auto map = grid(0.02f);
  const std::size_t floor_points = map.size();
  for (float z : {0.09f, 0.11f, 0.3f, 0.5f}) map.emplace_back(0.5f, 0.5f, z);
  const MapQuality q = evaluateMapPoints(map, reference, 0.02);
  EXPECT_DOUBLE_EQ(q.outlier_distance_m, 0.10);
  EXPECT_EQ(q.outliers, 3u);
  EXPECT_NEAR(q.outlier_fraction, 3.0 / static_cast<double>(floor_points + 4), 1e-12);
  // Another distance, and the count alone against a reference (the whole one of a cropped run).
  EXPECT_EQ(evaluateMapPoints(map, reference, 0.02, {}, 0.4).outliers, 1u);
  EXPECT_EQ(countOutliers(map, reference, 0.10), 3u);
  EXPECT_EQ(countOutliers(map, reference, 0.05, SurfaceDistanceOptions{0, 0.001}), 4u);
  EXPECT_EQ(countOutliers({}, reference, 0.1), 0u);
  EXPECT_THROW(countOutliers(map, {}, 0.1), InputError);
  MapQualityOptions o;
  o.outlier_distance_m = 0;
  EXPECT_NE(o.validate(), "");
}

TEST(MapQuality, MeshSamplesAreUniformByArea) {
  // Two triangles in z = 0: one of area 1.5 (x < 0), one of area 0.5 (x > 0).
  TriangleMesh mesh;
  mesh.vertices.points = {{-1.5f, 0, 0}, {0, 0, 0}, {0, 2, 0}, {0.5f, 0, 0}, {0, 2.0f, 0}};
  mesh.triangles = {{0, 1, 2}, {1, 3, 4}};
  const auto samples = sampleSurface(mesh, 20000, 3);
  ASSERT_EQ(samples.size(), 20000u);
  std::size_t left = 0;
  for (const auto& p : samples) {
    left += p.x() < 0;
    EXPECT_FLOAT_EQ(p.z(), 0.0f);
    EXPECT_GE(p.y(), -1e-6f);
  }
  EXPECT_NEAR(left / 20000.0, 0.75, 0.01);
  EXPECT_EQ(sampleSurface(mesh, 100, 3), sampleSurface(mesh, 100, 3));  // seeded
}

TEST(MapQuality, MeshAgainstMeshAndErrors) {
  TriangleMesh plane;
  plane.vertices.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  plane.triangles = {{0, 1, 2}, {0, 2, 3}};
  TriangleMesh lifted = plane;
  for (auto& p : lifted.vertices.points) p.z() = 0.01f;
  MapQualityOptions o;
  o.reference_samples = 200000;
  o.map_samples = 50000;
  const MapQuality q = evaluateMap(lifted, plane, o);
  EXPECT_NEAR(q.accuracy_median_m, 0.01, 5e-4);
  EXPECT_GT(q.completeness, 0.999);
  o.threshold_m = -1;
  EXPECT_THROW(evaluateMap(lifted, plane, o), ConfigError);
  EXPECT_THROW(evaluateMapPoints({}, grid(0.1f), 0.01), InputError);
  EXPECT_THROW(evaluateMapPoints(grid(0.1f), {}, 0.01), InputError);
}

TEST(MapQuality, ErrorColoursRunFromBlueToRed) {
  EXPECT_EQ(errorColor(0.0f, 0.02f), (std::array<std::uint8_t, 3>{0, 0, 128}));
  EXPECT_EQ(errorColor(0.02f, 0.02f), (std::array<std::uint8_t, 3>{128, 0, 0}));
  EXPECT_EQ(errorColor(1.0f, 0.02f), errorColor(0.02f, 0.02f));  // clamped
  const auto mid = errorColor(0.01f, 0.02f);
  EXPECT_GT(mid[1], 200);  // green in the middle
}

/// A camera at (0, 0, -2) looking along +z (Kinect intrinsics, 64x48 to keep it small) at the
/// plane z = 0; the left half of the image is blocked by something at depth 1 m.
struct SeenScene {
  Intrinsics K{52.5, 52.5, 31.5, 23.5, 64, 48};
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d(Eigen::Translation3d(0, 0, -2));
  DepthImage depth{64, 48, 2.0f};
  SeenScene() {
    for (int v = 0; v < 48; ++v)
      for (int u = 0; u < 32; ++u) depth.at(u, v) = 1.0f;
    depth.at(50, 20) = 0.0f;  // one dropout
  }
};

TEST(MapQuality, SeenKeepsWhatTheDepthMeasured) {
  const SeenScene s;
  // Plane samples where pixel columns land: u = 52.5 x / 2 + 31.5 (x = 0.6 -> u = 47.25).
  const std::vector<Eigen::Vector3f> samples = {
      {0.6f, 0.0f, 0.0f},   // right half, on the measured surface: seen
      {-0.6f, 0.0f, 0.0f},  // left half, behind the 1 m blocker: occluded
      {0.6f, 0.0f, 0.5f},   // right half, 0.5 m behind the measured surface: not seen
      {3.0f, 0.0f, 0.0f},   // outside the image
      {0.0f, 0.0f, -3.0f},  // behind the camera
      {(50 - 31.5f) * 2 / 52.5f, (20 - 23.5f) * 2 / 52.5f, 0.0f},  // on the dropout pixel
      {0.6f, 0.0f, 0.035f},  // within 0.02 + 5e-3 * 2.035^2 = 0.0407 of the measurement: seen
      {0.6f, 0.0f, 0.05f},   // beyond it: not seen
  };
  std::vector<std::uint16_t> count(samples.size(), 0);
  SeenOptions o;
  o.tolerance_m = 0.02;
  o.tolerance_per_m2 = 5e-3;
  EXPECT_EQ(accumulateSeen(samples, s.depth, s.K, s.T_world_camera, o, count), 2u);
  EXPECT_EQ(count, (std::vector<std::uint16_t>{1, 0, 0, 0, 0, 0, 1, 0}));
  // A second view counts again; min_views 2 then keeps both, a max depth below 2 m none.
  accumulateSeen(samples, s.depth, s.K, s.T_world_camera, o, count);
  o.min_views = 2;
  EXPECT_EQ(keepSeen(samples, count, o).size(), 2u);
  o.min_views = 3;
  EXPECT_TRUE(keepSeen(samples, count, o).empty());
  SeenOptions near = o;
  near.max_depth_m = 1.5;
  std::vector<std::uint16_t> none(samples.size(), 0);
  EXPECT_EQ(accumulateSeen(samples, s.depth, s.K, s.T_world_camera, near, none), 0u);
  // Wrong sizes and options are errors.
  std::vector<std::uint16_t> short_count(2, 0);
  EXPECT_THROW(accumulateSeen(samples, s.depth, s.K, s.T_world_camera, o, short_count), InputError);
  SeenOptions bad = o;
  bad.min_views = 0;
  EXPECT_THROW(accumulateSeen(samples, s.depth, s.K, s.T_world_camera, bad, count), ConfigError);
  EXPECT_THROW(accumulateSeen(samples, DepthImage(10, 10, 1.0f), s.K, s.T_world_camera, o, count),
               InputError);
}

TEST(MapQuality, SeenCullsTheHiddenBackFaceOfAThinBoard) {
  // A board 2.5 cm thick, 2 m in front of the camera: its front face (z = 0, facing the camera)
  // and its back face (z = 0.025, facing away) both lie within the depth band of rule 3
  // (1 cm + 2.5e-3 z^2 = 2.0 cm at 2 m ... 2.5 cm with the test's wider band), so by depth alone
  // the hidden back face counts as seen. The faces' normals tell them apart.
  const SeenScene s;
  const TriangleMesh board = [] {
    TriangleMesh m;
    const std::array<std::array<float, 2>, 4> corners{
        {{0.2f, -0.3f}, {0.9f, -0.3f}, {0.9f, 0.3f}, {0.2f, 0.3f}}};
    for (const float z : {0.0f, 0.025f})
      for (const auto& c : corners) m.vertices.points.emplace_back(c[0], c[1], z);
    m.vertices.colors.resize(m.vertices.points.size(), {0, 0, 0});
    m.triangles = {{0, 2, 1},
                   {0, 3, 2},  // front, normal -z (towards the camera)
                   {4, 5, 6},
                   {4, 6, 7}};  // back, normal +z
    return m;
  }();
  std::vector<Eigen::Vector3f> normals;
  const std::vector<Eigen::Vector3f> samples = sampleSurface(board, 400, 7, &normals);
  ASSERT_EQ(normals.size(), samples.size());
  EXPECT_EQ(samples, sampleSurface(board, 400, 7));  // the same samples with or without normals
  SeenOptions o;
  o.tolerance_m = 0.02;
  o.tolerance_per_m2 = 5e-3;
  std::vector<std::uint16_t> two_sided(samples.size(), 0), culled(samples.size(), 0);
  accumulateSeen(samples, s.depth, s.K, s.T_world_camera, o, two_sided);
  accumulateSeen(samples, s.depth, s.K, s.T_world_camera, o, culled, &normals);
  std::size_t front = 0, back = 0, front_seen = 0, back_seen_two_sided = 0, back_seen = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const bool is_front = samples[i].z() < 0.01f;
    EXPECT_NEAR(normals[i].z(), is_front ? -1.0f : 1.0f, 1e-5f);
    (is_front ? front : back)++;
    if (is_front)
      front_seen += culled[i];
    else
      back_seen_two_sided += two_sided[i], back_seen += culled[i];
  }
  ASSERT_GT(front, 100u);
  ASSERT_GT(back, 100u);
  EXPECT_GT(front_seen, front * 9 / 10);          // the dropout pixel aside
  EXPECT_GT(back_seen_two_sided, back * 9 / 10);  // the defect of depth alone
  EXPECT_EQ(back_seen, 0u);
  std::vector<Eigen::Vector3f> short_normals(3);
  EXPECT_THROW(accumulateSeen(samples, s.depth, s.K, s.T_world_camera, o, culled, &short_normals),
               InputError);
}

}  // namespace
}  // namespace mapfuse::mapping
