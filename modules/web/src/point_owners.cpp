#include "mapfuse/web/point_owners.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <unordered_set>

namespace mapfuse::web {
namespace {

constexpr float kOwnCellM = 0.10f;      // a fused voxel and the robot's voxel share this cell
constexpr float kNearestCellM = 0.25f;  // points this close share their nearest camera
constexpr std::size_t kMaxCamerasPerRobot = 500;
constexpr std::size_t kMaxRobots = 63;  // candidates are a 64-bit mask

std::int64_t cellKey(const Eigen::Vector3f& p, float cell_m) {
  // 21 bits per axis: +-1e6 cells, +-100 km at 10 cm.
  auto axis = [&](float v) {
    const auto c = static_cast<std::int64_t>(std::floor(v / cell_m));
    return static_cast<std::uint64_t>(c + (1 << 20)) & 0x1FFFFF;
  };
  return static_cast<std::int64_t>((axis(p.x()) << 42) | (axis(p.y()) << 21) | axis(p.z()));
}

}  // namespace

std::vector<int> assignOwners(const PointCloudRGB& map, const std::vector<RobotPoints>& robots) {
  std::vector<int> owner(map.size(), -1);
  const std::size_t nr = std::min(robots.size(), kMaxRobots);
  // Each robot's cameras, evenly thinned.
  std::vector<std::vector<Eigen::Vector3f>> cams(nr);
  std::uint64_t with_cameras = 0;
  for (std::size_t r = 0; r < nr; ++r) {
    const auto& all = robots[r].cameras;
    const std::size_t step = all.size() / kMaxCamerasPerRobot + 1;
    for (std::size_t i = 0; i < all.size(); i += step)
      if (all[i].allFinite()) cams[r].push_back(all[i]);
    if (!cams[r].empty()) with_cameras |= std::uint64_t{1} << r;
  }
  if (with_cameras == 0) return owner;
  std::vector<std::unordered_set<std::int64_t>> own(nr);
  for (std::size_t r = 0; r < nr; ++r)
    if (robots[r].own_map)
      for (const auto& p : robots[r].own_map->points)
        if (p.allFinite()) own[r].insert(cellKey(p, kOwnCellM));

  auto nearest = [&](const Eigen::Vector3f& p, std::uint64_t mask) {
    int best = -1;
    float best_d = std::numeric_limits<float>::infinity();
    for (std::size_t r = 0; r < nr; ++r) {
      if (!(mask >> r & 1)) continue;
      for (const auto& c : cams[r])
        if (const float d = (c - p).squaredNorm(); d < best_d) {
          best_d = d;
          best = static_cast<int>(r);
        }
    }
    return best;
  };
  struct PairHash {
    std::size_t operator()(const std::pair<std::int64_t, std::uint64_t>& k) const {
      return std::hash<std::int64_t>()(k.first) * 31 + std::hash<std::uint64_t>()(k.second);
    }
  };
  std::unordered_map<std::pair<std::int64_t, std::uint64_t>, int, PairHash> memo;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Eigen::Vector3f& p = map.points[i];
    if (!p.allFinite()) continue;
    std::uint64_t mask = 0;
    const std::int64_t k = cellKey(p, kOwnCellM);
    for (std::size_t r = 0; r < nr; ++r)
      if (own[r].count(k)) mask |= std::uint64_t{1} << r;
    mask &= with_cameras;
    if (mask == 0) mask = with_cameras;
    const std::int64_t coarse = cellKey(p, kNearestCellM);
    auto it = memo.find({coarse, mask});
    if (it == memo.end()) {
      // The coarse cell's centre stands for its points.
      const Eigen::Vector3f centre = (p / kNearestCellM).array().floor().matrix() * kNearestCellM +
                                     Eigen::Vector3f::Constant(kNearestCellM / 2);
      it = memo.emplace(std::make_pair(coarse, mask), nearest(centre, mask)).first;
    }
    owner[i] = it->second;
  }
  return owner;
}

}  // namespace mapfuse::web
