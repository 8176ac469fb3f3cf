#pragma once
// visibility.txt: for every frame of a robot and every other robot, whether that robot is in
// view, where, how much of it, and its true pose (docs/simulator.md). One line each:
//   timestamp frame robot_id in_view visible_fraction visible_px u_min v_min u_max v_max
//   tx ty tz qx qy qz qw
// (u, v) in pixels, box inclusive, -1 when nothing is visible; the pose is T_camera_base of the
// other robot's base (floor under its centre, x forward, z up) in this robot's camera frame.
// '#' starts a comment line.
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace mapfuse::sim {

struct VisibilityRecord {
  double timestamp_s = 0.0;
  int frame = 0;
  int robot_id = 0;  ///< the robot seen (its id in scene.yaml)
  bool in_view = false;
  double visible_fraction = 0.0;
  int visible_px = 0;
  int u_min = -1, v_min = -1, u_max = -1, v_max = -1;
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
};

/// The header comment and one line per record.
std::string formatVisibility(const std::vector<VisibilityRecord>& records);
/// One line (no newline).
std::string formatVisibilityLine(const VisibilityRecord& r);
/// Reads a visibility.txt; throws IoError "file:line: what is wrong".
std::vector<VisibilityRecord> readVisibility(const std::string& path);

}  // namespace mapfuse::sim
