#include "mapfuse/mapping/voxel_mapper.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "mapfuse/core/timing.hpp"
#include "voxel_table.hpp"

namespace mapfuse::mapping {

std::string VoxelMapperParams::validate() const {
  if (!(leaf_size_m > 0.0) || !std::isfinite(leaf_size_m))
    return "leaf_size_m must be > 0 (got " + std::to_string(leaf_size_m) + ")";
  if (!(min_depth_m >= 0.0)) return "min_depth_m must be >= 0";
  if (!(max_depth_m > min_depth_m))
    return "max_depth_m (" + std::to_string(max_depth_m) + ") must be > min_depth_m (" +
           std::to_string(min_depth_m) + ")";
  if (pixel_stride < 1) return "pixel_stride must be >= 1";
  if (min_points_per_voxel < 1) return "min_points_per_voxel must be >= 1";
  return "";
}

namespace {

/// One back-projected point: its voxel and its offset inside the voxel (voxel units).
struct KeyedPoint {
  std::uint64_t key;
  float fx, fy, fz;
  std::array<std::uint8_t, 3> rgb;
};

/// Colour sums have 21 bits per channel and offset sums are float: past this count a voxel's
/// sums are halved, so they neither overflow nor lose precision (the mean then weights recent
/// points a bit more; at 1 cm a voxel receives a few points per frame).
constexpr std::uint32_t kMaxCount = 1u << 13;

/// floor() for |x| < 2^31 without a libm call (x86-64 before SSE4.1 has no rounding instruction).
inline std::int64_t fastFloor(float x) {
  const auto i = static_cast<std::int64_t>(x);  // truncates towards zero
  return i - (static_cast<float>(i) > x);
}

}  // namespace

struct VoxelMapper::Impl {
  detail::VoxelTable table;
  std::vector<KeyedPoint> points;   ///< per-frame scratch, reused
  std::vector<float> ray_x, ray_y;  ///< (u - cx) / fx and (v - cy) / fy, cached per intrinsics
  Intrinsics ray_intrinsics{0, 0, 0, 0, 0, 0};
  MapStats stats;

  void updateRays(const Intrinsics& K) {
    if (K.fx == ray_intrinsics.fx && K.fy == ray_intrinsics.fy && K.cx == ray_intrinsics.cx &&
        K.cy == ray_intrinsics.cy && K.width == ray_intrinsics.width &&
        K.height == ray_intrinsics.height)
      return;
    ray_x.resize(static_cast<std::size_t>(K.width));
    ray_y.resize(static_cast<std::size_t>(K.height));
    for (int u = 0; u < K.width; ++u) ray_x[u] = static_cast<float>((u - K.cx) / K.fx);
    for (int v = 0; v < K.height; ++v) ray_y[v] = static_cast<float>((v - K.cy) / K.fy);
    ray_intrinsics = K;
  }
};

VoxelMapper::VoxelMapper(Params params) : params_(params), impl_(std::make_unique<Impl>()) {}
VoxelMapper::~VoxelMapper() = default;

void VoxelMapper::doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
  Impl& m = *impl_;
  const DepthImage& depth = frame.depth;
  const int width = depth.width();
  const int height = depth.height();
  const int stride = params_.pixel_stride;

  // Colour at the depth pixel when both images have the same size. 7-Scenes colour and depth
  // are not registered (10-30 px apart), so colours there are approximate; a grabber that knows
  // the extrinsics should register colour to depth before the mapper. Other sizes are scaled.
  const ColorImage& color = frame.color;
  const bool has_color = !color.empty();
  const bool same_size = has_color && color.width() == width && color.height() == height;

  {
    ScopedTimer timer(mutableTimes()["cloud_creation"]);
    m.updateRays(frame.intrinsics);
    m.points.clear();
    m.points.reserve(static_cast<std::size_t>(width / stride + 1) * (height / stride + 1));
    // World point scaled into voxel units: q = (R p + t) / leaf, in float (one frame's numbers).
    const Eigen::Matrix3f R = (T_world_camera.linear() * (1.0 / params_.leaf_size_m)).cast<float>();
    const Eigen::Vector3f t =
        (T_world_camera.translation() * (1.0 / params_.leaf_size_m)).cast<float>();
    const float z_min = static_cast<float>(params_.min_depth_m);
    const float z_max = static_cast<float>(params_.max_depth_m);
    constexpr float kLimit = static_cast<float>(detail::kKeyOffset) - 1.0f;
    std::array<std::uint8_t, 3> rgb{255, 255, 255};
    for (int v = 0; v < height; v += stride) {
      const float* drow = depth.row(v);
      const float ry = m.ray_y[v];
      const std::uint8_t* crow = nullptr;
      if (same_size) {
        crow = color.row(v);
      } else if (has_color) {
        crow = color.row(std::min(color.height() - 1, v * color.height() / height));
      }
      for (int u = 0; u < width; u += stride) {
        const float z = drow[u];
        if (!(z >= z_min && z <= z_max)) continue;  // also rejects NaN
        const Eigen::Vector3f p(m.ray_x[u] * z, ry * z, z);
        const Eigen::Vector3f q = R * p + t;
        if (!(std::abs(q.x()) < kLimit && std::abs(q.y()) < kLimit && std::abs(q.z()) < kLimit))
          continue;
        const std::int64_t ix = fastFloor(q.x()), iy = fastFloor(q.y()), iz = fastFloor(q.z());
        if (crow) {
          const int cu = same_size ? u : std::min(color.width() - 1, u * color.width() / width);
          const std::uint8_t* c = crow + 3 * cu;
          rgb = {c[0], c[1], c[2]};
        }
        m.points.push_back({detail::packKey(ix, iy, iz), q.x() - static_cast<float>(ix),
                            q.y() - static_cast<float>(iy), q.z() - static_cast<float>(iz), rgb});
      }
    }
  }

  {
    ScopedTimer timer(mutableTimes()["voxel_insert"]);
    const bool latest = params_.color_mode == ColorMode::kLatest;
    // Neighbouring pixels of a row often share a voxel: remember the last one and skip the
    // hash lookup (about a third of the lookups on a 640x480 frame at 1 cm).
    std::uint64_t last_key = detail::kEmptyKey;
    detail::Voxel* last = nullptr;
    // Slots are scattered by the hash, so most lookups miss the cache: prefetch a few ahead.
    constexpr std::size_t kAhead = 16;
    const std::size_t n = m.points.size();
    for (std::size_t i = 0; i < n; ++i) {
      if (i + kAhead < n) m.table.prefetch(m.points[i + kAhead].key);
      const KeyedPoint& p = m.points[i];
      if (p.key != last_key) {
        last = &m.table.findOrInsert(p.key);
        last_key = p.key;
      }
      detail::Voxel& vox = *last;
      if (vox.count >= kMaxCount) {
        vox.count /= 2;
        vox.sum_dx *= 0.5f;
        vox.sum_dy *= 0.5f;
        vox.sum_dz *= 0.5f;
        vox.rgb = detail::halveColor(vox.rgb);
      }
      ++vox.count;
      vox.sum_dx += p.fx;
      vox.sum_dy += p.fy;
      vox.sum_dz += p.fz;
      const std::uint64_t rgb = detail::packColor(p.rgb[0], p.rgb[1], p.rgb[2]);
      vox.rgb = latest ? rgb : vox.rgb + rgb;
    }
  }
  ++m.stats.frames_integrated;
  m.stats.points_inserted += m.points.size();
}

void VoxelMapper::doReset() {
  impl_->table.clear();
  impl_->points.clear();
  impl_->points.shrink_to_fit();
  impl_->stats = MapStats{};
}

PointCloudRGB VoxelMapper::doExtractPointCloud() const {
  const auto& table = impl_->table;
  const auto min_count = static_cast<std::uint32_t>(params_.min_points_per_voxel);
  // (key, slot) pairs sorted by key: the output does not depend on the table's layout, so runs
  // are byte-identical. Sorting the compact pairs rather than pointers avoids a cache miss per
  // comparison.
  std::vector<std::pair<std::uint64_t, const detail::Voxel*>> kept;
  kept.reserve(table.size());
  for (const auto& v : table)
    if (v.key != detail::kEmptyKey && v.count >= min_count) kept.emplace_back(v.key, &v);
  std::sort(kept.begin(), kept.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });

  PointCloudRGB cloud;
  cloud.reserve(kept.size());
  const double leaf = params_.leaf_size_m;
  const bool latest = params_.color_mode == ColorMode::kLatest;
  auto channel = [&](const detail::Voxel& v, int c) {
    const std::uint32_t sum = detail::colorChannel(v.rgb, c);
    if (latest) return static_cast<std::uint8_t>(sum);
    return static_cast<std::uint8_t>(std::min<std::uint32_t>(255, (sum + v.count / 2) / v.count));
  };
  for (const auto& [key, v] : kept) {
    std::int64_t ix, iy, iz;
    detail::unpackKey(key, ix, iy, iz);
    const double n = v->count;
    cloud.points.emplace_back(static_cast<float>((ix + v->sum_dx / n) * leaf),
                              static_cast<float>((iy + v->sum_dy / n) * leaf),
                              static_cast<float>((iz + v->sum_dz / n) * leaf));
    cloud.colors.push_back({channel(*v, 0), channel(*v, 1), channel(*v, 2)});
  }
  return cloud;
}

MapStats VoxelMapper::doStats() const {
  MapStats s = impl_->stats;
  s.cells = impl_->table.size();
  s.memory_bytes = impl_->table.memoryBytes() + impl_->points.capacity() * sizeof(KeyedPoint) +
                   (impl_->ray_x.capacity() + impl_->ray_y.capacity()) * sizeof(float);
  return s;
}

}  // namespace mapfuse::mapping
