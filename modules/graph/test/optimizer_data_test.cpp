// The shared benchmarks: SE-Sync objective within 3 % of the certified optimum (Rosen et al., IJRR
// 2019, Table 1) with default settings, and multi-robot graphs keep their (robot, index) ids.
#include <gtest/gtest.h>

#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/graph/optimizer_ceres.hpp"
#include "mapfuse/test/support.hpp"

#if MAPFUSE_GRAPH_TESTS_WITH_IO
#include "mapfuse/io/g2o.hpp"
#endif

namespace mapfuse::graph {
namespace {

#if MAPFUSE_GRAPH_TESTS_WITH_IO

struct Benchmark {
  const char* file;
  double certified_optimum;
};

class CertifiedOptimum : public ::testing::TestWithParam<Benchmark> {};

TEST_P(CertifiedOptimum, DefaultCeresIsWithinThreePercent) {
  MAPFUSE_REQUIRE_DATA(path, std::string("g2o/") + GetParam().file);
  PoseGraph g = io::readG2o(path.string());
  const OptimizeResult r = CeresOptimizer(CeresOptimizerParams{}).optimize(g);
  EXPECT_TRUE(r.usable) << r.reason;
  EXPECT_EQ(r.init, InitMode::kChordal);
  const double f_star = GetParam().certified_optimum;
  EXPECT_LT(r.final_cost.se_sync, 1.03 * f_star) << GetParam().file;
  // The certified value is a global minimum; being far below it means a wrong objective.
  EXPECT_GT(r.final_cost.se_sync, 0.97 * f_star) << GetParam().file;
}

INSTANTIATE_TEST_SUITE_P(SeSync, CertifiedOptimum,
                         ::testing::Values(Benchmark{"sphere2500.g2o", 1.687e3},
                                           Benchmark{"parking-garage.g2o", 1.263}),
                         [](const auto& info) {
                           std::string n = info.param.file;
                           return n.substr(0, n.find_first_of("-."));
                         });

class MultiRobot : public ::testing::TestWithParam<int> {};

TEST_P(MultiRobot, MergedGraphOptimizesAndKeepsRobotIds) {
  const int robots = GetParam();
  MAPFUSE_REQUIRE_DATA(dir, "multirobot-posegraphs/" + std::to_string(robots) + "robots");
  std::vector<std::string> files;
  for (int k = 0; k < robots; ++k) files.push_back((dir / (std::to_string(k) + ".g2o")).string());
  io::G2oReadOptions opt;
  opt.ids = io::G2oIds::kSymbol;
  PoseGraph g = io::readG2oFiles(files, opt);
  ASSERT_EQ(static_cast<int>(g.robots().size()), robots);
  std::vector<NodeId> ids_before;
  for (const auto& kv : g.nodes()) ids_before.push_back(kv.first);

  PluginRegistry registry;
  registerBuiltins(registry);
  const OptimizeResult r = registry.of<Optimizer>().create("ceres")->optimize(g);
  EXPECT_TRUE(r.usable) << r.reason;
  EXPECT_EQ(r.init, InitMode::kChordal);
  EXPECT_LT(r.final_cost.chi2, r.initial.chi2);
  std::vector<NodeId> ids_after;
  for (const auto& kv : g.nodes()) ids_after.push_back(kv.first);
  EXPECT_EQ(ids_before, ids_after);
  std::vector<int> expected_robots;
  for (int k = 1; k <= robots; ++k) expected_robots.push_back(k);
  EXPECT_EQ(g.robots(), expected_robots);
  // The merged full graph of the same set reaches the same optimum.
  io::G2oReadOptions plain;
  plain.ids = io::G2oIds::kPlain;  // fullGraph.g2o numbers the nodes 0..n-1
  PoseGraph full = io::readG2o((dir / "fullGraph.g2o").string(), plain);
  const OptimizeResult rf = registry.of<Optimizer>().create("ceres")->optimize(full);
  EXPECT_NEAR(rf.final_cost.chi2, r.final_cost.chi2, 1e-3 * r.final_cost.chi2);
}

INSTANTIATE_TEST_SUITE_P(Data, MultiRobot, ::testing::Values(2, 4));

#else
TEST(OptimizerData, NeedsTheIoModule) {
  GTEST_SKIP() << "mapfuse::io (g2o reader) not built";
}
#endif

}  // namespace
}  // namespace mapfuse::graph
