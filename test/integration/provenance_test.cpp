// Reproducible runs: report.json records the resolved pipeline (defaults written out), the --set
// overrides, the version and git commit and the data folders, and `mapfuse run --from
// report.json` runs the same configuration again; the ground truth a grabber read lies beside
// the estimate as a TUM file that `eval ate` reads directly.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

std::string bytesOf(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

nlohmann::json readJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

/// SLAM on the first 30 kitchen frames, no snapshots.
const char* kShortSlam =
    " --no-progress --set robots.0.grabber.params.last=29 --set outputs.snapshots=[]";

TEST(Provenance, RunFromReportGivesTheSameTrajectory) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const auto a = runMapfuse("run " + (sourceDir() / "pipelines" / "slam_7scenes.yaml").string() +
                            kShortSlam + " --out " + (dir / "a").string());
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const nlohmann::json report = readJson(dir / "a" / "report.json");
  ASSERT_TRUE(report.contains("provenance")) << report.dump(2);
  const nlohmann::json& prov = report["provenance"];
  EXPECT_FALSE(prov["mapfuse_version"].get<std::string>().empty());
  EXPECT_FALSE(prov["git_commit"].get<std::string>().empty());
  EXPECT_EQ(prov["overrides"],
            nlohmann::json({"robots.0.grabber.params.last=29", "outputs.snapshots=[]"}));
  ASSERT_EQ(prov["data_folders"].size(), 1u);
  EXPECT_TRUE(fs::path(prov["data_folders"][0].get<std::string>()).is_absolute());
  EXPECT_TRUE(fs::equivalent(prov["data_folders"][0].get<std::string>(), kitchen));
  // Defaults written out: the YAML gives the optimizer no params and the grabber no `first`.
  const nlohmann::json& p = prov["pipeline"];
  EXPECT_FALSE(p["slam"]["optimizer"]["params"].empty()) << p.dump(2);
  EXPECT_EQ(p["robots"][0]["grabber"]["params"]["last"], 29);
  EXPECT_TRUE(p["robots"][0]["grabber"]["params"].contains("first")) << p.dump(2);
  EXPECT_EQ(p["slam"]["keypoints"]["params"]["max_features"], 600);

  // Again from the report, from another working directory: the same trajectory, byte for byte.
  const auto b = runMapfuse("run --from " + (dir / "a" / "report.json").string() +
                            " --no-progress --out " + (dir / "b").string());
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const std::string ta = bytesOf(dir / "a" / "trajectory_robot1.txt");
  EXPECT_GT(ta.size(), 100u);
  EXPECT_EQ(ta, bytesOf(dir / "b" / "trajectory_robot1.txt"));
  EXPECT_EQ(readJson(dir / "b" / "report.json")["provenance"]["pipeline"], p);

  // --set on top of a report changes what it says.
  const auto c = runMapfuse("run --from " + (dir / "a" / "report.json").string() +
                            " --no-progress --set robots.0.grabber.params.last=9 --out " +
                            (dir / "c").string());
  ASSERT_EQ(c.exit_code, 0) << c.output;
  EXPECT_EQ(readJson(dir / "c" / "report.json")["frames_read"], 10) << c.output;

  // The ground truth beside the estimate: eval ate reads both and agrees with the report.
  ASSERT_TRUE(fs::is_regular_file(dir / "a" / "groundtruth_robot1.txt"));
  const auto ate =
      runMapfuse("eval ate --gt " + (dir / "a" / "groundtruth_robot1.txt").string() + " --est " +
                 (dir / "a" / "trajectory_robot1.txt").string() + " --json -");
  ASSERT_EQ(ate.exit_code, 0) << ate.output;
  const auto j = nlohmann::json::parse(ate.output);
  const double reported = report["robots"][0]["ate"]["translation_m"]["rmse"];
  EXPECT_NEAR(j["translation_m"]["rmse"].get<double>(), reported, 1e-5) << report["robots"][0];
}

TEST(Provenance, RunFromAFileThatIsNoReportSaysSo) {
  TempDir dir;
  std::ofstream(dir / "r.json") << R"({"pipeline": "x"})";
  const auto r =
      runMapfuse("run --from " + (dir / "r.json").string() + " --out " + (dir / "o").string());
  EXPECT_EQ(r.exit_code, 5) << r.output;  // a bad configuration (docs/cli.md)
  EXPECT_NE(r.output.find("has no provenance.pipeline"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o"));
}

}  // namespace
}  // namespace mapfuse::test
