// Out-of-tree plugin libraries named in a pipeline's `plugins:` list. The multi-robot path parses
// the pipeline once to run the robots and again on the server to fuse: a library must register
// its types once however often the pipeline naming it is parsed.
#include <filesystem>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/pipeline/builtins.hpp"
#include "mapfuse/pipeline/pipeline.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {
namespace fs = std::filesystem;

std::string plugins() {
  return "plugins: [\"" + test::testPath("test_plugin") + "\"]\n";
}

TEST(Plugins, APipelineNamingAPluginCanBeParsedTwice) {
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg = Config::fromString(plugins() + R"(
robots:
  - grabber: {type: seven_scenes, params: {path: "/nonexistent"}}
mapper: {type: voxel}
)",
                                        "p.yaml");
  EXPECT_EQ(parsePipeline(cfg, registry).plugins.size(), 1u);
  EXPECT_NO_THROW(parsePipeline(cfg, registry));
  EXPECT_EQ(registry.loadedLibraries().size(), 1u);
}

#if MAPFUSE_HAVE_FUSION
// The whole multi-robot run: robots, then the server's fusion, with a plugin listed. Ten frames a
// robot and no links keep it short; the fusion still parses the pipeline a second time.
TEST(Plugins, AFusionPipelineNamingAPluginRunsToTheEnd) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  PluginRegistry registry;
  registerBuiltins(registry);
  const std::string grabber =
      "{type: seven_scenes, params: {path: \"" + kitchen.string() + "\", first: 0, last: 9}}";
  const Config cfg = Config::fromString(plugins() + "robots:\n  - id: 1\n    grabber: " + grabber +
                                            "\n  - id: 2\n    grabber: " + grabber + R"(
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 300}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.05, pixel_stride: 4}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
links: {detection: false, appearance: false}
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
mapper: {type: voxel, params: {leaf_size_m: 0.05}}
outputs: {map: {type: ply}, snapshots: []}
)",
                                        "fuse_with_plugin.yaml");
  test::TempDir dir;
  RunOptions o;
  o.out_dir = (dir / "out").string();
  o.progress = false;
  RunSummary s;
  ASSERT_NO_THROW(s = runPipeline(cfg, registry, o));
  EXPECT_TRUE(fs::exists(dir / "out" / "map.ply"));
  EXPECT_TRUE(fs::exists(dir / "out" / "trajectory_robot2.txt"));
}
#endif

}  // namespace
}  // namespace mapfuse
