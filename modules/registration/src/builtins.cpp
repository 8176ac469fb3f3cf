#include "mapfuse/registration/builtins.hpp"

#include "mapfuse/registration/akaze.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/gicp.hpp"
#include "mapfuse/registration/icp.hpp"
#include "mapfuse/registration/orb.hpp"
#include "mapfuse/registration/sift.hpp"

namespace mapfuse::registration {

void registerBuiltins(PluginRegistry& registry) {
  auto& keypoints = registry.of<KeypointRegistration>();
  keypoints.add<OrbRegistration>("orb", "ORB features lifted with depth, matched, 3D RANSAC");
  keypoints.add<SiftRegistration>("sift", "SIFT features lifted with depth, matched, 3D RANSAC");
  keypoints.add<AkazeRegistration>("akaze", "AKAZE features lifted with depth, matched, 3D RANSAC");
  auto& refiners = registry.of<Refiner>();
  refiners.add<FastGicpRefiner>("fast_gicp",
                                "GICP on the organised depth image (grid covariances, "
                                "projective association, Gauss-Newton)");
  refiners.add<GicpRefiner>("gicp", "PCL GeneralizedIterativeClosestPoint on voxel clouds");
  refiners.add<IcpRefiner>("icp", "PCL point-to-plane ICP on voxel clouds");
}

}  // namespace mapfuse::registration
