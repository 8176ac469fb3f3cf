#pragma once
// TUM trajectories: one pose per line, `timestamp tx ty tz qx qy qz qw` (seconds, metres,
// unit quaternion), camera-to-world; '#' starts a comment line.
#include <string>

#include "mapfuse/core/trajectory.hpp"

namespace mapfuse::io {

/// Reads a TUM trajectory. Throws IoError "file:line: what is wrong" on a malformed line.
Trajectory readTumTrajectory(const std::string& path);

/// Writes atomically, full double precision; `header` lines are written as '# ' comments.
void writeTumTrajectory(const Trajectory& trajectory, const std::string& path,
                        const std::string& header = "");

/// The text writeTumTrajectory writes.
std::string formatTumTrajectory(const Trajectory& trajectory, const std::string& header = "");

}  // namespace mapfuse::io
