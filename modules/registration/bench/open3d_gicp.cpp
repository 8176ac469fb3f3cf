#include "mapfuse/bench/open3d_gicp.hpp"

#include <chrono>
#include <memory>

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

namespace mapfuse::bench {

Open3dGicpRun open3dGicp(const std::vector<Eigen::Vector3f>& target,
                         const std::vector<Eigen::Vector3f>& source, const Eigen::Matrix4d& guess,
                         double max_correspondence_m, int max_iterations, int threads) {
  namespace reg = open3d::pipelines::registration;
  open3d::geometry::PointCloud t, s;
  for (const auto& p : target) t.points_.push_back(p.cast<double>());
  for (const auto& p : source) s.points_.push_back(p.cast<double>());
#if defined(_OPENMP)
  omp_set_num_threads(threads);  // benchmark process only: Open3D's parallel loops
#else
  (void)threads;
#endif
  const auto start = std::chrono::steady_clock::now();
  const reg::RegistrationResult r = reg::RegistrationGeneralizedICP(
      s, t, max_correspondence_m, guess, reg::TransformationEstimationForGeneralizedICP(),
      reg::ICPConvergenceCriteria(1e-6, 1e-6, max_iterations));
  Open3dGicpRun out;
  out.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  out.T_target_source = r.transformation_;
  out.fitness = r.fitness_;
  return out;
}

}  // namespace mapfuse::bench
