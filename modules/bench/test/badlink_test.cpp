// bench badlink's figures from the runs' reports (written here) and its table.
#include "mapfuse/bench/badlink.hpp"

#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::bench {
namespace {

void writeJson(const std::filesystem::path& p, const nlohmann::json& j) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << j.dump();
}

nlohmann::json report(double ate, int keyframes, int points) {
  return {{"accuracy", {{"group1", {{"ate_joint", {{"translation_m", {{"rmse", ate}}}}}}}}},
          {"map", {{"frames_integrated", keyframes}, {"points", points}}}};
}

TEST(BadLinkFigures, SumTheAgentsUploadsAndSkipAnAgentThatWroteNoReport) {
  test::TempDir dir;
  writeJson(dir / "out/report.json", report(0.06, 80, 1000));
  writeJson(
      dir / "a1.json",
      {{"live_upload",
        {{"catch_up_s", {1.5, 4.0}}, {"keyframes_degraded", 3}, {"payload_bytes_sent", 1000}}}});
  writeJson(dir / "a2.json",
            {{"live_upload", {{"catch_up_s", {2.0}}, {"payload_bytes_sent", 500}}}});
  const nlohmann::json j = badLinkRunFigures("badlink", dir / "out", 12.5,
                                             {dir / "a1.json", dir / "a2.json", dir / "gone.json"});
  EXPECT_EQ(j["run"], "badlink");
  EXPECT_DOUBLE_EQ(j["ate_joint_m"].get<double>(), 0.06);
  EXPECT_EQ(j["map_keyframes"].get<int>(), 80);
  EXPECT_DOUBLE_EQ(j["catch_up_max_s"].get<double>(), 4.0);
  EXPECT_EQ(j["catch_up_s"].size(), 3u);
  EXPECT_EQ(j["log_payload_bytes"].get<int>(), 1500);
  EXPECT_EQ(j["keyframes_degraded"].get<int>(), 3);
  // The clean run has no agents: no upload figures at all.
  EXPECT_FALSE(badLinkRunFigures("clean", dir / "out", 1.0, {}).contains("catch_up_s"));
}

TEST(BadLinkFigures, AReportWithoutAJointAteIsAnError) {
  test::TempDir dir;
  writeJson(dir / "report.json", {{"map", {{"frames_integrated", 1}, {"points", 1}}}});
  EXPECT_THROW(badLinkRunFigures("clean", dir.path(), 1.0, {}), IoError);
}

TEST(BadLinkFigures, EveryRunIsComparedWithTheCleanOneAndTabled) {
  nlohmann::json runs = nlohmann::json::array();
  runs.push_back({{"run", "clean"},
                  {"wall_s", 10.0},
                  {"ate_joint_m", 0.050},
                  {"map_keyframes", 100},
                  {"map_points", 2000}});
  runs.push_back({{"run", "badlink"},
                  {"wall_s", 30.0},
                  {"ate_joint_m", 0.053},
                  {"map_keyframes", 90},
                  {"map_points", 1500},
                  {"catch_up_max_s", 7.5},
                  {"keyframes_degraded", 4}});
  compareToClean(runs);
  EXPECT_NEAR(runs[1]["ate_minus_clean_mm"].get<double>(), 3.0, 1e-9);
  EXPECT_DOUBLE_EQ(runs[1]["keyframes_vs_clean"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(runs[1]["points_vs_clean"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(runs[0]["ate_minus_clean_mm"].get<double>(), 0.0);
  const nlohmann::json j = {{"pipeline", "p.yaml"},
                            {"latency_ms", 150.0},
                            {"link_kbps", 2000.0},
                            {"outage_s", 30.0},
                            {"runs", runs}};
  const std::string t = badLinkTable(j);
  EXPECT_NE(t.find("bench badlink: p.yaml, every link 150 ms, 2000 kbit/s, one 30 s outage each"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("badlink      30.0     0.0530      3.00         90     0.900       1500         "
                   "7.5         4"),
            std::string::npos)
      << t;
}

}  // namespace
}  // namespace mapfuse::bench
