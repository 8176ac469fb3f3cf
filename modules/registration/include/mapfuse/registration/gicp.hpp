#pragma once
// Refiner `gicp`: PCL's pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ> (Segal et al. 2009)
// on voxel-downsampled depth clouds. The reference engine; fast_gicp is the fast one.
#include <memory>
#include <string>

#include "mapfuse/registration/depth_cloud.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse::registration {

struct GicpParams {
  DepthCloudParams cloud;
  int k_correspondences = 20;            ///< neighbours for each point's covariance
  double max_correspondence_m = 0.1;     ///< pairs farther apart are ignored
  int max_iterations = 50;               ///< outer ICP iterations
  double transformation_epsilon = 1e-6;  ///< PCL's convergence test on the update (squared)
  double rotation_epsilon = 2e-3;        ///< PCL's rotation convergence threshold
  double inlier_distance_m = 0.02;       ///< for inliers / RMSE / information at the solution

  template <class V>
  void visit(V& v) {
    cloud.visit(v);
    v.param("k_correspondences", k_correspondences, "", "Neighbours per covariance.");
    v.param("max_correspondence_m", max_correspondence_m, "m", "Ignore pairs farther apart.");
    v.param("max_iterations", max_iterations, "", "Maximum ICP iterations.");
    v.param("transformation_epsilon", transformation_epsilon, "",
            "Converged when the squared update falls below this.");
    v.param("rotation_epsilon", rotation_epsilon, "", "PCL's rotation convergence threshold.");
    v.param("inlier_distance_m", inlier_distance_m, "m",
            "Correspondence distance counted as inlier for fitness, RMSE and information.");
  }
  std::string validate() const;
};

class GicpRefiner final : public Refiner {
 public:
  using Params = GicpParams;
  explicit GicpRefiner(Params params);

 protected:
  std::string doName() const override { return "gicp"; }
  std::shared_ptr<const RefinerFrameData> doPrepare(const Frame& frame,
                                                    RegistrationStatus& status) const override;
  RegistrationResult doRefine(const RefinerFrameData& target, const RefinerFrameData& source,
                              const Eigen::Isometry3d& guess) const override;

 private:
  Params p_;
};

}  // namespace mapfuse::registration
