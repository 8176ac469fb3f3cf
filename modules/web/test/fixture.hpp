#pragma once
// A small output folder as `mapfuse run` writes it (map.ply, trajectory_<robot>.txt,
// graph_fused.g2o, report.json), made of a known scene: a 6 x 4 m room (floor at z = 0, three
// walls), two robots driving 1 m above the floor, one accepted link between them.
#include <filesystem>
#include <string>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/io/g2o.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/io/trajectory_io.hpp"

namespace mapfuse::web::test {

/// The room, every point moved by T (identity: z up).
inline PointCloudRGB roomCloud(const Eigen::Isometry3f& T = Eigen::Isometry3f::Identity(),
                               float step_m = 0.02f) {
  PointCloudRGB c;
  auto add = [&](Eigen::Vector3f p, std::array<std::uint8_t, 3> rgb) {
    c.points.push_back(T * p);
    c.colors.push_back(rgb);
  };
  for (float x = -3; x <= 3; x += step_m)
    for (float y = -2; y <= 2; y += step_m) add({x, y, 0}, {150, 120, 90});  // floor
  for (float z = step_m; z <= 2.5f; z += step_m) {
    for (float y = -2; y <= 2; y += step_m) {
      add({-3, y, z}, {90, 160, 90});
      add({3, y, z}, {90, 160, 90});
    }
    for (float x = -3; x <= 3; x += step_m) add({x, 2, z}, {90, 110, 170});
  }
  return c;
}

/// A camera at `p` looking along +x, image rows pointing down (-z).
inline Eigen::Isometry3d cameraAt(const Eigen::Vector3d& p) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);  // image right
  R.col(1) = Eigen::Vector3d(0, 0, -1);  // image down
  R.col(2) = Eigen::Vector3d(1, 0, 0);   // optical axis
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}

inline Trajectory robotPath(double y, int n = 40) {
  Trajectory t;
  for (int i = 0; i < n; ++i) t.push_back({0.1 * i, cameraAt({-2.5 + 4.5 * i / (n - 1), y, 1.0})});
  return t;
}

inline nlohmann::json fixtureReport() {
  return nlohmann::json::parse(R"({
    "pipeline": "fixture",
    "robots": [
      {"id": 1, "name": "robot1", "frames_read": 120,
       "slam": {"keyframes": 12, "lost": 0},
       "links": {"links_found": 1},
       "bytes_sent": {"keyframes": {"messages": 12, "bytes": 480000},
                      "graph": {"messages": 1, "bytes": 2000}}},
      {"id": 2, "name": "robot2", "frames_read": 90,
       "slam": {"keyframes": 9, "lost": 2},
       "links": {"links_found": 0},
       "bytes_sent": {"keyframes": {"messages": 9, "bytes": 350000}}}
    ],
    "fusion": {"groups": [{"robots": [1, 2]}],
               "links": [{"observer": "r1:3", "observed": "r2:5", "cue": "detection",
                          "accepted": true}]},
    "accuracy": {"group1": {"ate_joint": {"translation_m": {"rmse": 0.0123}}}}
  })");
}

/// Writes the folder (node k of robot r in the fused graph is at x = -2 + 0.5 k, y = -1 or 1).
inline void writeFixtureFolder(const std::filesystem::path& dir,
                               const PointCloudRGB& map = roomCloud()) {
  std::filesystem::create_directories(dir);
  io::writePly(map, (dir / "map.ply").string());
  io::writeTumTrajectory(robotPath(-1.0), (dir / "trajectory_robot1.txt").string());
  io::writeTumTrajectory(robotPath(1.0), (dir / "trajectory_robot2.txt").string());
  PoseGraph g;
  for (int i = 0; i < 8; ++i) {
    g.addNode({{1, i}, cameraAt({-2.0 + 0.5 * i, -1.0, 1.0}), 0.0, false});
    g.addNode({{2, i}, cameraAt({-2.0 + 0.5 * i, 1.0, 1.0}), 0.0, false});
  }
  io::G2oWriteOptions o;
  o.ids = io::G2oIds::kAuto;
  io::writeG2o(g, (dir / "graph_fused.g2o").string(), o);
  writeFileAtomically((dir / "report.json").string(), fixtureReport().dump(2));
}

/// report.json of a live version (as LiveFusion publishes it).
inline nlohmann::json liveReport(int version) {
  nlohmann::json r = nlohmann::json::parse(R"({
    "mode": "live", "final": false, "pipeline": "fixture",
    "robots": [
      {"id": 1, "name": "robot1", "frames": 40, "keyframes": 6, "links": 1, "bytes": 250000,
       "lost": 1, "lag_s": 0.75},
      {"id": 2, "name": "robot2", "frames": 30, "keyframes": 4, "links": 0, "bytes": 160000}
    ],
    "fusion": {"groups": [{"robots": [1, 2]}], "links": []}
  })");
  r["version"] = version;
  return r;
}

/// Publishes `dir`/live as a live run does: a fresh folder put in place of the old one.
inline void publishLiveVersion(const std::filesystem::path& dir, int version,
                               const PointCloudRGB& map) {
  namespace fs = std::filesystem;
  const fs::path fresh = dir / ("live.tmp-" + std::to_string(version));
  fs::create_directories(fresh);
  io::writePly(map, (fresh / "map.ply").string());
  io::writeTumTrajectory(robotPath(-1.0, 10 + version), (fresh / "trajectory_robot1.txt").string());
  io::writeTumTrajectory(robotPath(1.0, 10 + version), (fresh / "trajectory_robot2.txt").string());
  writeFileAtomically((fresh / "report.json").string(), liveReport(version).dump(2));
  const fs::path live = dir / "live", old = dir / "live.old";
  fs::remove_all(old);
  if (fs::exists(live)) fs::rename(live, old);
  fs::rename(fresh, live);
  fs::remove_all(old);
}

/// The room, cut at x <= `x_max_m` (a map that grows along x as the robots drive).
inline PointCloudRGB roomUpTo(float x_max_m) {
  PointCloudRGB all = roomCloud(), c;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all.points[i].x() <= x_max_m) {
      c.points.push_back(all.points[i]);
      c.colors.push_back(all.colors[i]);
    }
  return c;
}

}  // namespace mapfuse::web::test
