#include "mapfuse/sim/visibility.hpp"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::sim {

std::string formatVisibilityLine(const VisibilityRecord& r) {
  const Eigen::Quaterniond q(r.T_camera_base.rotation());
  const Eigen::Vector3d t = r.T_camera_base.translation();
  char buf[512];
  std::snprintf(
      buf, sizeof buf, "%.6f %d %d %d %.4f %d %d %d %d %d %.6f %.6f %.6f %.7f %.7f %.7f %.7f",
      r.timestamp_s, r.frame, r.robot_id, r.in_view ? 1 : 0, r.visible_fraction, r.visible_px,
      r.u_min, r.v_min, r.u_max, r.v_max, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return buf;
}

std::string formatVisibility(const std::vector<VisibilityRecord>& records) {
  std::string out =
      "# mapfuse simulator visibility: one line per frame and other robot\n"
      "# timestamp frame robot_id in_view visible_fraction visible_px u_min v_min u_max v_max "
      "tx ty tz qx qy qz qw\n"
      "# box inclusive in pixels (-1: nothing visible); pose = T_camera_base of the robot seen\n";
  for (const auto& r : records) {
    out += formatVisibilityLine(r);
    out += '\n';
  }
  return out;
}

std::vector<VisibilityRecord> readVisibility(const std::string& path) {
  std::istringstream in(readFile(path));
  std::vector<VisibilityRecord> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    VisibilityRecord r;
    int in_view = 0;
    double t[3], q[4];
    ls >> r.timestamp_s >> r.frame >> r.robot_id >> in_view >> r.visible_fraction >> r.visible_px >>
        r.u_min >> r.v_min >> r.u_max >> r.v_max >> t[0] >> t[1] >> t[2] >> q[0] >> q[1] >> q[2] >>
        q[3];
    std::string rest;
    if (ls.fail() || (ls >> rest))
      throw IoError(path + ":" + std::to_string(n) +
                    ": expected 17 values (timestamp frame robot_id in_view visible_fraction "
                    "visible_px u_min v_min u_max v_max tx ty tz qx qy qz qw)");
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    if (!(std::abs(quat.norm() - 1.0) < 1e-3))
      throw IoError(path + ":" + std::to_string(n) + ": quaternion is not of unit length");
    r.in_view = in_view != 0;
    r.T_camera_base = Eigen::Isometry3d::Identity();
    r.T_camera_base.linear() = quat.normalized().toRotationMatrix();
    r.T_camera_base.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    out.push_back(r);
  }
  return out;
}

}  // namespace mapfuse::sim
