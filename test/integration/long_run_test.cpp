// Memory over a long run (docs/hardening.md): the same kitchen frames replayed several times
// (one robot per repeat: robots run one after the other into one map) must not grow the peak RSS
// with the number of frames. Replay keeps nothing per frame but its pose, so the peak stays at
// the map's size; SLAM keeps its keyframes' images (the map is re-projected from them at the end,
// and they are what a robot uploads), so it grows by its keyframes, never by the frames.
// The full measurement (the whole kitchen, 5 repeats) is a manual command in docs/hardening.md.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

/// A pipeline of `repeats` robots, each replaying kitchen frames 0..last.
std::string repeatedPipeline(const fs::path& dir, const fs::path& kitchen, int repeats, int last,
                             bool slam) {
  std::string yaml = "name: long_run\nrobots:\n";
  for (int i = 1; i <= repeats; ++i)
    yaml += "  - {id: " + std::to_string(i) +
            ", grabber: {type: seven_scenes, params: {path: " + kitchen.string() +
            ", last: " + std::to_string(last) + "}}}\n";
  if (slam)
    yaml +=
        "poses: slam\nslam:\n  keypoints: {type: orb, params: {max_features: 600}}\n"
        "  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}\n"
        "  graph: {type: keyframe_graph}\n  optimizer: {type: ceres}\n";
  yaml += "mapper: {type: voxel, params: {leaf_size_m: 0.01}}\noutputs: {map: {type: ply}}\n";
  const fs::path path = dir / ("repeat" + std::to_string(repeats) + ".yaml");
  std::ofstream(path) << yaml;
  return path.string();
}

struct RunMemory {
  double peak_rss_mib = 0;
  long keyframes = 0;  ///< over all robots (SLAM)
  long frames = 0;
};

RunMemory runRepeated(const fs::path& kitchen, int repeats, int last, bool slam) {
  TempDir dir;
  const auto r = runMapfuse("run " + repeatedPipeline(dir.path(), kitchen, repeats, last, slam) +
                            " --no-progress --out " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "out" / "report.json");
  const auto report = nlohmann::json::parse(in);
  RunMemory m;
  m.peak_rss_mib = report["memory"]["peak_rss_mib"].get<double>();
  m.frames = report["frames_read"].get<long>();
  for (const auto& robot : report["robots"])
    if (robot.contains("slam")) m.keyframes += robot["slam"]["keyframes"].get<long>();
  return m;
}

// One 640x480 RGB-D frame in memory: float depth + RGB colour.
constexpr double kFrameMib = 640.0 * 480.0 * (4 + 3) / (1024.0 * 1024.0);

TEST(LongRun, ReplayPeakMemoryDoesNotGrowWithRepeats) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  const RunMemory two = runRepeated(kitchen, 2, 29, false);
  const RunMemory five = runRepeated(kitchen, 5, 29, false);
  std::cout << "replay peak RSS: " << two.peak_rss_mib << " MiB (60 frames), " << five.peak_rss_mib
            << " MiB (150 frames)\n";
  EXPECT_EQ(five.frames, 150);
  // 90 more frames would be ~190 MiB if they were kept; the map is the same. Peak RSS also moves
  // with the prefetch queue and the allocator (a CI run measured +13 MiB), so the bound is a
  // quarter of what keeping the frames would cost.
  EXPECT_LT(five.peak_rss_mib - two.peak_rss_mib, 0.25 * (five.frames - two.frames) * kFrameMib)
      << "peak RSS " << two.peak_rss_mib << " MiB (2 repeats) vs " << five.peak_rss_mib
      << " MiB (5 repeats)";
}

TEST(LongRun, SlamPeakMemoryGrowsByKeyframesNotFrames) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  const RunMemory two = runRepeated(kitchen, 2, 29, true);
  const RunMemory five = runRepeated(kitchen, 5, 29, true);
  const double growth = five.peak_rss_mib - two.peak_rss_mib;
  std::cout << "SLAM peak RSS: " << two.peak_rss_mib << " MiB (" << two.frames << " frames, "
            << two.keyframes << " keyframes), " << five.peak_rss_mib << " MiB (" << five.frames
            << " frames, " << five.keyframes << " keyframes)\n";
  const double keyframe_bytes = (five.keyframes - two.keyframes) * kFrameMib;
  const double frame_bytes = (five.frames - two.frames) * kFrameMib;
  EXPECT_LT(growth, 1.5 * keyframe_bytes + 20.0)
      << "peak RSS " << two.peak_rss_mib << " -> " << five.peak_rss_mib << " MiB for "
      << five.keyframes - two.keyframes << " more keyframes, " << five.frames - two.frames
      << " more frames";
  EXPECT_LT(growth, 0.5 * frame_bytes);
}

}  // namespace
}  // namespace mapfuse::test
