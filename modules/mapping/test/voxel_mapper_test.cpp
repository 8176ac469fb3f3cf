// Voxel mapper: analytic planes and a ray-cast box against a brute-force binning oracle, pose
// handling, input errors, bounded memory, colour modes, registry wiring and one real frame.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <tuple>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/builtins.hpp"
#include "mapfuse/mapping/voxel_mapper.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::mapping {
namespace {

// 40x20 image, fx = fy = 100 and the principal point at (-0.5, -0.5): at depth 1 pixel u sees
// x = (u + 0.5) / 100, so with 5 cm voxels each voxel holds 5x5 pixels and no point lies near a
// voxel boundary.
Frame planeFrame(float depth_m, std::array<std::uint8_t, 3> rgb = {200, 100, 50}) {
  Frame f;
  f.intrinsics = Intrinsics{100.0, 100.0, -0.5, -0.5, 40, 20};
  f.depth = DepthImage(40, 20, depth_m);
  f.color = ColorImage(40, 20);
  for (int v = 0; v < 20; ++v)
    for (int u = 0; u < 40; ++u)
      for (int c = 0; c < 3; ++c) f.color.at(u, v, c) = rgb[c];
  return f;
}

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

VoxelMapperParams leaf(double size_m) {
  VoxelMapperParams p;
  p.leaf_size_m = size_m;
  return p;
}

TEST(VoxelMapper, PlaneGivesOneVoxelPerFiveByFivePixelsAtTheirCentres) {
  VoxelMapper mapper(leaf(0.05));
  // World z = 1.025, the middle of voxel layer 20.
  mapper.integrate(planeFrame(1.0f), translation(0, 0, 0.025));
  const auto stats = mapper.stats();
  EXPECT_EQ(stats.frames_integrated, 1u);
  EXPECT_EQ(stats.points_inserted, 800u);
  EXPECT_EQ(stats.cells, 32u);  // 8 x 4 voxels
  const auto cloud = mapper.extractPointCloud();
  ASSERT_EQ(cloud.size(), 32u);
  ASSERT_EQ(cloud.colors.size(), 32u);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.points[i];
    // Sorted by key: x major, then y.
    const int ix = static_cast<int>(i / 4), iy = static_cast<int>(i % 4);
    EXPECT_NEAR(p.x(), 0.05 * ix + 0.025, 1e-5);
    EXPECT_NEAR(p.y(), 0.05 * iy + 0.025, 1e-5);
    EXPECT_NEAR(p.z(), 1.025, 1e-5);
    EXPECT_EQ(cloud.colors[i], (std::array<std::uint8_t, 3>{200, 100, 50}));
  }
}

TEST(VoxelMapper, DepthRangeAndStrideSelectPixels) {
  auto frame = planeFrame(1.0f);
  frame.depth.at(0, 0) = 0.0f;           // invalid
  frame.depth.at(1, 0) = std::nanf("");  // invalid
  frame.depth.at(2, 0) = 0.2f;           // nearer than min_depth_m
  frame.depth.at(3, 0) = 5.0f;           // farther than max_depth_m
  VoxelMapper mapper(leaf(0.05));
  mapper.integrate(frame, translation(0, 0, 0.025));
  EXPECT_EQ(mapper.stats().points_inserted, 796u);
  EXPECT_EQ(mapper.stats().cells, 32u);

  auto strided = leaf(0.05);
  strided.pixel_stride = 5;
  VoxelMapper sparse(strided);
  sparse.integrate(planeFrame(1.0f), translation(0, 0, 0.025));
  EXPECT_EQ(sparse.stats().points_inserted, 32u);  // one pixel per 5x5 block
  EXPECT_EQ(sparse.stats().cells, 32u);
}

TEST(VoxelMapper, MinPointsPerVoxelFiltersExtraction) {
  auto p = leaf(0.05);
  p.min_points_per_voxel = 25;
  VoxelMapper keep(p);
  keep.integrate(planeFrame(1.0f), translation(0, 0, 0.025));
  EXPECT_EQ(keep.extractPointCloud().size(), 32u);
  p.min_points_per_voxel = 26;
  VoxelMapper drop(p);
  drop.integrate(planeFrame(1.0f), translation(0, 0, 0.025));
  EXPECT_EQ(drop.stats().cells, 32u);
  EXPECT_TRUE(drop.extractPointCloud().empty());
}

TEST(VoxelMapper, PointsTransformWithThePose) {
  // A quarter turn about z plus a translation by whole voxels maps the grid onto itself, so the
  // centroids must transform exactly.
  Eigen::Isometry3d T = translation(0.30, -0.15, 0.025);
  T.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  VoxelMapper a(leaf(0.05)), b(leaf(0.05));
  a.integrate(planeFrame(1.0f), translation(0, 0, 0.025));
  b.integrate(planeFrame(1.0f), T);
  const auto ca = a.extractPointCloud(), cb = b.extractPointCloud();
  ASSERT_EQ(ca.size(), cb.size());
  const Eigen::Isometry3d T_b_a = T * translation(0, 0, 0.025).inverse();
  for (const auto& p : ca.points) {
    const Eigen::Vector3f q = (T_b_a * p.cast<double>()).cast<float>();
    double best = 1e9;
    for (const auto& r : cb.points) best = std::min(best, double((r - q).norm()));
    EXPECT_LT(best, 1e-5);
  }
}

// A depth image of an axis-aligned box ray-cast from an oblique camera, and a double-precision
// oracle that bins the same back-projected points.
struct BoxScene {
  // Faces off the 2 cm grid, so float and double put face points in the same voxels.
  Eigen::Vector3d lo{-0.307, -0.193, 1.503}, hi{0.291, 0.207, 2.109};
  Eigen::Isometry3d T_world_camera;
  Frame frame;

  BoxScene() {
    T_world_camera = Eigen::Isometry3d::Identity();
    T_world_camera.linear() = (Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    T_world_camera.translation() = Eigen::Vector3d(-0.6, 0.5, 0.1);
    frame.intrinsics = Intrinsics{160.0, 160.0, 79.5, 59.5, 160, 120};
    frame.depth = DepthImage(160, 120, 0.0f);
    const Eigen::Vector3d o = T_world_camera.translation();
    for (int v = 0; v < 120; ++v)
      for (int u = 0; u < 160; ++u) {
        const Eigen::Vector3d ray_c = frame.intrinsics.backProject(u, v, 1.0);
        const Eigen::Vector3d d = T_world_camera.linear() * ray_c;
        double t0 = 0, t1 = 1e9;
        for (int k = 0; k < 3; ++k) {
          double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
          if (a > b) std::swap(a, b);
          t0 = std::max(t0, a);
          t1 = std::min(t1, b);
        }
        if (t0 < t1) frame.depth.at(u, v) = static_cast<float>(t0);  // ray_c has z = 1
      }
  }

  double distanceToSurface(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d outside = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
    if (outside.norm() > 0) return outside.norm();
    return std::min((p - lo).minCoeff(), (hi - p).minCoeff());
  }
};

TEST(VoxelMapper, RayCastBoxMatchesBruteForceBinning) {
  BoxScene scene;
  const double leaf_m = 0.02;
  auto params = leaf(leaf_m);
  params.smooth_radius_px = 0;  // the oracle bins the raw depth
  VoxelMapper mapper(params);
  mapper.integrate(scene.frame, scene.T_world_camera);

  std::map<std::tuple<long, long, long>, std::pair<Eigen::Vector3d, int>> oracle;
  std::size_t valid = 0;
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u) {
      const double z = scene.frame.depth.at(u, v);
      if (z < 0.3 || z > 4.0) continue;
      ++valid;
      const Eigen::Vector3d p = scene.T_world_camera * scene.frame.intrinsics.backProject(u, v, z);
      auto [it, fresh] = oracle.try_emplace(
          {std::lround(std::floor(p.x() / leaf_m)), std::lround(std::floor(p.y() / leaf_m)),
           std::lround(std::floor(p.z() / leaf_m))},
          Eigen::Vector3d::Zero(), 0);
      auto& cell = it->second;
      cell.first += p;
      ++cell.second;
    }
  ASSERT_GT(valid, 2500u);
  EXPECT_EQ(mapper.stats().points_inserted, valid);
  // Float vs double may put a point that lies on a voxel face into the neighbour.
  const auto cells = static_cast<double>(mapper.stats().cells);
  EXPECT_NEAR(cells, static_cast<double>(oracle.size()), 0.01 * oracle.size());

  const auto cloud = mapper.extractPointCloud();
  int matched = 0, on_front = 0, on_side = 0, on_top = 0;
  for (const auto& p : cloud.points) {
    on_front += std::abs(p.z() - scene.lo.z()) < 1e-3;
    on_side += std::abs(p.x() - scene.lo.x()) < 1e-3;
    on_top += std::abs(p.y() - scene.hi.y()) < 1e-3;
    EXPECT_LT(scene.distanceToSurface(p.cast<double>()), 0.87 * leaf_m);
    const auto key = std::make_tuple(std::lround(std::floor(p.x() / leaf_m)),
                                     std::lround(std::floor(p.y() / leaf_m)),
                                     std::lround(std::floor(p.z() / leaf_m)));
    auto it = oracle.find(key);
    if (it != oracle.end() &&
        (it->second.first / it->second.second - p.cast<double>()).norm() < 1e-4)
      ++matched;
  }
  EXPECT_GT(matched, 0.98 * cloud.size());
  // The oblique camera sees three faces of the box.
  EXPECT_GT(on_front, 100);
  EXPECT_GT(on_side, 100);
  EXPECT_GT(on_top, 100);
}

TEST(VoxelMapper, ASnapshotExtractsTheMapAsItWasWhenTaken) {
  // The live server takes a snapshot on its fusion thread and extracts it on the publisher's
  // while the map goes on: the same points as the map's own extraction then, not what the map
  // holds later.
  BoxScene scene;
  VoxelMapper map(leaf(0.02));
  map.integrate(scene.frame, scene.T_world_camera);
  const PointCloudRGB before = map.extractPointCloud();
  const std::unique_ptr<Mapper> frozen = map.snapshot();
  ASSERT_NE(frozen, nullptr);
  map.integrate(planeFrame(1.7f, {20, 200, 90}), translation(-0.2, 0.0, 0.0));
  ASSERT_GT(map.extractPointCloud().size(), before.size());
  const PointCloudRGB cloud = frozen->extractPointCloud();
  ASSERT_EQ(cloud.size(), before.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_EQ(cloud.points[i], before.points[i]) << i;
    ASSERT_EQ(cloud.colors[i], before.colors[i]) << i;
  }
  EXPECT_THROW(frozen->integrate(scene.frame, scene.T_world_camera), ConfigError);
}

TEST(VoxelMapper, AFrameTakenOutAndIntegratedAtANewPoseGivesTheMapBuiltAtThatPose) {
  // The live map's re-integration: a keyframe integrated at one pose, then moved.
  BoxScene scene;
  const Frame other = planeFrame(1.7f, {20, 200, 90});
  const Eigen::Isometry3d T_other = translation(-0.2, 0.0, 0.0);
  Eigen::Isometry3d moved = scene.T_world_camera;
  moved.translation() += Eigen::Vector3d(0.031, -0.012, 0.02);
  VoxelMapper live(leaf(0.02)), scratch(leaf(0.02));
  ASSERT_TRUE(live.canDeintegrate());
  live.integrate(other, T_other);
  live.integrate(scene.frame, scene.T_world_camera);
  live.deintegrate(scene.frame, scene.T_world_camera);
  live.integrate(scene.frame, moved);
  scratch.integrate(other, T_other);
  scratch.integrate(scene.frame, moved);
  EXPECT_EQ(live.stats().frames_integrated, 2u);
  EXPECT_EQ(live.stats().points_inserted, scratch.stats().points_inserted);
  const PointCloudRGB a = live.extractPointCloud(), b = scratch.extractPointCloud();
  ASSERT_EQ(a.size(), b.size());
  std::size_t colour_diffs = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_LT((a.points[i] - b.points[i]).norm(), 1e-5f) << i;  // float sums: rounding only
    colour_diffs += a.colors[i] != b.colors[i];
  }
  EXPECT_EQ(colour_diffs, 0u);

  // Taken out alone: nothing is left of it.
  VoxelMapper once(leaf(0.02));
  once.integrate(scene.frame, scene.T_world_camera);
  once.deintegrate(scene.frame, scene.T_world_camera);
  EXPECT_EQ(once.extractPointCloud().size(), 0u);

  VoxelMapperParams latest = leaf(0.02);
  latest.color_mode = ColorMode::kLatest;
  VoxelMapper no(latest);
  EXPECT_FALSE(no.canDeintegrate()) << "the latest colour cannot be taken back";
  EXPECT_THROW(no.deintegrate(scene.frame, scene.T_world_camera), ConfigError);
}

TEST(VoxelMapper, SmoothingKeepsExactSurfacesAndEdges) {
  // Noise-free box: the smoothed map stays on the faces (averaging along a face in image space is
  // unbiased to first order) and no point appears between the box and the background.
  BoxScene scene;
  VoxelMapper smooth(leaf(0.02));
  smooth.integrate(scene.frame, scene.T_world_camera);
  const auto cloud = smooth.extractPointCloud();
  ASSERT_GT(cloud.size(), 500u);
  for (const auto& p : cloud.points) EXPECT_LT(scene.distanceToSurface(p.cast<double>()), 0.0175);

  // A step edge: left half at 1.0 m, right half at 1.3 m; every smoothed point stays on its
  // plane.
  auto frame = planeFrame(1.0f);
  for (int v = 0; v < 20; ++v)
    for (int u = 20; u < 40; ++u) frame.depth.at(u, v) = 1.3f;
  VoxelMapper step(leaf(0.01));
  step.integrate(frame, Eigen::Isometry3d::Identity());
  for (const auto& p : step.extractPointCloud().points)
    EXPECT_TRUE(std::abs(p.z() - 1.0f) < 1e-4f || std::abs(p.z() - 1.3f) < 1e-4f) << p.z();
}

TEST(VoxelMapper, SmoothingCutsDepthNoise) {
  // A plane 2 m away with Kinect-like axial noise (1.4e-3 z^2 = 5.6 mm, seeded): averaging the
  // 5x5 neighbours brings the voxel centroids several times closer to the plane and the map
  // thinner (fewer voxels off the plane).
  Frame f;
  f.intrinsics = Intrinsics{525.0, 525.0, 159.5, 119.5, 320, 240};
  f.depth = DepthImage(320, 240, 0.0f);
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 1.4e-3f * 4.0f);
  for (int v = 0; v < 240; ++v)
    for (int u = 0; u < 320; ++u) f.depth.at(u, v) = 2.0f + noise(rng);
  auto raw_params = leaf(0.01);
  raw_params.smooth_radius_px = 0;
  VoxelMapper raw(raw_params), smooth(leaf(0.01));
  // World z = 2.005: the plane lies in the middle of a voxel layer.
  raw.integrate(f, translation(0, 0, 0.005));
  smooth.integrate(f, translation(0, 0, 0.005));
  auto medianError = [](const PointCloudRGB& c) {
    std::vector<float> e;
    for (const auto& p : c.points) e.push_back(std::abs(p.z() - 2.005f));
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    return e[e.size() / 2];
  };
  const auto raw_cloud = raw.extractPointCloud(), smooth_cloud = smooth.extractPointCloud();
  const float raw_err = medianError(raw_cloud), smooth_err = medianError(smooth_cloud);
  EXPECT_GT(raw_err, 0.003f);
  EXPECT_LT(smooth_err, 0.35f * raw_err);
  EXPECT_LT(smooth_cloud.size(), 0.8 * raw_cloud.size());
}

TEST(VoxelMapper, InvalidInputsThrowInputError) {
  VoxelMapper mapper(leaf(0.05));
  auto frame = planeFrame(1.0f);
  Eigen::Isometry3d nan_pose = translation(std::nan(""), 0, 0);
  EXPECT_THROW(mapper.integrate(frame, nan_pose), InputError);
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 1.1;
  EXPECT_THROW(mapper.integrate(frame, scaled), InputError);

  Frame empty = frame;
  empty.depth = DepthImage();
  EXPECT_THROW(mapper.integrate(empty, Eigen::Isometry3d::Identity()), InputError);

  Frame bad_k = frame;
  bad_k.intrinsics.fx = 0;
  EXPECT_THROW(mapper.integrate(bad_k, Eigen::Isometry3d::Identity()), InputError);
  Frame wrong_size = frame;
  wrong_size.intrinsics.width = 640;
  EXPECT_THROW(mapper.integrate(wrong_size, Eigen::Isometry3d::Identity()), InputError);

  EXPECT_EQ(mapper.stats().frames_integrated, 0u);
  EXPECT_EQ(mapper.stats().cells, 0u);
}

TEST(VoxelMapper, RepeatedFrameDoesNotGrowTheMap) {
  BoxScene scene;
  VoxelMapper mapper(leaf(0.01));
  mapper.integrate(scene.frame, scene.T_world_camera);
  const auto first = mapper.stats();
  const auto cloud1 = mapper.extractPointCloud();
  for (int i = 0; i < 20; ++i) mapper.integrate(scene.frame, scene.T_world_camera);
  const auto after = mapper.stats();
  EXPECT_EQ(after.cells, first.cells);
  EXPECT_EQ(after.memory_bytes, first.memory_bytes);
  EXPECT_EQ(after.frames_integrated, 21u);
  EXPECT_EQ(after.points_inserted, 21 * first.points_inserted);
  const auto cloud21 = mapper.extractPointCloud();
  ASSERT_EQ(cloud21.size(), cloud1.size());
  for (std::size_t i = 0; i < cloud1.size(); ++i)
    EXPECT_LT((cloud21.points[i] - cloud1.points[i]).norm(), 1e-5);
  EXPECT_EQ(mapper.times().all().at("cloud_creation").count(), 21u);
  EXPECT_EQ(mapper.times().all().at("voxel_insert").count(), 21u);

  mapper.reset();
  EXPECT_EQ(mapper.stats().cells, 0u);
  EXPECT_TRUE(mapper.extractPointCloud().empty());
}

TEST(VoxelMapper, LongAccumulationKeepsCentroidsAndColours) {
  // 25 points per voxel per frame: 400 frames pass the count at which sums are halved.
  VoxelMapper mapper(leaf(0.05));
  for (int i = 0; i < 400; ++i)
    mapper.integrate(planeFrame(1.0f, {255, 254, 3}), translation(0, 0, 0.025));
  const auto cloud = mapper.extractPointCloud();
  ASSERT_EQ(cloud.size(), 32u);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_NEAR(cloud.points[i].x(), 0.05 * static_cast<int>(i / 4) + 0.025, 1e-5);
    EXPECT_NEAR(cloud.points[i].z(), 1.025, 1e-5);
    EXPECT_EQ(cloud.colors[i], (std::array<std::uint8_t, 3>{255, 254, 3}));
  }
}

TEST(VoxelMapper, ColorModes) {
  VoxelMapper mean(leaf(0.05));
  auto latest_params = leaf(0.05);
  latest_params.color_mode = ColorMode::kLatest;
  VoxelMapper latest(latest_params);
  for (Mapper* m : {static_cast<Mapper*>(&mean), static_cast<Mapper*>(&latest)}) {
    m->integrate(planeFrame(1.0f, {255, 0, 0}), translation(0, 0, 0.025));
    m->integrate(planeFrame(1.0f, {0, 0, 255}), translation(0, 0, 0.025));
  }
  for (const auto& c : mean.extractPointCloud().colors)
    EXPECT_EQ(c, (std::array<std::uint8_t, 3>{128, 0, 128}));
  for (const auto& c : latest.extractPointCloud().colors)
    EXPECT_EQ(c, (std::array<std::uint8_t, 3>{0, 0, 255}));

  Frame grey = planeFrame(1.0f);
  grey.color = ColorImage();  // depth-only source
  VoxelMapper depth_only(leaf(0.05));
  depth_only.integrate(grey, translation(0, 0, 0.025));
  EXPECT_EQ(depth_only.extractPointCloud().colors.front(),
            (std::array<std::uint8_t, 3>{255, 255, 255}));
}

TEST(VoxelMapper, ExtractionIsDeterministic) {
  BoxScene scene;
  VoxelMapper a(leaf(0.01)), b(leaf(0.01));
  a.integrate(scene.frame, scene.T_world_camera);
  // b sees the frame twice at a different pose first, then is reset: the table layout differs.
  b.integrate(scene.frame, translation(0.5, 0, 0));
  b.reset();
  b.integrate(scene.frame, scene.T_world_camera);
  const auto ca = a.extractPointCloud(), cb = b.extractPointCloud();
  ASSERT_EQ(ca.size(), cb.size());
  for (std::size_t i = 0; i < ca.size(); ++i) {
    EXPECT_EQ(ca.points[i], cb.points[i]);
    EXPECT_EQ(ca.colors[i], cb.colors[i]);
  }
}

TEST(VoxelMapper, MergeEqualsIntegratingBothMapsFrames) {
  // The server builds the fused map from the robots' own maps: merging must give the map that
  // integrating both robots' frames into one mapper gives (voxels, counts, colours; centroids up
  // to float rounding), also past the count at which sums are halved.
  BoxScene scene;
  VoxelMapper one(leaf(0.01)), a(leaf(0.01)), b(leaf(0.01));
  const Eigen::Isometry3d Tb = translation(0.013, -0.021, 0.007) * scene.T_world_camera;
  one.integrate(scene.frame, scene.T_world_camera);
  one.integrate(scene.frame, Tb);
  a.integrate(scene.frame, scene.T_world_camera);
  b.integrate(scene.frame, Tb);
  ASSERT_TRUE(a.canMerge(b));
  a.merge(b);
  const auto c1 = one.extractPointCloud(), c2 = a.extractPointCloud();
  ASSERT_EQ(c1.size(), c2.size());
  for (std::size_t i = 0; i < c1.size(); ++i) {
    EXPECT_NEAR((c1.points[i] - c2.points[i]).norm(), 0.0f, 1e-6f);
    EXPECT_EQ(c1.colors[i], c2.colors[i]);
  }
  EXPECT_EQ(a.stats().frames_integrated, 2u);
  EXPECT_EQ(a.stats().points_inserted, one.stats().points_inserted);

  VoxelMapper big(leaf(0.05)), big2(leaf(0.05));
  for (int i = 0; i < 400; ++i) {
    big.integrate(planeFrame(1.0f, {255, 254, 3}), translation(0, 0, 0.025));
    big2.integrate(planeFrame(1.0f, {255, 254, 3}), translation(0, 0, 0.025));
  }
  big.merge(big2);
  for (const auto& c : big.extractPointCloud().colors)
    EXPECT_EQ(c, (std::array<std::uint8_t, 3>{255, 254, 3}));

  // Other parameters, "latest" colour, itself: refused, and merge() says so.
  VoxelMapper coarse(leaf(0.02));
  auto latest_params = leaf(0.01);
  latest_params.color_mode = ColorMode::kLatest;
  VoxelMapper latest(latest_params), latest2(latest_params);
  EXPECT_FALSE(a.canMerge(coarse));
  EXPECT_FALSE(latest.canMerge(latest2));
  EXPECT_FALSE(a.canMerge(a));
  EXPECT_THROW(a.merge(coarse), ConfigError);
}

TEST(VoxelMapper, RegisteredAsVoxelWithValidatedParams) {
  PluginRegistry registry;
  registerBuiltins(registry);
  ASSERT_TRUE(registry.of<Mapper>().has("voxel"));
  auto mapper = registry.of<Mapper>().create("voxel");
  auto* voxel = dynamic_cast<VoxelMapper*>(mapper.get());
  ASSERT_NE(voxel, nullptr);
  // Pinned defaults.
  EXPECT_DOUBLE_EQ(voxel->params().leaf_size_m, 0.01);
  EXPECT_DOUBLE_EQ(voxel->params().min_depth_m, 0.3);
  EXPECT_DOUBLE_EQ(voxel->params().max_depth_m, 4.0);
  EXPECT_EQ(voxel->params().pixel_stride, 1);
  EXPECT_EQ(voxel->params().color_mode, ColorMode::kMean);
  EXPECT_EQ(voxel->params().min_points_per_voxel, 1);
  EXPECT_EQ(voxel->params().smooth_radius_px, 2);
  EXPECT_DOUBLE_EQ(voxel->params().smooth_max_diff_m, 0.005);
  EXPECT_DOUBLE_EQ(voxel->params().smooth_max_diff_per_m2, 5e-3);

  const auto cfg = Config::fromString(
      "mapper: {type: voxel, params: {leaf_size_m: 0.05, color_mode: latest}}\n"
      "bad_mode: {type: voxel, params: {color_mode: median}}\n"
      "bad_leaf: {type: voxel, params: {leaf_size_m: -1}}\n"
      "bad_smooth: {type: voxel, params: {smooth_radius_px: 9}}\n",
      "<test>");
  auto spec = [&](const char* key) {
    const YAML::Node n = cfg.root()[key];
    return StageSpec{n["type"].as<std::string>(), n["params"], n};
  };
  auto configured = registry.of<Mapper>().create(cfg, spec("mapper"));
  auto* v = dynamic_cast<VoxelMapper*>(configured.get());
  ASSERT_NE(v, nullptr);
  EXPECT_DOUBLE_EQ(v->params().leaf_size_m, 0.05);
  EXPECT_EQ(v->params().color_mode, ColorMode::kLatest);
  EXPECT_THROW(registry.of<Mapper>().create(cfg, spec("bad_mode")), ConfigError);
  EXPECT_THROW(registry.of<Mapper>().create(cfg, spec("bad_leaf")), ConfigError);
  EXPECT_THROW(registry.of<Mapper>().create(cfg, spec("bad_smooth")), ConfigError);
}

// Reads frame 0 of 7-Scenes directly with OpenCV (16-bit mm depth, 0 and 65535 invalid).
TEST(VoxelMapper, RealSevenScenesFrameGivesPlausibleMap) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const cv::Mat depth_mm =
      cv::imread((dir / "frame-000000.depth.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat bgr = cv::imread((dir / "frame-000000.color.jpg").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(depth_mm.type(), CV_16UC1);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  Frame frame;
  frame.intrinsics = Intrinsics{585.0, 585.0, 320.0, 240.0, depth_mm.cols, depth_mm.rows};
  frame.depth = DepthImage(depth_mm.cols, depth_mm.rows);
  frame.color = ColorImage(bgr.cols, bgr.rows);
  for (int v = 0; v < depth_mm.rows; ++v)
    for (int u = 0; u < depth_mm.cols; ++u) {
      const std::uint16_t d = depth_mm.at<std::uint16_t>(v, u);
      frame.depth.at(u, v) = (d == 0 || d == 65535) ? 0.0f : d * 0.001f;
      const auto c = bgr.at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) frame.color.at(u, v, k) = c[2 - k];
    }
  Eigen::Matrix4d M;
  std::ifstream pose(dir / "frame-000000.pose.txt");
  for (int i = 0; i < 16; ++i) pose >> M(i / 4, i % 4);
  ASSERT_TRUE(pose);
  Eigen::Isometry3d T(M);

  VoxelMapper mapper(VoxelMapperParams{});
  mapper.integrate(frame, T);
  const auto stats = mapper.stats();
  EXPECT_GT(stats.points_inserted, 200000u);  // most of 307200 pixels see the kitchen
  // At 1 cm and 1-3 m range a pixel covers 2-5 mm: several pixels share each surface voxel.
  EXPECT_GT(stats.cells, 20000u);
  EXPECT_LT(stats.cells, stats.points_inserted / 2);
  const auto cloud = mapper.extractPointCloud();
  const Eigen::Vector3f centre = T.translation().cast<float>();
  for (const auto& p : cloud.points) ASSERT_LT((p - centre).norm(), 4.0f * 1.8f);
}

}  // namespace
}  // namespace mapfuse::mapping
