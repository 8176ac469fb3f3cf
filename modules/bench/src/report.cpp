#include "mapfuse/bench/report.hpp"

#include <fstream>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::bench {

std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return in ? a + " " + b + " " + c : "";
}

nlohmann::json readJsonFile(const std::filesystem::path& p) {
  try {
    return nlohmann::json::parse(readFile(p.string()));
  } catch (const nlohmann::json::exception& e) {
    throw IoError(p.string() + ": not JSON (" + e.what() + ")");
  }
}

double jointAte(const nlohmann::json& report, double fallback) {
  const auto where = "/accuracy/group1/ate_joint/translation_m/rmse"_json_pointer;
  if (report.contains(where)) return report.at(where).get<double>();
  if (std::isnan(fallback)) throw IoError("the run's report.json has no joint ATE of group 1");
  return fallback;
}

}  // namespace mapfuse::bench
