#include "mapfuse/mapping/voxel_mapper.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "mapfuse/core/error.hpp"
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
  if (smooth_radius_px < 0 || smooth_radius_px > 8) return "smooth_radius_px must be in [0, 8]";
  if (!(smooth_max_diff_m >= 0.0) || !std::isfinite(smooth_max_diff_m))
    return "smooth_max_diff_m must be >= 0";
  if (!(smooth_max_diff_per_m2 >= 0.0) || !std::isfinite(smooth_max_diff_per_m2))
    return "smooth_max_diff_per_m2 must be >= 0";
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

/// Edge-preserving average of the depth image: each reading z in [z_min, z_max] (of the rows and
/// columns the mapper uses) becomes the mean of the readings of its (2r+1)² window that lie on
/// the same surface, i.e. within tol0 + tol2·z² of z; other pixels stay as they are. Pixel noise
/// of Kinect-class sensors is largely independent from pixel to pixel, so on a surface a 5x5
/// window cuts it by up to 5x, while readings across a depth edge are left out. Separable, so
/// 2(2r+1) instead of (2r+1)² taps: a row pass sums each pixel's row neighbours within the
/// tolerance of that pixel; the column pass adds the row sums of the window's rows whose row
/// mean lies within the tolerance of the centre.
struct DepthSmoother {
  std::vector<float> out, row_sum, row_mean;
  std::vector<std::uint8_t> row_count;

  void run(const DepthImage& depth, int r, float tol0, float tol2, float z_min, float z_max,
           int stride) {
    const int w = depth.width(), h = depth.height();
    const std::size_t n = static_cast<std::size_t>(w) * h;
    out.assign(depth.data(), depth.data() + n);
    row_sum.resize(n);
    row_mean.resize(n);
    row_count.resize(n);
    for (int v = 0; v < h; ++v) {
      const float* row = depth.row(v);
      const std::size_t base = static_cast<std::size_t>(v) * w;
      for (int u = 0; u < w; ++u) {
        const float z = row[u];
        float sum = 0.0f;
        int cnt = 0;
        if (z > 0.0f) {  // also false for NaN
          const float tol = tol0 + tol2 * z * z;
          const int u0 = std::max(0, u - r), u1 = std::min(w - 1, u + r);
          for (int uu = u0; uu <= u1; ++uu) {
            const float d = row[uu];
            const bool near = std::abs(d - z) <= tol;  // false for NaN and 0 (invalid)
            sum += near ? d : 0.0f;
            cnt += near;
          }
        }
        row_sum[base + u] = sum;
        row_count[base + u] = static_cast<std::uint8_t>(cnt);
        row_mean[base + u] = cnt > 0 ? sum / static_cast<float>(cnt) : -1e9f;
      }
    }
    for (int v = 0; v < h; v += stride) {
      const float* row = depth.row(v);
      const int v0 = std::max(0, v - r), v1 = std::min(h - 1, v + r);
      float* orow = out.data() + static_cast<std::size_t>(v) * w;
      for (int u = 0; u < w; u += stride) {
        const float z = row[u];
        if (!(z >= z_min && z <= z_max)) continue;
        const float tol = tol0 + tol2 * z * z;
        float sum = 0.0f;
        int cnt = 0;
        for (int vv = v0; vv <= v1; ++vv) {
          const std::size_t i = static_cast<std::size_t>(vv) * w + u;
          const bool near = std::abs(row_mean[i] - z) <= tol;
          sum += near ? row_sum[i] : 0.0f;
          cnt += near ? row_count[i] : 0;
        }
        orow[u] = sum / static_cast<float>(cnt);  // cnt >= 1: the centre's own row holds z
      }
    }
  }
  void release() {
    for (auto* v : {&out, &row_sum, &row_mean}) {
      v->clear();
      v->shrink_to_fit();
    }
    row_count.clear();
    row_count.shrink_to_fit();
  }
  std::size_t bytes() const {
    return (out.capacity() + row_sum.capacity() + row_mean.capacity()) * sizeof(float) +
           row_count.capacity();
  }
};

}  // namespace

struct VoxelMapper::Impl {
  detail::VoxelTable table;
  std::vector<KeyedPoint> points;   ///< per-frame scratch, reused
  std::vector<float> ray_x, ray_y;  ///< (u - cx) / fx and (v - cy) / fy, cached per intrinsics
  DepthSmoother smoother;           ///< per-frame smoothed depth, buffers reused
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
  backProject(frame, T_world_camera);
  insertPoints();
}

bool VoxelMapper::doCanDeintegrate() const {
  return params_.color_mode == ColorMode::kMean;
}

void VoxelMapper::doDeintegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
  // The same points as integration made (same frame, same pose, same arithmetic), taken out of
  // their voxels: counts and colour sums exactly, offset sums up to float rounding. A voxel whose
  // sums were halved (more than kMaxCount points) loses a share instead; a voxel left with no
  // point drops out of the extracted map.
  backProject(frame, T_world_camera);
  Impl& m = *impl_;
  ScopedTimer timer(mutableTimes()["voxel_remove"]);
  std::uint64_t last_key = detail::kEmptyKey;
  detail::Voxel* last = nullptr;
  for (const KeyedPoint& p : m.points) {
    if (p.key != last_key) {
      last = m.table.find(p.key);
      last_key = p.key;
    }
    if (!last || last->count == 0) continue;
    detail::Voxel& vox = *last;
    --vox.count;
    if (vox.count == 0) {
      vox.sum_dx = vox.sum_dy = vox.sum_dz = 0.f;
      vox.rgb = 0;
      continue;
    }
    vox.sum_dx -= p.fx;
    vox.sum_dy -= p.fy;
    vox.sum_dz -= p.fz;
    std::uint64_t rgb = 0;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t have = detail::colorChannel(vox.rgb, c);
      rgb |= std::uint64_t{have - std::min<std::uint32_t>(have, p.rgb[c])}
             << (c * detail::kColorBits);
    }
    vox.rgb = rgb;
  }
  if (m.stats.frames_integrated > 0) --m.stats.frames_integrated;
  m.stats.points_inserted -= std::min(m.stats.points_inserted, m.points.size());
}

void VoxelMapper::backProject(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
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
    const bool smooth = params_.smooth_radius_px > 0;
    if (smooth)
      m.smoother.run(depth, params_.smooth_radius_px, static_cast<float>(params_.smooth_max_diff_m),
                     static_cast<float>(params_.smooth_max_diff_per_m2), z_min, z_max, stride);
    std::array<std::uint8_t, 3> rgb{255, 255, 255};
    for (int v = 0; v < height; v += stride) {
      const float* drow =
          smooth ? m.smoother.out.data() + static_cast<std::size_t>(v) * width : depth.row(v);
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
}

void VoxelMapper::insertPoints() {
  Impl& m = *impl_;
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
  impl_->smoother.release();
  impl_->stats = MapStats{};
}

namespace {

/// The point cloud of the voxels in [begin, end) holding at least min_points_per_voxel points
/// (empty slots skipped), sorted by key: the output does not depend on the table's layout, so
/// runs are byte-identical. `occupied`: how many slots hold a voxel (the reservation).
PointCloudRGB extractCloud(const detail::Voxel* begin, const detail::Voxel* end,
                           std::size_t occupied, const VoxelMapperParams& params) {
  const auto min_count = static_cast<std::uint32_t>(params.min_points_per_voxel);
  // (key, slot) pairs sorted by key. Sorting the compact pairs rather than pointers avoids a
  // cache miss per comparison.
  std::vector<std::pair<std::uint64_t, const detail::Voxel*>> kept;
  kept.reserve(occupied);
  for (const detail::Voxel* v = begin; v != end; ++v)
    if (v->key != detail::kEmptyKey && v->count >= min_count) kept.emplace_back(v->key, v);
  std::sort(kept.begin(), kept.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });

  PointCloudRGB cloud;
  cloud.reserve(kept.size());
  const double leaf = params.leaf_size_m;
  const bool latest = params.color_mode == ColorMode::kLatest;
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

/// VoxelMapper::snapshot(): the voxels a point cloud would show, copied; it only extracts.
class FrozenVoxels final : public Mapper {
 public:
  FrozenVoxels(const VoxelMapperParams& params, std::vector<detail::Voxel> voxels, MapStats stats)
      : params_(params), voxels_(std::move(voxels)), stats_(stats) {}

 protected:
  void doIntegrate(const Frame&, const Eigen::Isometry3d&) override {
    throw ConfigError("voxel mapper: a snapshot of a map cannot integrate frames");
  }
  void doReset() override { voxels_.clear(); }
  PointCloudRGB doExtractPointCloud() const override {
    return extractCloud(voxels_.data(), voxels_.data() + voxels_.size(), voxels_.size(), params_);
  }
  MapStats doStats() const override {
    MapStats s = stats_;
    s.memory_bytes = voxels_.capacity() * sizeof(detail::Voxel);
    return s;
  }

 private:
  VoxelMapperParams params_;
  std::vector<detail::Voxel> voxels_;
  MapStats stats_;
};

}  // namespace

PointCloudRGB VoxelMapper::doExtractPointCloud() const {
  return extractCloud(impl_->table.begin(), impl_->table.end(), impl_->table.size(), params_);
}

std::unique_ptr<Mapper> VoxelMapper::doSnapshot() const {
  const auto min_count = static_cast<std::uint32_t>(params_.min_points_per_voxel);
  std::vector<detail::Voxel> kept;
  kept.reserve(impl_->table.size());
  for (const detail::Voxel& v : impl_->table)
    if (v.key != detail::kEmptyKey && v.count >= min_count) kept.push_back(v);
  return std::make_unique<FrozenVoxels>(params_, std::move(kept), doStats());
}

bool VoxelMapper::doCanMerge(const Mapper& other) const {
  const auto* o = dynamic_cast<const VoxelMapper*>(&other);
  if (!o) return false;
  const Params& a = params_;
  const Params& b = o->params_;
  // "latest" colour cannot be merged (which map's colour is later is not known); the other
  // parameters must match so that the merged map is the one integration would have built.
  return a.color_mode == ColorMode::kMean && b.color_mode == ColorMode::kMean &&
         a.leaf_size_m == b.leaf_size_m && a.min_depth_m == b.min_depth_m &&
         a.max_depth_m == b.max_depth_m && a.pixel_stride == b.pixel_stride &&
         a.min_points_per_voxel == b.min_points_per_voxel &&
         a.smooth_radius_px == b.smooth_radius_px && a.smooth_max_diff_m == b.smooth_max_diff_m &&
         a.smooth_max_diff_per_m2 == b.smooth_max_diff_per_m2;
}

void VoxelMapper::doMerge(const Mapper& other) {
  const Impl& o = *static_cast<const VoxelMapper&>(other).impl_;
  detail::VoxelTable& table = impl_->table;
  ScopedTimer timer(mutableTimes()["merge"]);
  // Room for both, and never fewer slots than the source: its slots are visited in hash order,
  // and inserting them in that order into a smaller linear-probing table piles them into long
  // runs (a merge into an empty table took seconds instead of tens of milliseconds).
  table.reserve(std::max(table.size() + o.table.size(), o.table.capacity() * 3 / 4));
  for (const detail::Voxel& src : o.table) {
    if (src.key == detail::kEmptyKey) continue;
    detail::Voxel& dst = table.findOrInsert(src.key);
    detail::Voxel add = src;
    // Keep the count (and the 21-bit colour sums) bounded as integration does.
    const auto halve = [](detail::Voxel& v) {
      v.count /= 2;
      v.sum_dx *= 0.5f;
      v.sum_dy *= 0.5f;
      v.sum_dz *= 0.5f;
      v.rgb = detail::halveColor(v.rgb);
    };
    while (dst.count + add.count > kMaxCount) {
      if (dst.count >= add.count)
        halve(dst);
      else
        halve(add);
    }
    dst.count += add.count;
    dst.sum_dx += add.sum_dx;
    dst.sum_dy += add.sum_dy;
    dst.sum_dz += add.sum_dz;
    dst.rgb += add.rgb;
  }
  impl_->stats.frames_integrated += o.stats.frames_integrated;
  impl_->stats.points_inserted += o.stats.points_inserted;
}

MapStats VoxelMapper::doStats() const {
  MapStats s = impl_->stats;
  s.cells = impl_->table.size();
  s.memory_bytes = impl_->table.memoryBytes() + impl_->points.capacity() * sizeof(KeyedPoint) +
                   impl_->smoother.bytes() +
                   (impl_->ray_x.capacity() + impl_->ray_y.capacity()) * sizeof(float);
  return s;
}

}  // namespace mapfuse::mapping
