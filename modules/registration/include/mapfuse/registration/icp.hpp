#pragma once
// Refiner `icp`: point-to-plane ICP (PCL's IterativeClosestPointWithNormals) on voxel-downsampled
// depth clouds, normals from image-grid neighbourhoods.
#include <memory>
#include <string>

#include "mapfuse/registration/depth_cloud.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse::registration {

struct IcpParams {
  DepthCloudParams cloud;
  double max_correspondence_m = 0.1;     ///< pairs farther apart are ignored
  int max_iterations = 50;               ///< ICP iterations
  double transformation_epsilon = 1e-8;  ///< converged when the squared update is below this
  double inlier_distance_m = 0.02;       ///< for inliers / RMSE / information at the solution

  template <class V>
  void visit(V& v) {
    cloud.visit(v);
    v.param("max_correspondence_m", max_correspondence_m, "m", "Ignore pairs farther apart.");
    v.param("max_iterations", max_iterations, "", "Maximum ICP iterations.");
    v.param("transformation_epsilon", transformation_epsilon, "",
            "Converged when the squared update falls below this.");
    v.param("inlier_distance_m", inlier_distance_m, "m",
            "Correspondence distance counted as inlier for fitness, RMSE and information.");
  }
  std::string validate() const;
};

class IcpRefiner final : public Refiner {
 public:
  using Params = IcpParams;
  explicit IcpRefiner(Params params);

 protected:
  std::string doName() const override { return "icp"; }
  std::shared_ptr<const RefinerFrameData> doPrepare(const Frame& frame,
                                                    RegistrationStatus& status) const override;
  RegistrationResult doRefine(const RefinerFrameData& target, const RefinerFrameData& source,
                              const Eigen::Isometry3d& guess) const override;

 private:
  Params p_;
};

}  // namespace mapfuse::registration
