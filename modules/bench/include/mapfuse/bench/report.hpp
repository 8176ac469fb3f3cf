#pragma once
// What every benchmark gives its caller: the figures as JSON and the table a person reads. The
// program prints the table and writes the JSON where --json says (docs/cli.md).
#include <cmath>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace mapfuse::bench {

struct BenchReport {
  nlohmann::json json;
  std::string table;
};

/// The first three fields of /proc/loadavg ("" where there is none): CPU and wall figures are
/// only comparable beside it.
std::string loadAverage();

/// A JSON file (a report.json of a run); IoError naming it when it is not JSON.
nlohmann::json readJsonFile(const std::filesystem::path& p);

/// report.json's final joint ATE of group 1 (accuracy.group1.ate_joint.translation_m.rmse);
/// `fallback` when the report has none, or an IoError when `fallback` is NaN (the default).
double jointAte(const nlohmann::json& report, double fallback = std::nan(""));

}  // namespace mapfuse::bench
