#include "mapfuse/eval/report.hpp"

#include <filesystem>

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

}  // namespace
}  // namespace mapfuse::eval
