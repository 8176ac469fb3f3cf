// OctoMap mapper: free space along the rays and occupied cells at their ends, unknown behind the
// surface, clamping, colours, and .ot/.bt files read back by the OctoMap library.
#include <octomap/AbstractOcTree.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/builtins.hpp"
#include "mapfuse/mapping/octomap_mapper.hpp"
#include "mapfuse/test/support.hpp"
#include "synthetic_scenes.hpp"

namespace mapfuse::mapping {
namespace {

using scenes::Box;

// A wall at x = 2.03 (its face, off the 0.1 m grid), seen head-on from the origin looking along +x.
const Box kWall{{2.03, -3.0, -3.0}, {2.2, 3.0, 3.0}, {30, 200, 90}};

Eigen::Isometry3d lookingAlongX() {
  return scenes::lookAt({0.0, 0.0, 0.0}, {1.0, 0.0, 0.0});
}

OctomapMapperParams coarse() {
  OctomapMapperParams p;
  p.resolution_m = 0.1;
  p.pixel_stride = 2;
  return p;
}

TEST(OctomapMapper, FreeAlongTheRaysOccupiedAtTheirEnds) {
  OctomapMapper mapper(coarse());
  const auto T = lookingAlongX();
  const Frame f = scenes::renderFrame({kWall}, T);
  for (int i = 0; i < 3; ++i) mapper.integrate(f, T);
  // On the optical axis: free up to the wall, occupied in the wall's first cell, unknown behind.
  for (double x : {0.35, 0.75, 1.25, 1.75})
    EXPECT_EQ(mapper.occupancy({x, 0.02, 0.02}), Occupancy::kFree) << "x = " << x;
  EXPECT_EQ(mapper.occupancy({2.05, 0.02, 0.02}), Occupancy::kOccupied);
  EXPECT_EQ(mapper.occupancy({2.6, 0.02, 0.02}), Occupancy::kUnknown);
  EXPECT_EQ(mapper.occupancy({-1.0, 0.0, 0.0}), Occupancy::kUnknown);  // behind the camera

  const PointCloudRGB cloud = mapper.extractPointCloud();
  ASSERT_FALSE(cloud.empty());
  EXPECT_EQ(cloud.size(), mapper.stats().cells);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_NEAR(cloud.points[i].x(), 2.05, 1e-4);  // leaf centres of the layer x in [2.0, 2.1)
    EXPECT_NEAR(cloud.colors[i][1], 200, 2);
  }
  const VoxelSet voxels = mapper.extractVoxels();
  ASSERT_EQ(voxels.sizes_m.size(), cloud.size());
  EXPECT_NEAR(voxels.sizes_m[0], 0.1, 1e-6);
}

TEST(OctomapMapper, MaxRangeCutsRaysWithoutOccupiedEnds) {
  auto p = coarse();
  p.max_range_m = 1.5;
  OctomapMapper mapper(p);
  const auto T = lookingAlongX();
  mapper.integrate(scenes::renderFrame({kWall}, T), T);
  EXPECT_EQ(mapper.occupancy({1.25, 0.02, 0.02}), Occupancy::kFree);
  EXPECT_EQ(mapper.occupancy({2.05, 0.02, 0.02}), Occupancy::kUnknown);
  EXPECT_TRUE(mapper.extractPointCloud().empty());
}

TEST(OctomapMapper, ANewObstacleIsSeenAgainstTheClampedFreeSpace) {
  OctomapMapper mapper(coarse());
  const auto T = lookingAlongX();
  const Frame empty_room = scenes::renderFrame({kWall}, T);
  for (int i = 0; i < 20; ++i) mapper.integrate(empty_room, T);  // free space clamped
  // A box appears at x = 1: a few hits turn its cells occupied again (clamping bounds the
  // evidence that has to be overcome).
  const Box crate{{1.0, -0.5, -0.5}, {1.3, 0.5, 0.5}, {250, 250, 0}};
  const Frame with_crate = scenes::renderFrame({kWall, crate}, T);
  for (int i = 0; i < 4; ++i) mapper.integrate(with_crate, T);
  EXPECT_EQ(mapper.occupancy({1.05, 0.02, 0.02}), Occupancy::kOccupied);
}

TEST(OctomapMapper, WritesOtAndBtThatOctomapReads) {
  OctomapMapper mapper(coarse());
  const auto T = lookingAlongX();
  mapper.integrate(scenes::renderFrame({kWall}, T), T);
  test::TempDir dir;
  const std::string ot = (dir.path() / "map.ot").string(), bt = (dir.path() / "map.bt").string();
  mapper.exportNative(ot);
  mapper.exportNative(bt);

  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(ot));
  ASSERT_NE(tree, nullptr);
  auto* color = dynamic_cast<octomap::ColorOcTree*>(tree.get());
  ASSERT_NE(color, nullptr);
  EXPECT_DOUBLE_EQ(color->getResolution(), 0.1);
  const auto* node = color->search(2.05, 0.02, 0.02);
  ASSERT_NE(node, nullptr);
  EXPECT_TRUE(color->isNodeOccupied(node));
  EXPECT_NEAR(node->getColor().g, 200, 2);

  octomap::OcTree occupancy(0.1);
  ASSERT_TRUE(occupancy.readBinary(bt));
  const auto* leaf = occupancy.search(2.05, 0.02, 0.02);
  ASSERT_NE(leaf, nullptr);
  EXPECT_TRUE(occupancy.isNodeOccupied(leaf));
  const auto* free_leaf = occupancy.search(1.0, 0.02, 0.02);
  ASSERT_NE(free_leaf, nullptr);
  EXPECT_FALSE(occupancy.isNodeOccupied(free_leaf));
  EXPECT_THROW(mapper.exportNative((dir.path() / "map.ply").string()), ConfigError);
}

TEST(OctomapMapper, ParamsAreValidated) {
  auto bad = [](auto edit) {
    OctomapMapperParams p;
    edit(p);
    return p.validate();
  };
  EXPECT_EQ(OctomapMapperParams{}.validate(), "");
  EXPECT_NE(bad([](auto& p) { p.resolution_m = -0.1; }), "");
  EXPECT_NE(bad([](auto& p) { p.prob_hit = 0.4; }), "");
  EXPECT_NE(bad([](auto& p) { p.prob_miss = 0.6; }), "");
  EXPECT_NE(bad([](auto& p) { p.clamping_min = 0.99; }), "");
  EXPECT_NE(bad([](auto& p) { p.occupancy_threshold = 0.05; }), "");
  EXPECT_NE(bad([](auto& p) { p.max_range_m = 0.1; }), "");
  EXPECT_NE(bad([](auto& p) { p.pixel_stride = 0; }), "");

  PluginRegistry registry;
  registerBuiltins(registry);
  auto mapper = registry.of<Mapper>().create("octomap");
  auto* octo = dynamic_cast<OctomapMapper*>(mapper.get());
  ASSERT_NE(octo, nullptr);
  EXPECT_DOUBLE_EQ(octo->params().resolution_m, 0.05);  // pinned defaults
  EXPECT_DOUBLE_EQ(octo->params().prob_hit, 0.7);
  EXPECT_DOUBLE_EQ(octo->params().prob_miss, 0.4);
  EXPECT_EQ(mapper->nativeFormats(), (std::vector<std::string>{".ot", ".bt"}));
}

}  // namespace
}  // namespace mapfuse::mapping
