#include "mapfuse/registration/descriptor_match.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "keypoint_frontend.hpp"

namespace mapfuse {
namespace {

float l2(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  const auto* x = reinterpret_cast<const float*>(a);
  const auto* y = reinterpret_cast<const float*>(b);
  float s = 0.0f;
  for (int i = 0; i < bytes / 4; ++i) s += (x[i] - y[i]) * (x[i] - y[i]);
  return std::sqrt(s);
}

}  // namespace

int countRatioTestMatches(const FeatureSet& query, const std::uint8_t* target, std::size_t rows,
                          double ratio, int max_query, int max_hamming) {
  if (rows < 2 || query.descriptor_bytes <= 0) return 0;
  const int bytes = query.descriptor_bytes;
  const std::size_t n = std::min(query.size(), static_cast<std::size_t>(std::max(0, max_query)));
  int good = 0;
  if (query.kind == DescriptorKind::kBinary) {
    const auto knn =
        registration::detail::hammingKnn2(query.descriptors.data(), n, target, rows, bytes);
    for (const auto& m : knn)
      if (m.best_distance <= max_hamming &&
          m.best_distance < ratio * static_cast<double>(m.second_distance))
        ++good;
    return good;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* q = query.descriptor(i);
    double best = std::numeric_limits<double>::infinity(), second = best;
    for (std::size_t j = 0; j < rows; ++j) {
      const double dist = l2(q, target + j * static_cast<std::size_t>(bytes), bytes);
      if (dist < best) {
        second = best;
        best = dist;
      } else if (dist < second) {
        second = dist;
      }
    }
    if (best < ratio * second) ++good;
  }
  return good;
}

}  // namespace mapfuse
