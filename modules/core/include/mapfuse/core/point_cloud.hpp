#pragma once
// A plain coloured point cloud exchanged between stages, so headers that everything includes do not
// pull in PCL templates. io converts it to pcl::PointCloud<pcl::PointXYZRGB> for PLY/PCD.
#include <array>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace mapfuse {

struct PointCloudRGB {
  std::vector<Eigen::Vector3f> points;              ///< metres, in the map frame
  std::vector<std::array<std::uint8_t, 3>> colors;  ///< R, G, B; same size as points (or empty)
  std::vector<Eigen::Vector3f> normals;             ///< optional; same size as points or empty

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  void reserve(std::size_t n) {
    points.reserve(n);
    colors.reserve(n);
  }
  /// Axis-aligned bounds; {+inf, -inf} when empty.
  std::pair<Eigen::Vector3f, Eigen::Vector3f> bounds() const {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    Eigen::Vector3f hi = -lo;
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    return {lo, hi};
  }
};

}  // namespace mapfuse
