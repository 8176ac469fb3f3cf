#pragma once
// Order statistics of a sample, one rule for every report and benchmark: the percentile is
// linearly interpolated between the two nearest ranks (numpy's default), q in [0, 100].
#include <vector>

namespace mapfuse {

/// The q-th percentile (q in [0, 100], clamped) of `v`, interpolated linearly between the
/// nearest ranks; NaN when `v` is empty. `v` is taken by value because it is reordered.
double percentile(std::vector<double> v, double q);
double percentile(std::vector<float> v, double q);

/// percentile(v, 50): the middle value, the mean of the two middle ones for an even count.
double median(std::vector<double> v);

}  // namespace mapfuse
