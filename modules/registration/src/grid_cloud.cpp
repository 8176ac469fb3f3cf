#include "grid_cloud.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "mapfuse/core/timing.hpp"

namespace mapfuse::registration::detail {
namespace {

/// Open-addressing hash from packed voxel coordinates to a voxel index. Starts small (fits in L2
/// for the usual ~15 k voxels of a 2 cm grid) and doubles when 60 % full. reset() and grow()
/// keep the vectors' storage, so a table reused for the next frame allocates nothing.
class VoxelTable {
 public:
  /// Empties the table at `capacity` slots (a power of two).
  void reset(std::size_t capacity) {
    mask_ = capacity - 1;
    keys_.assign(capacity, kEmpty);
    values_.resize(capacity);
    size_ = 0;
  }
  /// Index of `key`, inserting `next` when absent (returns next then).
  std::int32_t findOrInsert(std::uint64_t key, std::int32_t next) {
    if (size_ * 5 >= keys_.size() * 3) grow();
    std::size_t h = slot(key);
    while (true) {
      if (keys_[h] == key) return values_[h];
      if (keys_[h] == kEmpty) {
        keys_[h] = key;
        values_[h] = next;
        ++size_;
        return next;
      }
      h = (h + 1) & mask_;
    }
  }

 private:
  static constexpr std::uint64_t kEmpty = ~0ull;
  std::size_t slot(std::uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 24) & mask_;
  }
  void grow() {
    old_keys_.assign(keys_.begin(), keys_.end());
    old_values_.assign(values_.begin(), values_.end());
    reset(old_keys_.size() * 2);
    for (std::size_t i = 0; i < old_keys_.size(); ++i)
      if (old_keys_[i] != kEmpty) findOrInsert(old_keys_[i], old_values_[i]);
  }
  std::size_t mask_ = 0, size_ = 0;
  std::vector<std::uint64_t> keys_, old_keys_;
  std::vector<std::int32_t> values_, old_values_;
};

/// The working buffers of voxelizeDepth that do not end up in the cloud. One per thread: they
/// are used only during one call, so every refiner on the thread shares them, without locks.
struct VoxelWorkspace {
  VoxelTable table;
  std::vector<int> counts;  ///< pixels per voxel
};

VoxelWorkspace& threadVoxelWorkspace() {
  thread_local VoxelWorkspace workspace;
  return workspace;
}

/// floor() without the libm call (x86-64 baseline has no SSE4.1 round instruction).
inline int fastFloor(float x) {
  const int i = static_cast<int>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

/// Unit eigenvector of the smallest eigenvalue of a symmetric positive semi-definite A.
/// adj(A) has eigenvalues (λ2λ3, λ1λ3, λ1λ2) on the same eigenvectors, so for a surface patch
/// (λ1 << λ2) its largest column is already the normal; two power steps sharpen it by
/// (λ1/λ2)^2 each. Much cheaper than a full eigen decomposition, which GICP does not need: the
/// regularised covariance is I - (1 - eps) n n^T.
Eigen::Vector3f smallestEigenvector(const Eigen::Matrix3f& A) {
  Eigen::Matrix3f adj;
  adj.col(0) = A.col(1).cross(A.col(2));
  adj.col(1) = A.col(2).cross(A.col(0));
  adj.col(2) = A.col(0).cross(A.col(1));
  Eigen::Index k;
  adj.colwise().squaredNorm().maxCoeff(&k);
  Eigen::Vector3f n = adj.col(k);
  for (int it = 0; it < 2; ++it) n = adj * n.normalized();
  return n.normalized();
}

}  // namespace

GridCloud voxelizeDepth(const DepthImage& depth, const Intrinsics& K, const DepthCloudParams& p) {
  GridCloud c;
  voxelizeDepth(depth, K, p, c);
  return c;
}

void voxelizeDepth(const DepthImage& depth, const Intrinsics& K, const DepthCloudParams& p,
                   GridCloud& c) {
  c.normals.clear();  // computeGridCovariances() fills them
  c.plane_epsilon = GridCloud{}.plane_epsilon;
  c.stride = p.pixel_stride;
  c.grid_w = (depth.width() + c.stride - 1) / c.stride;
  c.grid_h = (depth.height() + c.stride - 1) / c.stride;
  c.grid.assign(static_cast<std::size_t>(c.grid_w) * c.grid_h, -1);
  c.fx = static_cast<float>(K.fx);
  c.fy = static_cast<float>(K.fy);
  c.cx = static_cast<float>(K.cx);
  c.cy = static_cast<float>(K.cy);
  c.voxel_m = static_cast<float>(p.voxel_m);
  const float inv_voxel = 1.0f / c.voxel_m, zmin = static_cast<float>(p.min_depth_m),
              zmax = static_cast<float>(p.max_depth_m);
  const float ifx = 1.0f / c.fx, ify = 1.0f / c.fy;

  VoxelWorkspace& workspace = threadVoxelWorkspace();
  VoxelTable& table = workspace.table;
  table.reset(32768);
  std::uint64_t last_key = ~0ull;  // neighbouring pixels mostly share a voxel
  std::int32_t last_id = -1;
  std::vector<Eigen::Vector3f>& sums = c.points;  // sums first, centroids at the end
  std::vector<int>& counts = workspace.counts;
  sums.clear();
  counts.clear();
  sums.reserve(c.grid.size() / 4);
  counts.reserve(c.grid.size() / 4);
  for (int cv = 0; cv < c.grid_h; ++cv) {
    const int v = cv * c.stride;
    const float* row = depth.row(v);
    const float y_over_z = (static_cast<float>(v) - c.cy) * ify;
    for (int cu = 0; cu < c.grid_w; ++cu) {
      const int u = cu * c.stride;
      const float z = row[u];
      if (!(z >= zmin && z <= zmax)) continue;  // also rejects NaN
      const Eigen::Vector3f q((static_cast<float>(u) - c.cx) * ifx * z, y_over_z * z, z);
      const auto ix = static_cast<std::int64_t>(fastFloor(q.x() * inv_voxel)) + (1 << 20);
      const auto iy = static_cast<std::int64_t>(fastFloor(q.y() * inv_voxel)) + (1 << 20);
      const auto iz = static_cast<std::int64_t>(fastFloor(q.z() * inv_voxel)) + (1 << 20);
      const std::uint64_t key = (static_cast<std::uint64_t>(ix) << 42) |
                                (static_cast<std::uint64_t>(iy) << 21) |
                                static_cast<std::uint64_t>(iz);
      const auto next = static_cast<std::int32_t>(sums.size());
      const std::int32_t id = key == last_key ? last_id : table.findOrInsert(key, next);
      last_key = key;
      last_id = id;
      if (id == next) {
        sums.push_back(q);
        counts.push_back(1);
      } else {
        sums[static_cast<std::size_t>(id)] += q;
        ++counts[static_cast<std::size_t>(id)];
      }
      c.grid[static_cast<std::size_t>(cv) * c.grid_w + cu] = id;
    }
  }
  for (std::size_t i = 0; i < sums.size(); ++i)
    c.points[i] = sums[i] / static_cast<float>(counts[i]);
}

void computeGridCovariances(GridCloud& cloud, int window, float gate_voxels, float plane_epsilon,
                            float spacing_voxels) {
  const std::size_t n = cloud.points.size();
  cloud.plane_epsilon = plane_epsilon;
  cloud.normals.resize(n);
  const float inv_voxel = 1.0f / cloud.voxel_m;
  const float gate2 = gate_voxels * gate_voxels;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& c = cloud.points[i];
    int cu, cv;
    cloud.normals[i].setZero();
    if (!cloud.cellOf(c, cu, cv)) continue;
    // Grid spacing of about one voxel at this depth, so the samples are distinct voxels.
    const int step = std::max(1, static_cast<int>(std::lround(spacing_voxels * cloud.voxel_m *
                                                              cloud.fx / (c.z() * cloud.stride))));
    // Sums in voxel units about the centre keep float precise.
    Eigen::Vector3f s = Eigen::Vector3f::Zero();
    Eigen::Matrix3f ss = Eigen::Matrix3f::Zero();
    int count = 0;
    std::int32_t last = -1;
    for (int b = -window; b <= window; ++b) {
      const int v = cv + b * step;
      if (v < 0 || v >= cloud.grid_h) continue;
      for (int a = -window; a <= window; ++a) {
        const int u = cu + a * step;
        if (u < 0 || u >= cloud.grid_w) continue;
        const std::int32_t j = cloud.cell(u, v);
        if (j < 0 || j == last) continue;
        last = j;
        const Eigen::Vector3f d = (cloud.points[static_cast<std::size_t>(j)] - c) * inv_voxel;
        if (d.squaredNorm() > gate2) continue;
        s += d;
        ss.noalias() += d * d.transpose();
        ++count;
      }
    }
    if (count < 5) continue;
    const Eigen::Vector3f mean = s / static_cast<float>(count);
    const Eigen::Matrix3f cov = ss / static_cast<float>(count) - mean * mean.transpose();
    Eigen::Vector3f normal = smallestEigenvector(cov);
    // Collinear neighbours (a line, λ1 = λ2 = 0) leave adj(A) = 0: no normal, keep the identity.
    if (!normal.allFinite() || normal.squaredNorm() < 0.5f) continue;
    if (normal.dot(c) > 0.f) normal = -normal;
    cloud.normals[i] = normal;
  }
}

Matrix6d pointToPlaneInformation(const GridCloud& target, const GridCloud& source,
                                 const Eigen::Isometry3d& T_target_source, float inlier_m,
                                 int window, std::size_t& inliers, double& rmse_m) {
  const Eigen::Matrix3f R = T_target_source.linear().cast<float>();
  const Eigen::Vector3f t = T_target_source.translation().cast<float>();
  Matrix6d H = Matrix6d::Zero();
  double sq = 0.0, sq_plane = 0.0;
  inliers = 0;
  for (const Eigen::Vector3f& p : source.points) {
    const Eigen::Vector3f pt = R * p + t;
    float d2;
    const std::int32_t j = associateProjective(target, pt, window, inlier_m * inlier_m, d2);
    if (j < 0) continue;
    const Eigen::Vector3f& n = target.normals[static_cast<std::size_t>(j)];
    if (n.squaredNorm() < 0.5f) continue;  // no plane there
    // Residual e = n^T (T p - q); with T·Exp(δ), δ = (ρ, φ): de/dρ = (R^T n)^T,
    // de/dφ = (p × R^T n)^T.
    const Eigen::Vector3d ns = (R.transpose() * n).cast<double>();
    Vector6d J;
    J.head<3>() = ns;
    J.tail<3>() = p.cast<double>().cross(ns);
    H.noalias() += J * J.transpose();
    const double e = n.dot(pt - target.points[static_cast<std::size_t>(j)]);
    sq_plane += e * e;
    sq += d2;
    ++inliers;
  }
  if (inliers == 0) {
    rmse_m = 0.0;
    return Matrix6d::Zero();
  }
  rmse_m = std::sqrt(sq / static_cast<double>(inliers));
  const double var = std::max(1e-6, sq_plane / static_cast<double>(inliers));
  return H / var;
}

void finishPclRefinement(RegistrationResult& r, const GridCloud& target, const GridCloud& source,
                         double inlier_distance_m, const char* engine) {
  const auto start = std::chrono::steady_clock::now();
  r.information =
      pointToPlaneInformation(target, source, r.T_target_source,
                              static_cast<float>(inlier_distance_m), 2, r.inliers, r.inlier_rmse_m);
  r.time.information_ms = msSince(start);
  r.matches = source.points.size();
  r.fitness = r.matches ? static_cast<double>(r.inliers) / static_cast<double>(r.matches) : 0.0;
  if (!r.converged || !r.T_target_source.matrix().allFinite()) {
    r.status = RegistrationStatus::kNotConverged;
    r.message = std::string(engine) + " did not converge in " + std::to_string(r.iterations) +
                " iterations";
  } else if (r.inliers < 6) {
    r.status = RegistrationStatus::kTooFewPoints;
    r.message = "too few inlier correspondences at the solution";
  } else {
    r.status = RegistrationStatus::kOk;
  }
}

}  // namespace mapfuse::registration::detail

namespace mapfuse::registration {

std::string DepthCloudParams::validate() const {
  if (!(voxel_m > 0.001 && voxel_m < 1.0)) return "voxel_m must be in (0.001, 1) m";
  if (pixel_stride < 1 || pixel_stride > 16) return "pixel_stride must be in 1..16";
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    return "need 0 <= min_depth_m < max_depth_m";
  if (min_points < 3) return "min_points must be >= 3";
  return "";
}

std::vector<Eigen::Vector3f> voxelCloud(const DepthImage& depth, const Intrinsics& K,
                                        const DepthCloudParams& params) {
  return detail::voxelizeDepth(depth, K, params).points;
}

namespace detail {

GridCloud makeGridCloud(const DepthImage& depth, const Intrinsics& K, const DepthCloudParams& p,
                        RegistrationStatus& status) {
  GridCloud cloud = voxelizeDepth(depth, K, p);
  computeGridCovariances(cloud, 2, 3.0f, 1e-3f);
  status = static_cast<int>(cloud.points.size()) >= p.min_points ? RegistrationStatus::kOk
                                                                 : RegistrationStatus::kNoDepth;
  return cloud;
}

}  // namespace detail
}  // namespace mapfuse::registration
