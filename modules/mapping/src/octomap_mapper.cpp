#include "mapfuse/mapping/octomap_mapper.hpp"

#include <octomap/ColorOcTree.h>

#include <algorithm>
#include <cmath>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse::mapping {

std::string OctomapMapperParams::validate() const {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return "resolution_m must be > 0 (got " + std::to_string(resolution_m) + ")";
  if (!(min_depth_m >= 0.0)) return "min_depth_m must be >= 0";
  if (!(max_range_m > min_depth_m))
    return "max_range_m (" + std::to_string(max_range_m) + ") must be > min_depth_m (" +
           std::to_string(min_depth_m) + ")";
  if (pixel_stride < 1) return "pixel_stride must be >= 1";
  if (!(prob_hit > 0.5 && prob_hit < 1.0)) return "prob_hit must be in (0.5, 1)";
  if (!(prob_miss > 0.0 && prob_miss < 0.5)) return "prob_miss must be in (0, 0.5)";
  if (!(clamping_min > 0.0 && clamping_min < clamping_max && clamping_max < 1.0))
    return "clamping thresholds must satisfy 0 < clamping_min < clamping_max < 1";
  if (!(occupancy_threshold > clamping_min && occupancy_threshold < clamping_max))
    return "occupancy_threshold must lie between clamping_min and clamping_max";
  return "";
}

struct OctomapMapper::Impl {
  octomap::ColorOcTree tree;
  octomap::Pointcloud scan;
  std::vector<std::array<std::uint8_t, 3>> scan_rgb;
  MapStats stats;
  bool inner_dirty = false;  ///< inner nodes' colours lag behind the leaves

  explicit Impl(const OctomapMapperParams& p) : tree(p.resolution_m) {
    tree.setProbHit(p.prob_hit);
    tree.setProbMiss(p.prob_miss);
    tree.setClampingThresMin(p.clamping_min);
    tree.setClampingThresMax(p.clamping_max);
    tree.setOccupancyThres(p.occupancy_threshold);
  }
};

OctomapMapper::OctomapMapper(Params params)
    : params_(params), impl_(std::make_unique<Impl>(params_)) {}
OctomapMapper::~OctomapMapper() = default;

void OctomapMapper::doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
  Impl& m = *impl_;
  const DepthImage& depth = frame.depth;
  const auto& K = frame.intrinsics;
  const int width = depth.width(), height = depth.height(), stride = params_.pixel_stride;
  const ColorImage& color = frame.color;
  const bool has_color = !color.empty();
  {
    ScopedTimer timer(mutableTimes()["cloud_creation"]);
    m.scan.clear();
    m.scan_rgb.clear();
    const Eigen::Matrix3f R = T_world_camera.linear().cast<float>();
    const Eigen::Vector3f t = T_world_camera.translation().cast<float>();
    const float z_min = static_cast<float>(params_.min_depth_m);
    for (int v = 0; v < height; v += stride) {
      const float* drow = depth.row(v);
      for (int u = 0; u < width; u += stride) {
        const float z = drow[u];
        if (!(z >= z_min) || !std::isfinite(z)) continue;
        const Eigen::Vector3f pc(static_cast<float>((u - K.cx) / K.fx) * z,
                                 static_cast<float>((v - K.cy) / K.fy) * z, z);
        const Eigen::Vector3f pw = R * pc + t;
        m.scan.push_back(pw.x(), pw.y(), pw.z());
        std::array<std::uint8_t, 3> rgb{255, 255, 255};
        if (has_color) {
          const int cu = std::min(color.width() - 1, u * color.width() / width);
          const int cv = std::min(color.height() - 1, v * color.height() / height);
          const std::uint8_t* c = color.row(cv) + 3 * cu;
          rgb = {c[0], c[1], c[2]};
        }
        m.scan_rgb.push_back(rgb);
      }
    }
  }
  const Eigen::Vector3d o = T_world_camera.translation();
  const octomap::point3d origin(static_cast<float>(o.x()), static_cast<float>(o.y()),
                                static_cast<float>(o.z()));
  {
    ScopedTimer timer(mutableTimes()["ray_insert"]);
    m.tree.insertPointCloud(m.scan, origin, params_.max_range_m, /*lazy_eval=*/false,
                            params_.discretize);
  }
  {
    ScopedTimer timer(mutableTimes()["color_update"]);
    // End points within range carry colour into their (now more likely occupied) leaves: a
    // running average (integrateNodeColor would fade colours, its weights sum to 0.99).
    const float max_range = static_cast<float>(params_.max_range_m);
    for (std::size_t i = 0; i < m.scan.size(); ++i) {
      const octomap::point3d& p = m.scan[i];
      if ((p - origin).norm() > max_range) continue;
      const auto& c = m.scan_rgb[i];
      m.tree.averageNodeColor(p.x(), p.y(), p.z(), c[0], c[1], c[2]);
    }
    m.inner_dirty = true;
  }
  ++m.stats.frames_integrated;
  m.stats.points_inserted += m.scan.size();
}

void OctomapMapper::doReset() {
  impl_->tree.clear();
  impl_->stats = MapStats{};
  impl_->inner_dirty = false;
}

Occupancy OctomapMapper::occupancy(const Eigen::Vector3d& p) const {
  const octomap::ColorOcTreeNode* node = impl_->tree.search(p.x(), p.y(), p.z());
  if (!node) return Occupancy::kUnknown;
  return impl_->tree.isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
}

VoxelSet OctomapMapper::doExtractVoxels() const {
  VoxelSet out;
  const auto& tree = impl_->tree;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const octomap::point3d c = it.getCoordinate();
    const auto col = it->getColor();
    out.centres.points.emplace_back(c.x(), c.y(), c.z());
    out.centres.colors.push_back({col.r, col.g, col.b});
    out.sizes_m.push_back(static_cast<float>(it.getSize()));
  }
  return out;
}

PointCloudRGB OctomapMapper::doExtractPointCloud() const {
  return doExtractVoxels().centres;
}

void OctomapMapper::doExportNative(const std::string& path, const std::string& extension) const {
  Impl& m = *impl_;  // inner colours are a cache of the leaves': refresh before writing
  if (m.inner_dirty) {
    m.tree.updateInnerOccupancy();
    m.inner_dirty = false;
  }
  AtomicFile out(path);
  const bool ok =
      extension == ".bt" ? m.tree.writeBinaryConst(out.tempPath()) : m.tree.write(out.tempPath());
  if (!ok) throw IoError("cannot write octree '" + path + "'");
  out.commit();
}

MapStats OctomapMapper::doStats() const {
  MapStats s = impl_->stats;
  std::size_t occupied = 0;
  const auto& tree = impl_->tree;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    occupied += tree.isNodeOccupied(*it);
  s.cells = occupied;
  s.memory_bytes = tree.memoryUsage() + impl_->scan.size() * sizeof(octomap::point3d) +
                   impl_->scan_rgb.capacity() * 3;
  return s;
}

}  // namespace mapfuse::mapping
