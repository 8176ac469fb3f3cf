#include "mapfuse/mapping/tsdf_mapper.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "mapfuse/core/timing.hpp"
#include "tsdf_volume.hpp"

namespace mapfuse::mapping {

std::string TsdfMapperParams::validate() const {
  if (!(voxel_size_m > 0.0) || !std::isfinite(voxel_size_m))
    return "voxel_size_m must be > 0 (got " + std::to_string(voxel_size_m) + ")";
  if (!(truncation_m >= voxel_size_m) || !std::isfinite(truncation_m))
    return "truncation_m (" + std::to_string(truncation_m) + ") must be at least voxel_size_m (" +
           std::to_string(voxel_size_m) + "); 3-5 voxels is usual";
  if (!(min_depth_m >= 0.0)) return "min_depth_m must be >= 0";
  if (!(max_depth_m > min_depth_m))
    return "max_depth_m (" + std::to_string(max_depth_m) + ") must be > min_depth_m (" +
           std::to_string(min_depth_m) + ")";
  if (!(max_weight >= 1.0)) return "max_weight must be >= 1";
  if (!(min_weight >= 0.0 && min_weight <= max_weight))
    return "min_weight must be in [0, max_weight]";
  if (allocation_stride_px < 1) return "allocation_stride_px must be >= 1";
  if (!(truncation_noise_k >= 0.0) || !std::isfinite(truncation_noise_k))
    return "truncation_noise_k must be >= 0 (0: constant truncation_m)";
  if (!(depth_noise >= 0.0) || !std::isfinite(depth_noise)) return "depth_noise must be >= 0";
  return "";
}

namespace {

inline std::int64_t floorToInt(double x) {
  return static_cast<std::int64_t>(std::floor(x));
}

/// The band of a reading at depth z: tau(z) = max(tau_min, c z^2) with c = k * noise coefficient.
struct Band {
  float tau_min = 0.04f;
  float c = 0.0f;  ///< 0: constant band
  float at(float z) const { return std::max(tau_min, c * z * z); }
};

Band bandOf(const TsdfMapperParams& p) {
  return {static_cast<float>(p.truncation_m),
          static_cast<float>(p.truncation_noise_k * p.depth_noise)};
}

}  // namespace

struct TsdfMapper::Impl {
  detail::TsdfVolume volume;
  std::vector<std::uint32_t> frame_blocks;  ///< blocks touched by the current frame
  std::vector<float> ray_x, ray_y;          ///< (u - cx) / fx and (v - cy) / fy
  Intrinsics ray_intrinsics{0, 0, 0, 0, 0, 0};
  std::uint32_t frame_stamp = 0;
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

  /// Lists (allocating where new) every block that the truncation band around each sampled
  /// depth reading passes through.
  void allocateBlocks(const DepthImage& depth, const Eigen::Isometry3d& T_world_camera,
                      const TsdfMapperParams& p);
  /// Projective TSDF update of every voxel of one block (the hot loop); the options are
  /// template arguments so the default path stays as it was.
  template <bool kDepthBand, bool kDropoff>
  void integrateBlock(detail::TsdfBlock& block, const Frame& frame, const Eigen::Matrix3f& R_cw,
                      const Eigen::Vector3f& t_cw, const TsdfMapperParams& p);
};

void TsdfMapper::Impl::allocateBlocks(const DepthImage& depth,
                                      const Eigen::Isometry3d& T_world_camera,
                                      const TsdfMapperParams& p) {
  auto& vol = volume;
  const double block_m = detail::kBlockSide * p.voxel_size_m;
  const double inv_block = 1.0 / block_m;
  const float z_min = static_cast<float>(p.min_depth_m), z_max = static_cast<float>(p.max_depth_m);
  const Band band = bandOf(p);
  const float half_block = static_cast<float>(0.5 * block_m);
  const Eigen::Matrix3f R = (T_world_camera.linear() * inv_block).cast<float>();
  const Eigen::Vector3f t = (T_world_camera.translation() * inv_block).cast<float>();
  const float limit = static_cast<float>(detail::kMaxBlockCoord - 1);
  std::uint64_t last_key = detail::KeyIndexMap::kEmpty;
  const int stride = p.allocation_stride_px;
  for (int v = stride / 2; v < depth.height(); v += stride) {
    const float* drow = depth.row(v);
    for (int u = stride / 2; u < depth.width(); u += stride) {
      const float z = drow[u];
      if (!(z >= z_min && z <= z_max)) continue;
      // Samples along the ray every half block through [z - tau, z + tau] (depth units: the
      // band is measured along the optical axis, like the projective distance it stores).
      const float trunc = band.at(z);
      const float step = std::min(trunc, half_block);
      const int n_steps = static_cast<int>(std::ceil(2.0f * trunc / step));
      const Eigen::Vector3f ray(ray_x[u], ray_y[v], 1.0f);
      const Eigen::Vector3f dir = R * ray;  // block units per metre of depth
      for (int s = 0; s <= n_steps; ++s) {
        const float zs = std::max(0.0f, z - trunc + s * step);
        const Eigen::Vector3f q = t + zs * dir;
        if (!(std::abs(q.x()) < limit && std::abs(q.y()) < limit && std::abs(q.z()) < limit))
          continue;
        const std::int64_t bx = floorToInt(q.x()), by = floorToInt(q.y()), bz = floorToInt(q.z());
        const std::uint64_t key = detail::packBlockKey(bx, by, bz);
        if (key == last_key) continue;
        last_key = key;
        bool inserted = false;
        const auto next = static_cast<std::uint32_t>(vol.blocks.size());
        const std::uint32_t i = vol.index.findOrInsert(key, next, inserted);
        if (inserted) {
          vol.blocks.emplace_back();
          auto& b = vol.blocks.back();
          b.bx = static_cast<std::int32_t>(bx);
          b.by = static_cast<std::int32_t>(by);
          b.bz = static_cast<std::int32_t>(bz);
        }
        detail::TsdfBlock& block = vol.blocks[i];
        if (block.stamp != frame_stamp) {
          block.stamp = frame_stamp;
          frame_blocks.push_back(i);
        }
      }
    }
  }
}

template <bool kDepthBand, bool kDropoff>
void TsdfMapper::Impl::integrateBlock(detail::TsdfBlock& block, const Frame& frame,
                                      const Eigen::Matrix3f& R_cw, const Eigen::Vector3f& t_cw,
                                      const TsdfMapperParams& p) {
  const DepthImage& depth = frame.depth;
  const int width = depth.width(), height = depth.height();
  const float* dpix = depth.data();
  const ColorImage& color = frame.color;
  const bool has_color = !color.empty();
  const bool same_size = has_color && color.width() == width && color.height() == height;
  const float cu_scale = has_color ? static_cast<float>(color.width()) / width : 0.0f;
  const float cv_scale = has_color ? static_cast<float>(color.height()) / height : 0.0f;

  const auto& K = frame.intrinsics;
  const float fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy);
  const float cx = static_cast<float>(K.cx) + 0.5f, cy = static_cast<float>(K.cy) + 0.5f;
  const float z_min = static_cast<float>(p.min_depth_m), z_max = static_cast<float>(p.max_depth_m);
  const Band band = bandOf(p);
  const float trunc_const = band.tau_min, inv_trunc_const = 1.0f / trunc_const;
  const float max_weight = static_cast<float>(p.max_weight);
  const float vs = static_cast<float>(p.voxel_size_m);
  const float z_near = std::max(1e-4f, z_min - trunc_const);

  // Camera coordinates of voxel (x, y, z) of the block: base + x * ax + y * ay + z * az.
  const Eigen::Vector3f origin(static_cast<float>(block.bx * detail::kBlockSide * p.voxel_size_m),
                               static_cast<float>(block.by * detail::kBlockSide * p.voxel_size_m),
                               static_cast<float>(block.bz * detail::kBlockSide * p.voxel_size_m));
  const Eigen::Vector3f base = R_cw * origin + t_cw;
  const Eigen::Vector3f ax = R_cw.col(0) * vs, ay = R_cw.col(1) * vs, az = R_cw.col(2) * vs;

  detail::TsdfVoxel* vox = block.voxels.data();
  for (int z = 0; z < detail::kBlockSide; ++z) {
    for (int y = 0; y < detail::kBlockSide; ++y) {
      const Eigen::Vector3f row = base + static_cast<float>(y) * ay + static_cast<float>(z) * az;
      for (int x = 0; x < detail::kBlockSide; ++x, ++vox) {
        const Eigen::Vector3f pc = row + static_cast<float>(x) * ax;
        if (!(pc.z() > z_near)) continue;
        const float iz = 1.0f / pc.z();
        const float uf = fx * pc.x() * iz + cx, vf = fy * pc.y() * iz + cy;
        if (!(uf >= 0.0f && vf >= 0.0f && uf < width && vf < height)) continue;
        const int u = static_cast<int>(uf), v = static_cast<int>(vf);
        const float d = dpix[static_cast<std::size_t>(v) * width + u];
        if (!(d >= z_min && d <= z_max)) continue;
        const float sdf = d - pc.z();  // projective distance along the optical axis
        // The band of this reading (stored distances are in units of it, so |tsdf| = 1 is
        // always the band's end, whatever the depth).
        const float trunc = kDepthBand ? band.at(d) : trunc_const;
        if (sdf < -trunc) continue;  // far behind the surface: occluded, unknown
        const float inv_trunc = kDepthBand ? 1.0f / trunc : inv_trunc_const;
        const float tsdf = std::min(1.0f, sdf * inv_trunc);
        float obs_w = 1.0f;
        if (kDropoff && sdf < -vs) {
          // Voxblox: weight 1 down to one voxel behind the surface, then linearly to 0 at -tau.
          obs_w = (trunc + sdf) / std::max(trunc - vs, 1e-6f);
          if (!(obs_w > 0.0f)) continue;
        }
        const float w = vox->weight, nw = w + obs_w, inv_nw = 1.0f / nw;
        vox->tsdf = (vox->tsdf * w + tsdf * obs_w) * inv_nw;
        if (has_color) {
          const int cu =
              same_size ? u : std::min(color.width() - 1, static_cast<int>(u * cu_scale));
          const int cv =
              same_size ? v : std::min(color.height() - 1, static_cast<int>(v * cv_scale));
          const std::uint8_t* c = color.row(cv) + 3 * cu;
          for (int k = 0; k < 3; ++k)
            vox->rgb[k] =
                static_cast<std::uint8_t>((vox->rgb[k] * w + c[k] * obs_w) * inv_nw + 0.5f);
        }
        vox->weight = std::min(nw, max_weight);
      }
    }
  }
}

TsdfMapper::TsdfMapper(Params params) : params_(params), impl_(std::make_unique<Impl>()) {
  impl_->volume.voxel_size_m = params_.voxel_size_m;
  impl_->volume.truncation_m = params_.truncation_m;
}
TsdfMapper::~TsdfMapper() = default;

void TsdfMapper::doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
  Impl& m = *impl_;
  ++m.frame_stamp;
  m.frame_blocks.clear();
  m.updateRays(frame.intrinsics);
  {
    ScopedTimer timer(mutableTimes()["block_allocation"]);
    m.allocateBlocks(frame.depth, T_world_camera, params_);
  }
  {
    ScopedTimer timer(mutableTimes()["tsdf_update"]);
    const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
    const Eigen::Matrix3f R_cw = T_camera_world.linear().cast<float>();
    const Eigen::Vector3f t_cw = T_camera_world.translation().cast<float>();
    const bool depth_band = params_.truncation_noise_k > 0.0;
    const bool dropoff = params_.behind_weight_dropoff;
    auto run = [&](auto fn) {
      for (std::uint32_t i : m.frame_blocks)
        (m.*fn)(m.volume.blocks[i], frame, R_cw, t_cw, params_);
    };
    if (!depth_band && !dropoff)
      run(&Impl::integrateBlock<false, false>);
    else if (depth_band && !dropoff)
      run(&Impl::integrateBlock<true, false>);
    else if (!depth_band)
      run(&Impl::integrateBlock<false, true>);
    else
      run(&Impl::integrateBlock<true, true>);
  }
  ++m.stats.frames_integrated;
  std::size_t valid = 0;
  const float z_min = static_cast<float>(params_.min_depth_m);
  const float z_max = static_cast<float>(params_.max_depth_m);
  const float* d = frame.depth.data();
  for (std::size_t i = 0, n = frame.depth.pixelCount(); i < n; ++i)
    valid += (d[i] >= z_min && d[i] <= z_max);
  m.stats.points_inserted += valid;
}

void TsdfMapper::doReset() {
  impl_->volume.blocks.clear();
  impl_->volume.blocks.shrink_to_fit();
  impl_->volume.index = detail::KeyIndexMap();
  impl_->frame_blocks.clear();
  impl_->stats = MapStats{};
}

std::pair<float, float> TsdfMapper::sample(const Eigen::Vector3d& p_world) const {
  const double vs = params_.voxel_size_m;
  const std::int64_t ix = std::llround(p_world.x() / vs), iy = std::llround(p_world.y() / vs),
                     iz = std::llround(p_world.z() / vs);
  auto split = [](std::int64_t i, std::int64_t& b) {
    b = i >= 0 ? i / detail::kBlockSide : -((-i + detail::kBlockSide - 1) / detail::kBlockSide);
    return static_cast<int>(i - b * detail::kBlockSide);
  };
  std::int64_t bx, by, bz;
  const int x = split(ix, bx), y = split(iy, by), z = split(iz, bz);
  const detail::TsdfBlock* block = impl_->volume.find(bx, by, bz);
  if (!block) return {static_cast<float>(params_.truncation_m), 0.0f};
  const auto& v = block->voxels[detail::voxelIndex(x, y, z)];
  return {v.tsdf * static_cast<float>(params_.truncation_m), v.weight};
}

std::size_t TsdfMapper::blockCount() const {
  return impl_->volume.blocks.size();
}

TriangleMesh TsdfMapper::doExtractMesh() const {
  return detail::extractMesh(impl_->volume, static_cast<float>(params_.min_weight),
                             params_.mesh_truncated_corners);
}

PointCloudRGB TsdfMapper::doExtractPointCloud() const {
  PointCloudRGB cloud = doExtractMesh().vertices;
  cloud.normals.clear();  // the cloud export stays x y z rgb like the other mappers'
  return cloud;
}

void TsdfMapper::doExportNative(const std::string& path, const std::string& /*extension*/) const {
  writeMeshPly(doExtractMesh(), path);
}

MapStats TsdfMapper::doStats() const {
  MapStats s = impl_->stats;
  s.cells = impl_->volume.blocks.size() * detail::kBlockVoxels;
  s.memory_bytes = impl_->volume.blocks.size() * sizeof(detail::TsdfBlock) +
                   impl_->volume.index.memoryBytes() +
                   impl_->frame_blocks.capacity() * sizeof(std::uint32_t);
  return s;
}

}  // namespace mapfuse::mapping
