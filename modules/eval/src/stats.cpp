#include "mapfuse/eval/stats.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

namespace mapfuse::eval {

ErrorStats computeErrorStats(std::vector<double> errors) {
  ErrorStats s;
  s.count = errors.size();
  if (errors.empty()) return s;
  const double n = static_cast<double>(errors.size());
  double sum = 0.0, sum_sq = 0.0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0.0;  // two-pass for accuracy when the spread is small against the mean
  for (double e : errors) var += (e - s.mean) * (e - s.mean);
  s.stddev = std::sqrt(var / n);
  std::sort(errors.begin(), errors.end());
  s.min = errors.front();
  s.max = errors.back();
  const std::size_t mid = errors.size() / 2;
  s.median = errors.size() % 2 == 1 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return s;
}

void to_json(nlohmann::json& j, const ErrorStats& s) {
  j = nlohmann::json{{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
                     {"std", s.stddev},  {"min", s.min},   {"max", s.max}};
}

}  // namespace mapfuse::eval
