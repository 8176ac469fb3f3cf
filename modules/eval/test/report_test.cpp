#include "mapfuse/eval/report.hpp"

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::eval {
namespace {

TEST(Report, TimingPerStage) {
  StageTimes times;
  for (double ms : {1.0, 2.0, 3.0, 4.0, 5.0}) times["depth_decode"].add(ms);
  times["voxel_insert"].add(10.0);
  const nlohmann::json j = timingToJson(times);
  ASSERT_TRUE(j.contains("depth_decode"));
  EXPECT_EQ(j["depth_decode"]["count"], 5);
  EXPECT_DOUBLE_EQ(j["depth_decode"]["median_ms"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(j["depth_decode"]["p95_ms"].get<double>(), 4.8);
  EXPECT_DOUBLE_EQ(j["depth_decode"]["total_ms"].get<double>(), 15.0);
  EXPECT_DOUBLE_EQ(j["voxel_insert"]["max_ms"].get<double>(), 10.0);
  EXPECT_TRUE(timingToJson(StageTimes{}).is_object());
}

TEST(Report, PeakMemoryIsPositive) {
  const nlohmann::json j = peakMemoryJson();
  EXPECT_GT(j["peak_rss_bytes"].get<std::size_t>(), 0u);
  EXPECT_GT(j["peak_rss_mib"].get<double>(), 0.0);
}

TEST(Report, WritesJsonAtomicallyAndLeavesNoTemporaryFile) {
  mapfuse::test::TempDir dir;
  const std::string path = (dir / "report.json").string();
  writeJsonAtomically(path, nlohmann::json{{"a", 1}});
  writeJsonAtomically(path, nlohmann::json{{"timing", timingToJson(StageTimes{})}, {"b", 2.5}});
  const nlohmann::json back = nlohmann::json::parse(readFile(path));
  EXPECT_EQ(back["b"], 2.5);
  EXPECT_FALSE(back.contains("a"));
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1u);
  EXPECT_THROW(writeJsonAtomically((dir / "missing/report.json").string(), back), IoError);
}

TEST(Report, TransformArgFromNumbersOrTheReportsThatHoldIt) {
  const Eigen::Matrix4d T = readTransformArg("1 0 0 0.5, 0 1 0 -2, 0 0 1 3, 0 0 0 1", "--t");
  EXPECT_DOUBLE_EQ(T(0, 3), 0.5);
  EXPECT_DOUBLE_EQ(T(1, 3), -2.0);
  EXPECT_DOUBLE_EQ(T(2, 2), 1.0);
  mapfuse::test::TempDir dir;
  const std::vector<double> moved = {0, -1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1};
  // Where `mapfuse run` (multi-robot and single-robot) and `eval ate --json` put T_gt_est.
  const nlohmann::json reports[] = {
      {{"accuracy", {{"group1", {{"ate_joint", {{"transform", {{"T_gt_est", moved}}}}}}}}}},
      {{"robots", {{{"ate", {{"transform", {{"T_gt_est", moved}}}}}}}}},
      {{"transform", {{"T_gt_est", moved}}}}};
  for (const auto& report : reports) {
    const std::string path = (dir / "report.json").string();
    writeJsonAtomically(path, report);
    const Eigen::Matrix4d M = readTransformArg(path, "--t");
    EXPECT_DOUBLE_EQ(M(0, 1), -1.0) << report.dump();
    EXPECT_DOUBLE_EQ(M(2, 3), 3.0) << report.dump();
  }
}

TEST(Report, TransformArgNamesWhatIsWrong) {
  mapfuse::test::TempDir dir;
  const auto message = [](const std::string& arg) {
    try {
      readTransformArg(arg, "--map-transform");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("1 2 3").find("16 numbers expected"), std::string::npos);
  EXPECT_NE(message("one two").find("neither a file nor 16 numbers"), std::string::npos);
  EXPECT_NE(message("1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1").find("last row 0 0 0 1"), std::string::npos);
  const std::string not_json = (dir / "a.json").string();
  writeFileAtomically(not_json, "{ not json");
  EXPECT_NE(message(not_json).find("not JSON"), std::string::npos);
  const std::string no_transform = (dir / "b.json").string();
  writeJsonAtomically(no_transform, nlohmann::json{{"robots", nlohmann::json::array()}});
  EXPECT_NE(message(no_transform).find("no T_gt_est"), std::string::npos);
  EXPECT_THROW(readTransformArg("x", "--t"), ConfigError);
  EXPECT_THROW(readTransformArg(no_transform, "--t"), InputError);
}

}  // namespace
}  // namespace mapfuse::eval
