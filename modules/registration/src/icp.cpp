// Refiner `icp`: PCL's point-to-plane IterativeClosestPointWithNormals on the shared voxel clouds,
// with normals from the image grid.
#include "mapfuse/registration/icp.hpp"
#include "mapfuse/core/timing.hpp"

#include <chrono>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include "grid_cloud.hpp"

namespace mapfuse::registration {
namespace {

struct IcpFrame final : RefinerFrameData {
  detail::GridCloud grid;
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud;
};

class CountingIcp final
    : public pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> {
 public:
  int iterations() const { return nr_iterations_; }
};

}  // namespace

std::string IcpParams::validate() const {
  if (!(max_correspondence_m > 0)) return "max_correspondence_m must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(transformation_epsilon > 0)) return "transformation_epsilon must be > 0";
  if (!(inlier_distance_m > 0)) return "inlier_distance_m must be > 0";
  return cloud.validate();
}

IcpRefiner::IcpRefiner(Params params) : p_(std::move(params)) {}

std::shared_ptr<const RefinerFrameData> IcpRefiner::doPrepare(const Frame& frame,
                                                              RegistrationStatus& status) const {
  auto data = std::make_shared<IcpFrame>();
  data->grid = detail::makeGridCloud(frame.depth, frame.intrinsics, p_.cloud, status);
  data->cloud = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  data->cloud->reserve(data->grid.points.size());
  for (std::size_t i = 0; i < data->grid.points.size(); ++i) {
    pcl::PointNormal pn;
    pn.getVector3fMap() = data->grid.points[i];
    pn.getNormalVector3fMap() = data->grid.normals[i];
    pn.curvature = 0.f;
    data->cloud->push_back(pn);
  }
  data->points = data->grid.points.size();
  return data;
}

RegistrationResult IcpRefiner::doRefine(const RefinerFrameData& target_data,
                                        const RefinerFrameData& source_data,
                                        const Eigen::Isometry3d& guess) const {
  const auto& target = static_cast<const IcpFrame&>(target_data);
  const auto& source = static_cast<const IcpFrame&>(source_data);
  RegistrationResult r;
  const auto start = std::chrono::steady_clock::now();
  CountingIcp icp;
  icp.setMaxCorrespondenceDistance(p_.max_correspondence_m);
  icp.setMaximumIterations(p_.max_iterations);
  icp.setTransformationEpsilon(p_.transformation_epsilon);
  icp.setInputSource(source.cloud);
  icp.setInputTarget(target.cloud);
  pcl::PointCloud<pcl::PointNormal> aligned;
  icp.align(aligned, guess.matrix().cast<float>());
  r.time.refine_ms = msSince(start);
  r.iterations = icp.iterations();
  r.converged = icp.hasConverged();
  r.T_target_source =
      orthonormalized(Eigen::Isometry3d(icp.getFinalTransformation().cast<double>()));

  detail::finishPclRefinement(r, target.grid, source.grid, p_.inlier_distance_m, "PCL ICP");
  return r;
}

}  // namespace mapfuse::registration
