#include "mapfuse/web/output_folder.hpp"

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "fixture.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"
#include "mapfuse/web/map_payload.hpp"
#include "mapfuse/web/up_direction.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

TEST(OutputFolder, ServesWhatTheFolderHolds) {
  mapfuse::test::TempDir dir;
  test::writeFixtureFolder(dir.path());
  OutputFolder f(dir.path().string(), 5000);
  EXPECT_EQ(f.report()["robots"][1]["name"], "robot2");
  std::size_t total = 0;
  const PointCloudRGB map = decodeMapPayload(*f.mapPayload(), &total);
  EXPECT_LE(map.size(), 5000u);
  EXPECT_GE(map.size(), 3500u);
  EXPECT_EQ(total, test::roomCloud().size());

  const nlohmann::json t = f.trajectories();
  ASSERT_EQ(t["robots"].size(), 2u);
  EXPECT_EQ(t["robots"][0]["name"], "robot1");
  EXPECT_EQ(t["robots"][0]["id"], 1);
  EXPECT_EQ(t["robots"][0]["poses"].size(), 40u);
  EXPECT_NEAR(t["robots"][1]["poses"][0][2].get<double>(), 1.0, 1e-9);  // y of robot2
  EXPECT_NE(t["robots"][0]["color"], t["robots"][1]["color"]);

  // The link r1:3 -> r2:5 at its nodes' poses in graph_fused.g2o.
  const nlohmann::json l = f.links()["links"];
  ASSERT_EQ(l.size(), 1u);
  EXPECT_NEAR(l[0]["a"][0].get<double>(), -0.5, 1e-9);
  EXPECT_NEAR(l[0]["a"][1].get<double>(), -1.0, 1e-9);
  EXPECT_NEAR(l[0]["b"][0].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(l[0]["b"][1].get<double>(), 1.0, 1e-9);
  EXPECT_TRUE(l[0]["accepted"].get<bool>());
}

TEST(OutputFolder, VersionChangesWhenAFileIsReplaced) {
  mapfuse::test::TempDir dir;
  test::writeFixtureFolder(dir.path());
  OutputFolder f(dir.path().string(), 1000);
  const nlohmann::json v1 = f.versionJson();
  EXPECT_EQ(f.versionJson(), v1);  // nothing changed, nothing moves
  // An atomic rewrite (rename onto the name) with more points, as a live server does.
  PointCloudRGB bigger = test::roomCloud();
  bigger.points.push_back({0, 0, 1});
  bigger.colors.push_back({255, 0, 0});
  io::writePly(bigger, (dir.path() / "map.ply").string());
  const nlohmann::json v2 = f.versionJson();
  EXPECT_NE(v2["version"], v1["version"]);
  EXPECT_NE(v2["parts"]["map"], v1["parts"]["map"]);
  EXPECT_EQ(v2["parts"]["trajectories"], v1["parts"]["trajectories"]);
  std::size_t total = 0;
  (void)decodeMapPayload(*f.mapPayload(), &total);
  EXPECT_EQ(total, bigger.size());
  // report.json's own version is passed on.
  nlohmann::json r = test::fixtureReport();
  r["version"] = 7;
  writeFileAtomically((dir.path() / "report.json").string(), r.dump());
  const nlohmann::json v3 = f.versionJson();
  EXPECT_EQ(v3["report_version"], 7);
  EXPECT_NE(v3["parts"]["report"], v2["parts"]["report"]);
}

TEST(OutputFolder, SymlinksLeadingOutAreNotRead) {
  mapfuse::test::TempDir dir;
  test::writeFixtureFolder(dir.path() / "elsewhere");
  fs::create_directories(dir.path() / "out");
  fs::create_symlink(dir.path() / "elsewhere" / "map.ply", dir.path() / "out" / "map.ply");
  fs::create_symlink(dir.path() / "elsewhere" / "report.json", dir.path() / "out" / "report.json");
  fs::create_symlink(dir.path() / "elsewhere" / "trajectory_robot1.txt",
                     dir.path() / "out" / "trajectory_robot1.txt");
  OutputFolder f((dir.path() / "out").string(), 1000);
  EXPECT_EQ(decodeMapPayload(*f.mapPayload()).size(), 0u);
  EXPECT_TRUE(f.report().empty());
  const nlohmann::json t = f.trajectories()["robots"];
  ASSERT_EQ(t.size(), 1u);
  EXPECT_TRUE(t[0]["poses"].empty());
}

TEST(OutputFolder, FollowsTheLiveFolderThenTheFinalOutputs) {
  mapfuse::test::TempDir dir;
  // An earlier run's outputs, then a live run starts publishing into live/.
  test::writeFixtureFolder(dir.path());
  OutputFolder f(dir.path().string(), 100000);
  EXPECT_EQ(f.current(), dir.path().string());
  EXPECT_FALSE(f.versionJson()["live"].get<bool>());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a later mtime, on any file system
  test::publishLiveVersion(dir.path(), 1, test::roomUpTo(-1.0f));
  EXPECT_EQ(f.current(), (dir.path() / "live").string());
  const nlohmann::json v1 = f.versionJson();
  EXPECT_TRUE(v1["live"].get<bool>());
  EXPECT_EQ(v1["report_version"], 1);
  std::size_t total = 0;
  (void)decodeMapPayload(*f.mapPayload(), &total);
  EXPECT_EQ(total, test::roomUpTo(-1.0f).size());
  EXPECT_EQ(f.trajectories()["robots"][0]["poses"].size(), 11u);

  test::publishLiveVersion(dir.path(), 2, test::roomUpTo(1.0f));
  const nlohmann::json v2 = f.versionJson();
  EXPECT_NE(v2["version"], v1["version"]);
  EXPECT_EQ(v2["report_version"], 2);
  (void)decodeMapPayload(*f.mapPayload(), &total);
  EXPECT_EQ(total, test::roomUpTo(1.0f).size());

  // The run ends: its own outputs, newer than the last live version, are shown.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  test::writeFixtureFolder(dir.path());
  EXPECT_EQ(f.current(), dir.path().string());
  EXPECT_FALSE(f.versionJson()["live"].get<bool>());
  (void)decodeMapPayload(*f.mapPayload(), &total);
  EXPECT_EQ(total, test::roomCloud().size());

  // Not following: the folder itself, always.
  test::publishLiveVersion(dir.path(), 3, test::roomUpTo(0.0f));
  EXPECT_EQ(OutputFolder(dir.path().string(), 10, "").current(), dir.path().string());
  EXPECT_EQ(f.current(), (dir.path() / "live").string());
}

TEST(OutputFolder, ALiveFolderLeadingOutIsNotFollowed) {
  mapfuse::test::TempDir dir;
  test::publishLiveVersion(dir.path() / "elsewhere", 1, test::roomUpTo(0.0f));
  fs::create_directories(dir.path() / "out");
  fs::create_directory_symlink(dir.path() / "elsewhere" / "live", dir.path() / "out" / "live");
  OutputFolder f((dir.path() / "out").string(), 1000);
  EXPECT_EQ(f.current(), (dir.path() / "out").string());
  EXPECT_TRUE(f.report().empty());
}

TEST(OutputFolder, MapPointsAreGroupedByRobot) {
  mapfuse::test::TempDir dir;
  test::writeFixtureFolder(dir.path());
  OutputFolder f(dir.path().string(), 1000000);
  std::vector<MapGroup> groups;
  (void)decodeMapPayload(*f.mapPayload(), nullptr, &groups);
  ASSERT_EQ(groups.size(), 2u);
  // robot1 drives along y = -1, robot2 along y = +1: each has its half of the room.
  for (const auto& c : decodeMap(*f.mapPayload()).chunks) {
    ASSERT_TRUE(c.robot == "robot1" || c.robot == "robot2") << c.robot;
    for (const auto& p : c.points.points) {
      if (std::abs(p.y()) < 0.2f) continue;  // the middle is a matter of 25 cm cells
      EXPECT_EQ(c.robot == "robot1", p.y() < 0) << c.id << " y " << p.y();
    }
  }
}

TEST(OutputFolder, MissingFolderIsAnError) {
  EXPECT_THROW(OutputFolder("/nonexistent/mapfuse-out", 10), IoError);
}

TEST(UpDirection, FloorOfAnUprightAndATiltedRoom) {
  const std::vector<Trajectory> cams = {test::robotPath(-1.0), test::robotPath(1.0)};
  const UpDirection up = estimateUp({}, test::roomCloud(), cams);
  EXPECT_EQ(up.source, "floor");
  EXPECT_GT(up.up.dot(Eigen::Vector3d::UnitZ()), 0.999);
  EXPECT_NEAR(up.floor_offset_m, 0.0, 0.02);

  // The same room and cameras, tilted 25 degrees and moved: up follows the floor, not the axes.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(25 * M_PI / 180, Eigen::Vector3d(1, 1, 0).normalized()).matrix();
  T.translation() = Eigen::Vector3d(0.3, -2, 5);
  std::vector<Trajectory> tilted = cams;
  for (auto& t : tilted)
    for (auto& p : t) p.T_world_camera = T * p.T_world_camera;
  const UpDirection u2 = estimateUp({}, test::roomCloud(T.cast<float>()), tilted);
  EXPECT_EQ(u2.source, "floor");
  EXPECT_GT(u2.up.dot(T.linear() * Eigen::Vector3d::UnitZ()), 0.999);

  // Without cameras the floor still bounds the room (the open side has no ceiling).
  const UpDirection u3 = estimateUp({}, test::roomCloud(T.cast<float>()), {});
  EXPECT_EQ(u3.source, "floor");
  EXPECT_GT(std::abs(u3.up.dot(T.linear() * Eigen::Vector3d::UnitZ())), 0.999);
}

TEST(UpDirection, FloorSpreadByDepthNoise) {
  // The floor spread by a Kinect's noise at 5 m (sigma 4 cm): a third of it lies more than 2 cm
  // below the plane, and it is still the floor (the simulated room's map is so, far away).
  PointCloudRGB room = test::roomCloud();
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.04f);
  for (auto& p : room.points)
    if (p.z() == 0.0f) p.z() += noise(rng);
  const UpDirection up = estimateUp({}, room, {test::robotPath(-1.0), test::robotPath(1.0)});
  EXPECT_EQ(up.source, "floor");
  EXPECT_GT(up.up.dot(Eigen::Vector3d::UnitZ()), 0.99);
  // Through the middle of the spread, not under it (where nothing noisy is "below").
  EXPECT_NEAR(up.floor_offset_m, 0.0, 0.01);
}

TEST(UpDirection, WhatTheReportSaysComesFirst) {
  const UpDirection g = estimateUp({{"gravity", {0, -9.81, 0}}}, test::roomCloud(), {});
  EXPECT_EQ(g.source, "report");
  EXPECT_GT(g.up.dot(Eigen::Vector3d::UnitY()), 0.999);
  const UpDirection u = estimateUp({{"up", {1, 0, 0}}}, test::roomCloud(), {});
  EXPECT_GT(u.up.dot(Eigen::Vector3d::UnitX()), 0.999);
  // No map and no cameras: the default.
  EXPECT_EQ(estimateUp({}, {}, {}).source, "default");
}

}  // namespace mapfuse::web
