#pragma once
// Summary statistics of a list of non-negative errors (metres, degrees, ...), as printed by TUM's
// evaluate_ate.py / evaluate_rpe.py and evo: RMSE, mean, median, standard deviation, min, max.
#include <cstddef>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace mapfuse::eval {

struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0.0;  ///< sqrt(mean(e^2))
  double mean = 0.0;
  double median = 0.0;  ///< middle value; mean of the two middle values for an even count
  double stddev = 0.0;  ///< population standard deviation (numpy.std, as in TUM's scripts)
  double min = 0.0;
  double max = 0.0;
};

/// Statistics of `errors`; all zero when it is empty.
ErrorStats computeErrorStats(std::vector<double> errors);

/// {"count", "rmse", "mean", "median", "std", "min", "max"}.
void to_json(nlohmann::json& j, const ErrorStats& s);

}  // namespace mapfuse::eval
