// bench live's figures and table from a run's reports (no run: the reports are written here).
#include "mapfuse/bench/live.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/pipeline/multi_robot.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::bench {
namespace {

LiveRun twoRobots() {
  LiveRun r;
  r.live = {{"keyframes", 40},
            {"server_thread_cpu_s", 3.0},
            {"publisher_cpu_s", 1.0},
            {"keyframe_latency_ms", {{"median_ms", 900.0}, {"p95_ms", 2100.0}, {"max_ms", 2500.0}}},
            {"publish_latency_ms", {{"median_ms", 1200.0}, {"p95_ms", 2600.0}}},
            {"latency_parts_ms",
             {{"in_group", {{"count", 30}, {"median_ms", 800.0}, {"p95_ms", 1900.0}}},
              {"before_first_link", {{"count", 10}, {"median_ms", 5000.0}, {"max_ms", 9000.0}}},
              {"round", {{"count", 40}, {"median_ms", 300.0}, {"p95_ms", 700.0}}}}},
            {"graph_bytes_per_keyframe", 500.0},
            {"warm_fusions", 3},
            {"regroupings", 1},
            {"map_integrations", 50},
            {"map_reintegrations", 10},
            {"server_cpu_ms_per_keyframe", 100.0},
            {"bytes_per_keyframe", 30000.0},
            {"fusions", 5},
            {"map_rebuilds", 0},
            {"round_ms", {{"fuse", {{"median_ms", 12.0}, {"p95_ms", 30.0}, {"count", 5}}}}},
            {"server_thread_cpu_s_by_stage", {{"fuse", 1.5}}}};
  r.robots = nlohmann::json::array();
  r.robots.push_back({{"name", "robot1"},
                      {"frames_read", 100},
                      {"frames_dropped_live", 2},
                      {"links", {{"links_found", 4}}}});
  r.robots.push_back({{"name", "robot2"}, {"frames_read", 90}, {"frames_dropped_live", 5}});
  r.robots_s = 20.0;
  r.ate_m = 0.05;
  return r;
}

TEST(LiveFigures, ShareOfACorePerRobotIsBothServerThreadsOverTheRobotsTime) {
  LiveBenchOptions o;
  o.pipeline = "p.yaml";
  o.transport = "grpc";
  const nlohmann::json j = liveFigures(o, twoRobots());
  // (3 + 1) s of CPU over 20 s of two robots: 10 % of a core per robot.
  EXPECT_DOUBLE_EQ(j["server_cpu_percent_of_a_core_per_robot"].get<double>(), 10.0);
  EXPECT_EQ(j["frames_dropped"].get<int>(), 7);
  EXPECT_EQ(j["robots"].get<int>(), 2);
  EXPECT_EQ(j["transport"], "grpc");
  EXPECT_EQ(j["latency_in_group_ms"]["count"].get<int>(), 30);
  EXPECT_DOUBLE_EQ(j["latency_in_group_ms"]["p95_ms"].get<double>(), 1900.0);
  EXPECT_EQ(j["latency_before_first_link_ms"]["count"].get<int>(), 10);
  EXPECT_EQ(j["per_robot"][0]["links_found"].get<int>(), 4);
  EXPECT_EQ(j["per_robot"][1]["links_found"].get<int>(), 0);  // no links section: none
  EXPECT_DOUBLE_EQ(j["ate_joint_rmse_m"].get<double>(), 0.05);
}

TEST(LiveFigures, NoRobotTimeGivesNoShareRatherThanADivisionByZero) {
  LiveRun r = twoRobots();
  r.robots_s = 0.0;
  EXPECT_DOUBLE_EQ(liveFigures({}, r)["server_cpu_percent_of_a_core_per_robot"].get<double>(), 0.0);
}

TEST(LiveTable, SaysTheLatencyInSecondsAndEveryRobot) {
  LiveBenchOptions o;
  o.pipeline = "p.yaml";
  nlohmann::json j = liveFigures(o, twoRobots());
  j["load_average_before"] = "1.00 2.00 3.00";
  j["load_average_after"] = "4.00 5.00 6.00";
  const std::string t = liveTable(j);
  EXPECT_NE(t.find("live p.yaml at 1.00x over embedded: 2 robots, 40 keyframes in 20.0 s"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("(30 keyframes): p50 0.80 s, p95 1.90 s"), std::string::npos) << t;
  EXPECT_NE(t.find("robot2: 90 frames read, 5 dropped, 0 links"), std::string::npos) << t;
  EXPECT_NE(t.find("fuse 12/30 (x5)"), std::string::npos) << t;
  EXPECT_NE(t.find("load average before: 1.00 2.00 3.00, after: 4.00 5.00 6.00"), std::string::npos)
      << t;
}

TEST(LiveBench, AnUnknownTransportIsRefusedBeforeAnythingRuns) {
  PluginRegistry registry;
  LiveBenchOptions o;
  o.transport = "carrier-pigeon";
  EXPECT_THROW(runLiveBench(o, registry), ConfigError);
}

// bench live over gRPC hands the agents the rendering `mapfuse run` would use: the one in
// simulate.cache_dir when it is set (it used to render into <out>/sim whatever the pipeline said).
TEST(LiveBench, ASimulatedSceneIsTakenFromTheCacheFolderAndNotRenderedAgain) {
#if !MAPFUSE_HAVE_SIM
  GTEST_SKIP() << "this build has no simulator";
#endif
  test::TempDir dir;
  PipelineSpec spec;
  spec.simulate.scene = (dir / "scene.yaml").string();
  std::ofstream(spec.simulate.scene) << "not a scene the simulator could render\n";
  RobotSpec robot;
  robot.name = "robot1";
  spec.robots.push_back(robot);
  const std::string out = (dir / "out").string();
  EXPECT_EQ(simulationDir(spec, out), (dir / "out" / "sim").string());
  spec.simulate.cache_dir = (dir / "cache").string();
  ASSERT_EQ(simulationDir(spec, out), spec.simulate.cache_dir);
  std::filesystem::create_directories(dir / "cache" / "robot1");
  std::ofstream(dir / "cache" / "rendering.key") << simulationCacheKey(spec.simulate);
  // A complete rendering of this scene is there: reused, so the bad scene is never read.
  EXPECT_NO_THROW(renderSimulation(spec, simulationDir(spec, out)));
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "sim"));
  // Without it, the scene is rendered (and here refused).
  std::filesystem::remove(dir / "cache" / "rendering.key");
  EXPECT_THROW(renderSimulation(spec, simulationDir(spec, out)), Error);
}

}  // namespace
}  // namespace mapfuse::bench
