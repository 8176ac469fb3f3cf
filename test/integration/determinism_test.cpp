// Determinism (docs/hardening.md): the same pipeline run twice gives byte-identical outputs, with
// the threads on (the grabber's decode thread, the refiner's and the optimizer's worker threads).
// report.json differs by its timings only and is not compared.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

std::string bytesOf(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// Runs `pipeline` twice into a and b and expects every output but report.json to be identical.
void expectIdenticalRuns(const std::string& pipeline, const std::string& settings,
                         const std::vector<std::string>& outputs) {
  TempDir dir;
  for (const char* run : {"a", "b"}) {
    const auto r = runMapfuse("run " + (sourceDir() / "pipelines" / pipeline).string() +
                              " --no-progress --set outputs.snapshots=[] " + settings + " --out " +
                              (dir / run).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  for (const auto& name : outputs) {
    const std::string a = bytesOf(dir / "a" / name), b = bytesOf(dir / "b" / name);
    EXPECT_FALSE(a.empty()) << name;
    EXPECT_TRUE(a == b) << name << " differs between two identical runs (" << a.size() << " vs "
                        << b.size() << " bytes)";
  }
}

TEST(Determinism, ReplayOfAKitchenPrefixIsByteIdentical) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  expectIdenticalRuns("replay_7scenes.yaml", "--set robots.0.grabber.params.last=59",
                      {"map.ply", "trajectory_robot1.txt"});
}

TEST(Determinism, SlamOnAKitchenPrefixWithThreadsIsByteIdentical) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  expectIdenticalRuns(
      "slam_7scenes.yaml",
      "--set robots.0.grabber.params.last=59 --set slam.refiner.params.threads=2 "
      "--set slam.optimizer.params.threads=2",
      {"map.ply", "trajectory_robot1.txt", "keyframes_robot1.txt", "graph_robot1.g2o"});
}

}  // namespace
}  // namespace mapfuse::test
