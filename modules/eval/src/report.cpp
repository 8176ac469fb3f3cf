#include "mapfuse/eval/report.hpp"

#include <filesystem>
#include <sstream>
#include <vector>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::eval {

nlohmann::json timingToJson(const TimingStats& stats) {
  return nlohmann::json{{"count", stats.count()},
                        {"total_ms", stats.total()},
                        {"median_ms", stats.median()},
                        {"p95_ms", stats.percentile(95.0)},
                        {"max_ms", stats.max()}};
}

nlohmann::json timingToJson(const StageTimes& times) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, stats] : times.all()) j[stage] = timingToJson(stats);
  return j;
}

nlohmann::json peakMemoryJson() {
  const std::size_t bytes = peakRssBytes();
  return nlohmann::json{{"peak_rss_bytes", bytes},
                        {"peak_rss_mib", static_cast<double>(bytes) / (1024.0 * 1024.0)}};
}

void writeJsonAtomically(const std::string& path, const nlohmann::json& j, int indent) {
  // NaN/inf are not JSON; nlohmann writes them as null, which readers handle.
  writeFileAtomically(path, j.dump(indent) + "\n");
}

namespace {

std::vector<double> transformFromReport(const std::string& path, const std::string& what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(readFile(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + " " + path + ": not JSON (" + e.what() + ")");
  }
  const nlohmann::json::json_pointer candidates[] = {
      nlohmann::json::json_pointer("/accuracy/group1/ate_joint/transform/T_gt_est"),
      nlohmann::json::json_pointer("/robots/0/ate/transform/T_gt_est"),
      nlohmann::json::json_pointer("/transform/T_gt_est")};
  for (const auto& ptr : candidates)
    if (j.contains(ptr) && j.at(ptr).is_array()) return j.at(ptr).get<std::vector<double>>();
  throw InputError(what + " " + path +
                   ": no T_gt_est at accuracy.group1.ate_joint.transform, robots[0].ate."
                   "transform or transform");
}

std::vector<double> transformFromText(const std::string& arg, const std::string& what) {
  std::string s = arg;
  for (char& c : s)
    if (c == ',') c = ' ';
  std::istringstream in(s);
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  if (!in.eof()) throw ConfigError(what + ": '" + arg + "' is neither a file nor 16 numbers");
  return v;
}

}  // namespace

Eigen::Matrix4d readTransformArg(const std::string& arg, const std::string& what) {
  const std::vector<double> v = std::filesystem::is_regular_file(arg)
                                    ? transformFromReport(arg, what)
                                    : transformFromText(arg, what);
  if (v.size() != 16)
    throw InputError(what + " " + arg + ": 16 numbers expected (row-major 4x4), got " +
                     std::to_string(v.size()));
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
  if (!T.allFinite() || (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError(what + " " + arg + ": not a finite rigid 4x4 (last row 0 0 0 1)");
  return T;
}

}  // namespace mapfuse::eval
