#pragma once
// Open3D's generalized ICP as a comparison engine of `mapfuse bench gicp` (benchmark only; this
// library exists only when Open3D is found and is never linked into a mapfuse module).
#include <vector>

#include <Eigen/Core>

namespace mapfuse::bench {

struct Open3dGicpRun {
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  double ms = 0.0;       ///< registration_generalized_icp incl. its covariances and kd-tree
  double fitness = 0.0;  ///< Open3D's fitness (inlier fraction)
};

/// Runs open3d::pipelines::registration::RegistrationGeneralizedICP on the given clouds.
/// `threads` limits Open3D's OpenMP team for this benchmark process.
Open3dGicpRun open3dGicp(const std::vector<Eigen::Vector3f>& target,
                         const std::vector<Eigen::Vector3f>& source, const Eigen::Matrix4d& guess,
                         double max_correspondence_m, int max_iterations, int threads);

}  // namespace mapfuse::bench
