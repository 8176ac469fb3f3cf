// TSDF mapper: surfaces of ray-cast analytic scenes recovered within millimetres, the signed
// distance field itself, memory that follows the surface, mesh orientation and colour, PLY export
// read back by PCL, parameter validation, and one real 7-Scenes frame.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <pcl/PolygonMesh.h>
#include <pcl/io/vtk_lib_io.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/builtins.hpp"
#include "mapfuse/mapping/tsdf_mapper.hpp"
#include "mapfuse/test/support.hpp"
#include "synthetic_scenes.hpp"

namespace mapfuse::mapping {
namespace {

using scenes::Box;
using scenes::lookAt;

const Box kFloor{{-3.0, -3.0, -0.1}, {3.0, 3.0, 0.0}, {90, 160, 220}};
const Box kCrate{{0.203, -0.196, 0.0}, {0.607, 0.197, 0.353}, {220, 60, 40}};
// Kinect-like angular resolution (a pixel is ~3 mrad): nearest-pixel depth lookups on oblique
// surfaces then cost well under a millimetre.
const Intrinsics kCamera{320.0, 320.0, 159.5, 119.5, 320, 240};

Frame render(const std::vector<Box>& boxes, const Eigen::Isometry3d& T) {
  return scenes::renderFrame(boxes, T, kCamera);
}

std::vector<Eigen::Isometry3d> viewsAround(const Eigen::Vector3d& target, int n, double radius,
                                           double height) {
  std::vector<Eigen::Isometry3d> out;
  for (int i = 0; i < n; ++i) {
    const double a = -0.6 + 1.2 * i / std::max(1, n - 1);
    out.push_back(lookAt(
        target + Eigen::Vector3d(-radius * std::cos(a), radius * std::sin(a), height), target));
  }
  return out;
}

TEST(TsdfMapper, FloorPlaneRecoveredWithinMillimetres) {
  TsdfMapper mapper(TsdfMapperParams{});
  for (const auto& T : viewsAround({0.4, 0.0, 0.0}, 4, 1.0, 1.1))
    mapper.integrate(render({kFloor}, T), T);
  const TriangleMesh mesh = mapper.extractMesh();
  ASSERT_GT(mesh.triangles.size(), 1000u);
  double worst = 0, sum = 0;
  for (const auto& p : mesh.vertices.points) {
    worst = std::max(worst, std::abs(double(p.z())));
    sum += std::abs(double(p.z()));
  }
  EXPECT_LT(sum / mesh.vertices.points.size(), 0.0005);
  EXPECT_LT(worst, 0.003);
  // Counter-clockwise seen from where the cameras were: normals point up, out of the floor.
  std::size_t up = 0;
  for (const auto& n : mesh.vertices.normals) up += n.z() > 0.9f;
  EXPECT_GT(up, 0.98 * mesh.vertices.normals.size());  // all but the border
  // Colour follows the surface.
  for (const auto& c : mesh.vertices.colors) {
    EXPECT_NEAR(c[0], 90, 2);
    EXPECT_NEAR(c[2], 220, 2);
  }
}

TEST(TsdfMapper, TruncatedCornersCloseHolesOfAThinBand) {
  // The floor seen at a grazing angle with a band of 1.5 voxels: one voxel above the floor the
  // distance along the optical axis is already past the truncation, so the conservative rule
  // skips most cubes; meshing them too (unless an edge jumps from +limit to -limit) keeps the
  // floor, and it stays within millimetres.
  TsdfMapperParams p;
  p.truncation_m = 0.015;
  TsdfMapper strict(p);
  p.mesh_truncated_corners = true;
  TsdfMapper loose(p);
  for (const auto& T : viewsAround({1.2, 0.0, 0.0}, 4, 1.8, 0.5)) {
    const Frame f = render({kFloor}, T);
    strict.integrate(f, T);
    loose.integrate(f, T);
  }
  const TriangleMesh a = strict.extractMesh(), b = loose.extractMesh();
  ASSERT_GT(b.triangles.size(), 1000u);
  EXPECT_GT(b.triangles.size(), 2 * a.triangles.size());
  std::vector<double> z;
  for (const auto& q : b.vertices.points) z.push_back(std::abs(double(q.z())));
  std::sort(z.begin(), z.end());
  EXPECT_LT(z[z.size() / 2], 0.001);
  EXPECT_LT(z[z.size() * 95 / 100], 0.004);
}

// A shelf board 1.5 cm thick seen from above and from below (views alternating): each view's
// band behind the face it sees reaches through the board into the free space on the other side.
// Returns, over the board's middle, the median distance of the mesh's lower and upper vertices to
// the board's bottom and top faces.
std::pair<double, double> thinBoardFaceErrors(const TsdfMapperParams& p) {
  const Box board{{-0.4, -0.4, 0.5}, {0.4, 0.4, 0.515}, {200, 200, 200}};
  TsdfMapper mapper(p);
  const auto above = viewsAround({0.0, 0.0, 0.5}, 4, 0.6, 0.6);
  const auto below = viewsAround({0.0, 0.0, 0.5}, 4, 0.6, -0.6);
  for (std::size_t i = 0; i < above.size(); ++i) {
    mapper.integrate(render({board}, above[i]), above[i]);
    mapper.integrate(render({board}, below[i]), below[i]);
  }
  std::vector<double> lower, upper;
  for (const auto& q : mapper.extractMesh().vertices.points) {
    if (std::abs(q.x()) > 0.25 || std::abs(q.y()) > 0.25) continue;  // the middle, no edges
    if (q.z() < 0.5075)
      lower.push_back(std::abs(q.z() - 0.5));
    else
      upper.push_back(std::abs(q.z() - 0.515));
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 1.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(lower), median(upper)};
}

TEST(TsdfMapper, ThinBoardSeenFromBothSidesKeepsBothFaces) {
  // The constant 4 cm band: each face is pulled ~1.3 cm into the free space on its side.
  TsdfMapperParams p;
  const auto [lo0, up0] = thinBoardFaceErrors(p);
  EXPECT_GT(std::min(lo0, up0), 0.01);
  // Voxblox's weight drop-off: the back band counts less, the faces come within ~6 mm.
  p.behind_weight_dropoff = true;
  const auto [lo1, up1] = thinBoardFaceErrors(p);
  EXPECT_LT(std::max(lo1, up1), 0.5 * std::min(lo0, up0));
  // A band from the noise model (3 sigma, at least 2 cm): at ~1 m it is 2 cm, no longer than the
  // board is thick plus a voxel, and both faces are within a millimetre or two.
  p.behind_weight_dropoff = false;
  p.truncation_noise_k = 3;
  p.truncation_m = 0.02;
  const auto [lo2, up2] = thinBoardFaceErrors(p);
  EXPECT_LT(std::max(lo2, up2), 0.002);
}

TEST(TsdfMapper, DepthDependentBandFollowsTheNoiseModel) {
  // Straight down onto a floor: near (1 m) the band is the 2 cm floor, far (4 m) 3 sigma =
  // 3 * 1.6e-3 * 16 = 7.7 cm. Stored distances are in units of the reading's own band, and
  // sample() scales them by truncation_m: 1 cm in front of the floor is 0.01 near, 0.0026 far.
  TsdfMapperParams p;
  p.truncation_m = 0.02;
  p.truncation_noise_k = 3;
  p.max_depth_m = 4.5;
  for (double h : {1.0, 4.0}) {
    TsdfMapper mapper(p);
    const auto T = lookAt({0.0, 0.0, h}, {0.0, 0.0, 0.0}, Eigen::Vector3d::UnitY());
    mapper.integrate(render({kFloor}, T), T);
    const double tau = std::max(0.02, 3 * 1.6e-3 * h * h);
    for (double z : {0.03, 0.01, 0.0, -0.01}) {
      const auto [sdf, w] = mapper.sample({0.0, 0.0, z});
      EXPECT_FLOAT_EQ(w, 1.0f) << "h = " << h << " z = " << z;
      EXPECT_NEAR(sdf, std::clamp(z / tau, -1.0, 1.0) * 0.02, 2e-4) << "h = " << h << " z = " << z;
    }
    // Far, the band (and so the allocation) reaches 7 cm behind the floor.
    EXPECT_EQ(mapper.sample({0.0, 0.0, -0.07}).second > 0.0f, h > 2.0) << "h = " << h;
  }
}

TEST(TsdfMapper, BoxOnFloorRecoveredWithinMillimetres) {
  TsdfMapper mapper(TsdfMapperParams{});
  for (const auto& T : viewsAround({0.4, 0.0, 0.15}, 6, 1.1, 0.9))
    mapper.integrate(render({kFloor, kCrate}, T), T);
  const TriangleMesh mesh = mapper.extractMesh();
  ASSERT_GT(mesh.triangles.size(), 1000u);
  std::vector<double> d;
  std::size_t on_crate = 0;
  for (const auto& p : mesh.vertices.points) {
    const Eigen::Vector3d q = p.cast<double>();
    const double to_crate = scenes::distanceToBoxSurface(kCrate, q);
    d.push_back(std::min(std::abs(q.z()), to_crate));
    on_crate += to_crate < 0.01 && q.z() > 0.01;
  }
  std::sort(d.begin(), d.end());
  EXPECT_LT(d[d.size() / 2], 0.001);         // median
  EXPECT_LT(d[d.size() * 95 / 100], 0.004);  // edges and corners are rounded by a voxel
  EXPECT_LT(d.back(), 0.02);                 // the corners: marching cubes cuts them
  EXPECT_GT(on_crate, 2000u);                // the crate's faces are there, not only the floor
}

TEST(TsdfMapper, SignedDistanceIsPositiveInFrontAndTruncated) {
  TsdfMapper mapper(TsdfMapperParams{});
  const auto T = lookAt({0.0, 0.0, 1.0}, {0.0, 0.0, 0.0}, Eigen::Vector3d::UnitY());
  mapper.integrate(render({kFloor}, T), T);
  // Straight below the camera the projective distance is the true distance.
  for (double z : {0.03, 0.02, 0.01, 0.0, -0.01, -0.02}) {
    const auto [sdf, w] = mapper.sample({0.0, 0.0, z});
    EXPECT_FLOAT_EQ(w, 1.0f) << "z = " << z;
    EXPECT_NEAR(sdf, z, 1e-4) << "z = " << z;
  }
  EXPECT_NEAR(mapper.sample({0.0, 0.0, 0.2}).first, 0.04, 1e-6);   // truncated (or unallocated)
  EXPECT_FLOAT_EQ(mapper.sample({0.0, 0.0, -0.08}).second, 0.0f);  // occluded: never updated
  EXPECT_FLOAT_EQ(mapper.sample({5.0, 5.0, 0.0}).second, 0.0f);    // nowhere near
}

TEST(TsdfMapper, MemoryFollowsTheSurface) {
  TsdfMapper mapper(TsdfMapperParams{});
  const auto T = lookAt({0.0, 0.0, 1.0}, {0.0, 0.0, 0.0}, Eigen::Vector3d::UnitY());
  const Frame f = render({kFloor}, T);
  mapper.integrate(f, T);
  // The view covers 1.0 m x 0.75 m of floor: (100/8) x (75/8) blocks, 2 layers thick (the band
  // is ±4 cm around z = 0, blocks 8 cm), with a margin for the border.
  const double footprint = (100.0 / 8 + 2) * (75.0 / 8 + 2) * 2;
  EXPECT_LT(mapper.blockCount(), 1.2 * footprint);
  EXPECT_GT(mapper.blockCount(), 0.5 * footprint);
  const std::size_t blocks = mapper.blockCount();
  for (int i = 0; i < 5; ++i) mapper.integrate(f, T);
  EXPECT_EQ(mapper.blockCount(), blocks);  // the same view allocates nothing new
  EXPECT_EQ(mapper.stats().frames_integrated, 6u);
  EXPECT_GE(mapper.stats().memory_bytes, blocks * 512 * 12);
}

TEST(TsdfMapper, MeshPlyIsReadableByPcl) {
  TsdfMapper mapper(TsdfMapperParams{});
  for (const auto& T : viewsAround({0.4, 0.0, 0.15}, 3, 1.1, 0.9))
    mapper.integrate(render({kFloor, kCrate}, T), T);
  const TriangleMesh mesh = mapper.extractMesh();
  test::TempDir dir;
  const std::string path = (dir.path() / "mesh.ply").string();
  ASSERT_EQ(mapper.nativeFormats(), std::vector<std::string>{".ply"});
  mapper.exportNative(path);
  pcl::PolygonMesh pm;
  ASSERT_GT(pcl::io::loadPolygonFilePLY(path, pm), 0);
  EXPECT_EQ(pm.polygons.size(), mesh.triangles.size());
  EXPECT_EQ(static_cast<std::size_t>(pm.cloud.width) * pm.cloud.height,
            mesh.vertices.points.size());
  const TriangleMesh back = readMeshPly(path);
  ASSERT_EQ(back.triangles.size(), mesh.triangles.size());
  EXPECT_EQ(back.triangles[10], mesh.triangles[10]);
  EXPECT_EQ(back.vertices.colors[7], mesh.vertices.colors[7]);
  EXPECT_FLOAT_EQ(back.vertices.points[7].x(), mesh.vertices.points[7].x());
  EXPECT_THROW(mapper.exportNative((dir.path() / "mesh.ot").string()), ConfigError);
  EXPECT_THROW(readMeshPly((dir.path() / "missing.ply").string()), IoError);
}

TEST(TsdfMapper, PointCloudIsTheMeshVertices) {
  TsdfMapper mapper(TsdfMapperParams{});
  const auto T = lookAt({0.0, 0.0, 1.0}, {0.0, 0.0, 0.0}, Eigen::Vector3d::UnitY());
  mapper.integrate(render({kFloor}, T), T);
  const auto cloud = mapper.extractPointCloud();
  const auto mesh = mapper.extractMesh();
  EXPECT_EQ(cloud.points.size(), mesh.vertices.points.size());
  EXPECT_EQ(cloud.colors.size(), cloud.points.size());
  EXPECT_TRUE(cloud.normals.empty());
}

TEST(TsdfMapper, ParamsAreValidated) {
  auto bad = [](auto edit) {
    TsdfMapperParams p;
    edit(p);
    return p.validate();
  };
  EXPECT_EQ(TsdfMapperParams{}.validate(), "");
  EXPECT_NE(bad([](auto& p) { p.voxel_size_m = 0; }), "");
  EXPECT_NE(bad([](auto& p) { p.truncation_m = 0.005; }).find("truncation_m"), std::string::npos);
  EXPECT_NE(bad([](auto& p) { p.max_depth_m = 0.2; }), "");
  EXPECT_NE(bad([](auto& p) { p.max_weight = 0.5; }), "");
  EXPECT_NE(bad([](auto& p) { p.min_weight = 1000; }), "");
  EXPECT_NE(bad([](auto& p) { p.allocation_stride_px = 0; }), "");
  EXPECT_NE(bad([](auto& p) { p.truncation_noise_k = -1; }), "");
  EXPECT_NE(bad([](auto& p) { p.depth_noise = -1e-3; }), "");

  PluginRegistry registry;
  registerBuiltins(registry);
  auto mapper = registry.of<Mapper>().create("tsdf");
  auto* tsdf = dynamic_cast<TsdfMapper*>(mapper.get());
  ASSERT_NE(tsdf, nullptr);
  // Pinned defaults.
  EXPECT_DOUBLE_EQ(tsdf->params().voxel_size_m, 0.01);
  EXPECT_DOUBLE_EQ(tsdf->params().truncation_m, 0.04);
  EXPECT_DOUBLE_EQ(tsdf->params().max_depth_m, 3.0);
  const auto cfg = Config::fromString(
      "bad: {type: tsdf, params: {voxel_size_m: 0.02, truncation_m: 0.01}}\n"
      "unknown: {type: tsdf, params: {voxel: 0.02}}\n",
      "<test>");
  auto spec = [&](const char* key) {
    const YAML::Node n = cfg.root()[key];
    return StageSpec{n["type"].as<std::string>(), n["params"], n};
  };
  EXPECT_THROW(registry.of<Mapper>().create(cfg, spec("bad")), ConfigError);
  EXPECT_THROW(registry.of<Mapper>().create(cfg, spec("unknown")), ConfigError);
}

// Frame 0 of 7-Scenes at its ground-truth pose: a plausible surface (metres of kitchen, mesh
// vertices where the depth says).
TEST(TsdfMapper, RealSevenScenesFrameGivesASurface) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const cv::Mat depth_mm =
      cv::imread((dir / "frame-000000.depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_mm.type(), CV_16UC1);
  Frame f;
  f.intrinsics = Intrinsics{585.0, 585.0, 320.0, 240.0, 640, 480};
  f.depth = DepthImage(640, 480);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const auto d = depth_mm.at<std::uint16_t>(v, u);
      f.depth.at(u, v) = (d == 0 || d == 65535) ? 0.0f : d * 0.001f;
    }
  TsdfMapper mapper(TsdfMapperParams{});
  mapper.integrate(f, Eigen::Isometry3d::Identity());
  const TriangleMesh mesh = mapper.extractMesh();
  EXPECT_GT(mesh.triangles.size(), 100000u);
  // Vertices re-project onto the depth readings: within 3 mm at the median, a centimetre for 85%
  // (Kinect depth at 2-3 m is quantised in steps of ~1 cm, and depth edges blend).
  std::vector<float> err;
  for (const auto& p : mesh.vertices.points) {
    const Eigen::Vector2d uv = f.intrinsics.project(p.cast<double>());
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 0 || v < 0 || u >= 640 || v >= 480 || f.depth.at(u, v) == 0) continue;
    err.push_back(std::abs(f.depth.at(u, v) - p.z()));
  }
  ASSERT_GT(err.size(), 0.99 * mesh.vertices.points.size());
  std::sort(err.begin(), err.end());
  EXPECT_LT(err[err.size() / 2], 0.003);
  EXPECT_LT(err[err.size() * 85 / 100], 0.01);
}

}  // namespace
}  // namespace mapfuse::mapping
