#include "mapfuse/io/trajectory_io.hpp"

#include <sstream>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"
#include "text_parse.hpp"

namespace mapfuse::io {

Trajectory readTumTrajectory(const std::string& path) {
  std::string text;
  try {
    text = readFile(path);
  } catch (const IoError&) {
    throw IoError("cannot read trajectory '" + path + "': it does not exist or is not readable");
  }
  Trajectory out;
  detail::forEachLine(text, [&](std::size_t line, std::string_view content) {
    const auto f = detail::splitFields(content);
    if (f.empty() || f[0][0] == '#') return;
    if (f.size() != 8)
      throw IoError(detail::where(path, line) + "has " + std::to_string(f.size()) +
                    " values, expected 8 (timestamp tx ty tz qx qy qz qw)");
    static const char* names[] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = detail::parseDouble(f[i], path, line, names[i]);
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-2)
      throw IoError(detail::where(path, line) + "quaternion has norm " + std::to_string(q.norm()) +
                    ", expected 1");
    q.normalize();
    out.push_back({v[0], poseFromTranslationQuaternion({v[1], v[2], v[3]}, q)});
  });
  return out;
}

std::string formatTumTrajectory(const Trajectory& trajectory, const std::string& header) {
  std::ostringstream out;
  if (!header.empty()) {
    std::istringstream lines(header);
    for (std::string l; std::getline(lines, l);) out << "# " << l << '\n';
  }
  for (const auto& p : trajectory) {
    if (!isValidPose(p.T_world_camera, 1e-4) || !std::isfinite(p.timestamp_s))
      throw InputError("trajectory pose at t=" + std::to_string(p.timestamp_s) +
                       " s is not a valid rigid transform (" + describePose(p.T_world_camera) +
                       ")");
    const Eigen::Vector3d t = p.T_world_camera.translation();
    Eigen::Quaterniond q(p.T_world_camera.rotation());
    q.normalize();
    out << detail::formatDouble(p.timestamp_s);
    for (double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()})
      out << ' ' << detail::formatDouble(v);
    out << '\n';
  }
  return out.str();
}

void writeTumTrajectory(const Trajectory& trajectory, const std::string& path,
                        const std::string& header) {
  writeFileAtomically(path, formatTumTrajectory(trajectory, header));
}

}  // namespace mapfuse::io
