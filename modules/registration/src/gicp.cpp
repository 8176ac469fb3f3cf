// Refiner `gicp`: PCL's GeneralizedIterativeClosestPoint on the shared voxel clouds.
#include "mapfuse/registration/gicp.hpp"
#include "mapfuse/core/timing.hpp"

#include <chrono>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

#include "grid_cloud.hpp"

namespace mapfuse::registration {
namespace {

struct GicpFrame final : RefinerFrameData {
  detail::GridCloud grid;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
};

/// Exposes the iteration count PCL keeps protected.
class CountingGicp final
    : public pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> {
 public:
  int iterations() const { return nr_iterations_; }
};

}  // namespace

std::string GicpParams::validate() const {
  if (k_correspondences < 5) return "k_correspondences must be >= 5";
  if (!(max_correspondence_m > 0)) return "max_correspondence_m must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(transformation_epsilon > 0)) return "transformation_epsilon must be > 0";
  if (!(rotation_epsilon > 0)) return "rotation_epsilon must be > 0";
  if (!(inlier_distance_m > 0)) return "inlier_distance_m must be > 0";
  return cloud.validate();
}

GicpRefiner::GicpRefiner(Params params) : p_(std::move(params)) {}

std::shared_ptr<const RefinerFrameData> GicpRefiner::doPrepare(const Frame& frame,
                                                               RegistrationStatus& status) const {
  auto data = std::make_shared<GicpFrame>();
  data->grid = detail::makeGridCloud(frame.depth, frame.intrinsics, p_.cloud, status);
  data->cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  data->cloud->reserve(data->grid.points.size());
  for (const auto& q : data->grid.points)
    data->cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  data->points = data->grid.points.size();
  return data;
}

RegistrationResult GicpRefiner::doRefine(const RefinerFrameData& target_data,
                                         const RefinerFrameData& source_data,
                                         const Eigen::Isometry3d& guess) const {
  const auto& target = static_cast<const GicpFrame&>(target_data);
  const auto& source = static_cast<const GicpFrame&>(source_data);
  RegistrationResult r;
  const auto start = std::chrono::steady_clock::now();
  CountingGicp gicp;
  gicp.setCorrespondenceRandomness(p_.k_correspondences);
  gicp.setMaxCorrespondenceDistance(p_.max_correspondence_m);
  gicp.setMaximumIterations(p_.max_iterations);
  gicp.setTransformationEpsilon(p_.transformation_epsilon);
  gicp.setRotationEpsilon(p_.rotation_epsilon);
  gicp.setInputSource(source.cloud);
  gicp.setInputTarget(target.cloud);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  gicp.align(aligned, guess.matrix().cast<float>());
  r.time.refine_ms = msSince(start);
  r.iterations = gicp.iterations();
  r.converged = gicp.hasConverged();
  Eigen::Isometry3d T(gicp.getFinalTransformation().cast<double>());
  r.T_target_source = orthonormalized(T);

  detail::finishPclRefinement(r, target.grid, source.grid, p_.inlier_distance_m, "PCL GICP");
  return r;
}

}  // namespace mapfuse::registration
