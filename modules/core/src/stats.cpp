#include "mapfuse/core/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mapfuse {
namespace {

template <class T>
double interpolatedPercentile(std::vector<T>& v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double pos = std::clamp(q, 0.0, 100.0) / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  // Selection instead of a full sort: the maps' error samples have millions of values.
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  const double a = v[lo];
  const double b = lo + 1 < v.size()
                       ? *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(lo) + 1, v.end())
                       : a;
  return a + (b - a) * (pos - static_cast<double>(lo));
}

}  // namespace

double percentile(std::vector<double> v, double q) {
  return interpolatedPercentile(v, q);
}
double percentile(std::vector<float> v, double q) {
  return interpolatedPercentile(v, q);
}
double median(std::vector<double> v) {
  return interpolatedPercentile(v, 50.0);
}

}  // namespace mapfuse
