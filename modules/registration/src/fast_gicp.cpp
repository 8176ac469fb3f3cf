// Refiner `fast_gicp`: Gauss-Newton GICP on organised depth clouds (see fast_gicp.hpp).
#include "mapfuse/registration/fast_gicp.hpp"

#include <chrono>
#include <cmath>
#include <mutex>
#include <vector>

#include <Eigen/Cholesky>

#include "fast_gicp_kernels.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/registration/reprojection.hpp"

namespace mapfuse::registration {
namespace detail {

struct FastGicpFrame final : RefinerFrameData {
  GridCloud grid;
};

/// Released prepared frames, kept with their buffers for the next prepare(). At most kSpare are
/// kept (a keyframe cache keeps its frames itself; those come back only when it drops them).
class FastGicpFramePool {
 public:
  static constexpr std::size_t kSpare = 4;
  FastGicpFramePool() { spare_.reserve(kSpare); }

  /// A spare frame, or a new one when none is left.
  std::unique_ptr<FastGicpFrame> take() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!spare_.empty()) {
        std::unique_ptr<FastGicpFrame> frame = std::move(spare_.back());
        spare_.pop_back();
        return frame;
      }
    }
    return std::make_unique<FastGicpFrame>();
  }
  /// Keeps `frame` for reuse, or frees it when kSpare are kept already.
  void give(std::unique_ptr<FastGicpFrame> frame) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (spare_.size() < kSpare) spare_.push_back(std::move(frame));  // reserved: no allocation
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<FastGicpFrame>> spare_;
};

}  // namespace detail

namespace {

using detail::FastGicpFrame;

/// Deleter of a prepared frame: when the last RefinerFrame holding it lets it go, it returns to
/// the pool, or is freed when the pool (i.e. every copy of the refiner) is gone already.
struct ReturnToPool {
  std::weak_ptr<detail::FastGicpFramePool> pool;
  void operator()(FastGicpFrame* released) const noexcept {
    std::unique_ptr<FastGicpFrame> owned(released);
    if (const auto alive = pool.lock()) {
      try {
        alive->give(std::move(owned));
      } catch (...) {  // the mutex failed: the frame is just freed
      }
    }
  }
};

/// A-posteriori variance factor of a GICP linearisation (cost per degree of freedom): the
/// regularised covariances have no metric scale, so H / this is the information in metres.
double gicpVariance(const detail::GicpLinearization& lin) {
  const double dof = std::max(1.0, 3.0 * static_cast<double>(lin.pairs) - 6.0);
  return std::max(1e-12, lin.cost / dof);
}

detail::LinearizeOptions linearizeOptions(const FastGicpParams& p) {
  detail::LinearizeOptions o;
  o.window = p.association_window;
  o.max_d2 = static_cast<float>(p.max_correspondence_m * p.max_correspondence_m);
  o.inlier_d2 = static_cast<float>(p.inlier_distance_m * p.inlier_distance_m);
  o.threads = p.threads;
  // sigma_z^2 / voxel^2 = (depth_noise / voxel)^2 z^4.
  o.depth_variance = static_cast<float>(std::pow(p.depth_noise / p.cloud.voxel_m, 2));
  return o;
}

/// One Gauss-Newton update from the GICP linearisation `lin` at T (and the features, when given).
Vector6d gaussNewtonStep(const detail::GicpLinearization& lin, const FeatureConstraints* features,
                         const Eigen::Isometry3d& T, int step, double feature_weight) {
  if (!features) return lin.H.ldlt().solve(-lin.b);
  // Joint cost: GICP in metric units (its Hessian over the a-posteriori variance factor, the
  // coarse level's fewer points counted `step` times) plus the weighted features.
  const FeatureLinearization f = linearizeFeatures(*features, T);
  const double scale = step / gicpVariance(lin);
  return (scale * lin.H + feature_weight * f.H)
      .ldlt()
      .solve(-(scale * lin.b + feature_weight * f.b));
}

/// The scores and status of a solution from the linearisation there.
void scoreSolution(const detail::GicpLinearization& fin, std::size_t source_points,
                   RegistrationResult& r) {
  r.matches = fin.pairs;
  r.inliers = fin.inliers;
  r.inlier_rmse_m =
      fin.inliers ? std::sqrt(fin.inlier_sq_m2 / static_cast<double>(fin.inliers)) : 0.0;
  r.fitness = source_points == 0
                  ? 0.0
                  : static_cast<double>(fin.inliers) / static_cast<double>(source_points);
  if (fin.pairs < 6 || fin.inliers < 6) {
    r.status = RegistrationStatus::kTooFewPoints;
    r.message = std::to_string(fin.pairs) + " correspondences at the solution";
  } else if (!r.converged) {
    r.status = RegistrationStatus::kNotConverged;
    r.message = "no convergence in " + std::to_string(r.iterations) + " iterations";
  } else {
    r.status = RegistrationStatus::kOk;
  }
}

}  // namespace

std::string FastGicpParams::validate() const {
  if (covariance_window < 1 || covariance_window > 5) return "covariance_window must be in 1..5";
  if (!(covariance_spacing_voxels >= 0.5 && covariance_spacing_voxels <= 4))
    return "covariance_spacing_voxels must be in [0.5, 4]";
  if (!(plane_epsilon > 0 && plane_epsilon <= 1)) return "plane_epsilon must be in (0, 1]";
  if (!(max_correspondence_m > 0)) return "max_correspondence_m must be > 0";
  if (association_window < 0 || association_window > 5) return "association_window must be in 0..5";
  if (coarse_source_step < 1) return "coarse_source_step must be >= 1";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(translation_tolerance_m > 0) || !(rotation_tolerance_rad > 0))
    return "tolerances must be > 0";
  if (!(inlier_distance_m > 0)) return "inlier_distance_m must be > 0";
  if (threads < 1 || threads > 64) return "threads must be in 1..64";
  if (!(depth_noise >= 0 && depth_noise < 1)) return "depth_noise must be in [0, 1)";
  if (!(feature_weight >= 0)) return "feature_weight must be >= 0";
  return cloud.validate();
}

FastGicpRefiner::FastGicpRefiner(Params params)
    : p_(std::move(params)), pool_(std::make_shared<detail::FastGicpFramePool>()) {}

FastGicpRefiner::~FastGicpRefiner() = default;

std::shared_ptr<const RefinerFrameData> FastGicpRefiner::doPrepare(
    const Frame& frame, RegistrationStatus& status) const {
  std::shared_ptr<FastGicpFrame> data(pool_->take().release(), ReturnToPool{pool_});
  detail::voxelizeDepth(frame.depth, frame.intrinsics, p_.cloud, data->grid);
  detail::computeGridCovariances(
      data->grid, p_.covariance_window,
      static_cast<float>(1.5 * p_.covariance_window * p_.covariance_spacing_voxels),
      static_cast<float>(p_.plane_epsilon), static_cast<float>(p_.covariance_spacing_voxels));
  data->points = data->grid.points.size();
  status = static_cast<int>(data->points) >= p_.cloud.min_points ? RegistrationStatus::kOk
                                                                 : RegistrationStatus::kNoDepth;
  return data;
}

RegistrationResult FastGicpRefiner::doRefine(const RefinerFrameData& target_data,
                                             const RefinerFrameData& source_data,
                                             const Eigen::Isometry3d& guess) const {
  return refineJoint(target_data, source_data, guess, nullptr);
}

RegistrationResult FastGicpRefiner::doRefineWithFeatures(const RefinerFrameData& target_data,
                                                         const RefinerFrameData& source_data,
                                                         const Eigen::Isometry3d& guess,
                                                         const FeatureConstraints& features) const {
  return refineJoint(target_data, source_data, guess,
                     p_.feature_weight > 0 && !features.empty() ? &features : nullptr);
}

RegistrationResult FastGicpRefiner::refineJoint(const RefinerFrameData& target_data,
                                                const RefinerFrameData& source_data,
                                                const Eigen::Isometry3d& guess,
                                                const FeatureConstraints* features) const {
  const auto& target = static_cast<const FastGicpFrame&>(target_data).grid;
  const auto& source = static_cast<const FastGicpFrame&>(source_data).grid;
  RegistrationResult r;
  auto start = std::chrono::steady_clock::now();
  detail::LinearizeOptions o = linearizeOptions(p_);

  Eigen::Isometry3d T = guess;
  detail::GicpLinearization last;  // of the final fine iteration, reused for the information
  bool have_last = false;
  const int first_step = p_.coarse_source_step > 1 ? p_.coarse_source_step : 1;
  for (int step = first_step;; step = 1) {  // coarse level (if any), then the fine one
    o.source_step = step;
    bool converged = false;
    for (int it = 0; it < p_.max_iterations; ++it) {
      const detail::GicpLinearization lin = detail::linearizeGicp(target, source, T, o);
      if (lin.pairs < 6) break;
      const Vector6d delta = gaussNewtonStep(lin, features, T, step, p_.feature_weight);
      if (!delta.allFinite()) break;
      T = detail::applyLeftUpdate(T, delta);
      ++r.iterations;
      if (step == 1) {
        last = lin;
        have_last = true;
      }
      if (delta.head<3>().norm() < p_.translation_tolerance_m &&
          delta.tail<3>().norm() < p_.rotation_tolerance_rad) {
        converged = true;
        break;
      }
    }
    if (step == 1) {
      r.converged = converged;
      break;
    }
  }
  r.T_target_source = T;
  r.time.refine_ms = msSince(start);

  // Information at the solution: the GICP Hessian scaled by the a-posteriori variance factor
  // (cost per degree of freedom), since the regularised covariances have no metric scale. After
  // convergence the last iteration's linearisation is the one at the solution (the update was
  // below tolerance), so it is reused.
  start = std::chrono::steady_clock::now();
  o.source_step = 1;
  const detail::GicpLinearization fin =
      r.converged && have_last ? last : detail::linearizeGicp(target, source, T, o);
  r.information = detail::leftToRightInformation(fin.H, T) / gicpVariance(fin);
  if (features)
    r.information +=
        p_.feature_weight * detail::leftToRightInformation(linearizeFeatures(*features, T).H, T);
  r.time.information_ms = msSince(start);
  scoreSolution(fin, source.points.size(), r);
  return r;
}

}  // namespace mapfuse::registration
