#pragma once
// Refiner `fast_gicp`: GICP (Segal et al. 2009, plane-to-plane cost) that uses what an RGB-D frame
// is — an organised image. Covariances come from image-grid neighbourhoods instead of k-nearest
// neighbour searches, correspondences from projective association instead of a kd-tree, and the
// cost is minimised by Gauss-Newton in float kernels, coarse (every n-th source point) to fine,
// stopping early when the update is below tolerance. Multi-threading is optional and
// deterministic for a given thread count (fixed chunks, reduced in order).
#include <memory>
#include <string>

#include "mapfuse/registration/depth_cloud.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse::registration {

namespace detail {
class FastGicpFramePool;
}

struct FastGicpParams {
  DepthCloudParams cloud;
  int covariance_window = 2;  ///< (2w+1)^2 grid samples, about a voxel apart, per covariance
  double covariance_spacing_voxels = 1.0;  ///< distance between those samples, voxels
  double plane_epsilon = 1e-3;             ///< GICP regulariser: covariance eigenvalues (1, 1, eps)
  double max_correspondence_m = 0.1;       ///< pairs farther apart are ignored
  int association_window = 1;              ///< search (2w+1)^2 grid cells around each projection
  int coarse_source_step = 4;              ///< coarse level uses every n-th source point; 1 = none
  int max_iterations = 30;                 ///< Gauss-Newton iterations per level
  double translation_tolerance_m = 1e-4;   ///< converged when the update moves less ...
  double rotation_tolerance_rad = 1e-4;    ///< ... and turns less than this
  double inlier_distance_m = 0.02;         ///< pairs this close count for fitness and RMSE
  int threads = 1;                         ///< threads for the linearisation (deterministic)
  /// Depth noise along the viewing ray, sigma_z = depth_noise * z^2 (m, z in m), added to each
  /// covariance in units of the voxel edge; 0 = plain GICP covariances.
  double depth_noise = 0.0;
  /// Weight of the keypoint correspondences passed with the guess (reprojection.hpp: pixels +
  /// inverse depth with the keypoint stage's noise model) in the Gauss-Newton cost beside GICP
  /// (GICP over its a-posteriori variance factor); 0 = geometry only.
  double feature_weight = 0.0;

  template <class V>
  void visit(V& v) {
    cloud.visit(v);
    v.param("covariance_window", covariance_window, "cells",
            "Half size w of the (2w+1)^2 grid neighbourhood of each covariance.");
    v.param("covariance_spacing_voxels", covariance_spacing_voxels, "voxels",
            "Spacing of the covariance samples at the point's depth.");
    v.param("plane_epsilon", plane_epsilon, "",
            "Smallest covariance eigenvalue (GICP regulariser).");
    v.param("max_correspondence_m", max_correspondence_m, "m", "Ignore pairs farther apart.");
    v.param("association_window", association_window, "cells",
            "Half size of the grid window searched around each projected point.");
    v.param("coarse_source_step", coarse_source_step, "",
            "Coarse level uses every n-th source point (1 = fine level only).");
    v.param("max_iterations", max_iterations, "", "Gauss-Newton iterations per level at most.");
    v.param("translation_tolerance_m", translation_tolerance_m, "m",
            "Converged when an update translates less than this ...");
    v.param("rotation_tolerance_rad", rotation_tolerance_rad, "rad",
            "... and rotates less than this.");
    v.param("inlier_distance_m", inlier_distance_m, "m",
            "Correspondence distance counted as inlier for fitness and RMSE.");
    v.param("threads", threads, "", "Threads for the linearisation (results depend only on this).");
    v.param("depth_noise", depth_noise, "1/m",
            "Depth noise along the ray, sigma_z = depth_noise * z^2, added to the covariances "
            "(in voxel units): far points weigh less (0 = off).");
    v.param("feature_weight", feature_weight, "",
            "Weight of the keypoint correspondences (reprojection + inverse depth) beside GICP "
            "in the joint cost (0 = geometry only).");
  }
  std::string validate() const;
};

/// Working buffers are kept across calls, so that in steady state a registration allocates
/// (almost) nothing: a prepared frame released by every RefinerFrame holding it goes back to a
/// small pool of this refiner (and of its copies; guarded by a mutex, so prepare() and the release
/// may happen on any thread) and the next prepare() refills its vectors in place; the voxel hash
/// table is a per-thread workspace (see grid_cloud.hpp). Results do not depend on the reuse.
class FastGicpRefiner final : public Refiner {
 public:
  using Params = FastGicpParams;
  explicit FastGicpRefiner(Params params);
  ~FastGicpRefiner() override;

 protected:
  std::string doName() const override { return "fast_gicp"; }
  std::shared_ptr<const RefinerFrameData> doPrepare(const Frame& frame,
                                                    RegistrationStatus& status) const override;
  RegistrationResult doRefine(const RefinerFrameData& target, const RefinerFrameData& source,
                              const Eigen::Isometry3d& guess) const override;
  RegistrationResult doRefineWithFeatures(const RefinerFrameData& target,
                                          const RefinerFrameData& source,
                                          const Eigen::Isometry3d& guess,
                                          const FeatureConstraints& features) const override;

 private:
  RegistrationResult refineJoint(const RefinerFrameData& target, const RefinerFrameData& source,
                                 const Eigen::Isometry3d& guess,
                                 const FeatureConstraints* features) const;
  Params p_;
  std::shared_ptr<detail::FastGicpFramePool> pool_;
};

}  // namespace mapfuse::registration
