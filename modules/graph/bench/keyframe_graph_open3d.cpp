#include "mapfuse/bench/keyframe_graph_open3d.hpp"

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/odometry/Odometry.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

namespace mapfuse::bench {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

}  // namespace

struct Open3dRgbdOdometry::Impl {
  int width = 0, height = 0;
  double depth_max_m = 4.0;
  open3d::camera::PinholeCameraIntrinsic intrinsic;
  std::shared_ptr<open3d::geometry::RGBDImage> previous;
  Eigen::Matrix4d last_motion = Eigen::Matrix4d::Identity();
};

Open3dRgbdOdometry::Open3dRgbdOdometry(int width, int height, double fx, double fy, double cx,
                                       double cy, double depth_max_m, int threads)
    : impl_(std::make_unique<Impl>()) {
  impl_->width = width;
  impl_->height = height;
  impl_->depth_max_m = depth_max_m;
  impl_->intrinsic = open3d::camera::PinholeCameraIntrinsic(width, height, fx, fy, cx, cy);
  // Open3D 0.16 sizes its parallel loops with utility::EstimateMaxThreads(), which follows
  // omp_get_max_threads() only when OMP_NUM_THREADS is set and otherwise takes every core: with
  // omp_set_num_threads() alone it still ran two spinning OpenMP threads per loop on this 2-core
  // shared machine (3 s wall per frame). Setting both limits the team (benchmark process only).
  if (threads > 0) {
    setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
#if defined(_OPENMP)
    omp_set_num_threads(threads);
#endif
  }
}

Open3dRgbdOdometry::~Open3dRgbdOdometry() = default;

Open3dOdometryStep Open3dRgbdOdometry::add(const std::uint8_t* rgb, const float* depth_m) {
  namespace odo = open3d::pipelines::odometry;
  Open3dOdometryStep step;
  auto start = std::chrono::steady_clock::now();
  open3d::geometry::Image color, depth;
  color.Prepare(impl_->width, impl_->height, 3, 1);
  depth.Prepare(impl_->width, impl_->height, 1, 4);
  const std::size_t pixels = static_cast<std::size_t>(impl_->width) * impl_->height;
  std::memcpy(color.data_.data(), rgb, pixels * 3);
  std::memcpy(depth.data_.data(), depth_m, pixels * sizeof(float));
  auto current = open3d::geometry::RGBDImage::CreateFromColorAndDepth(
      color, depth, /*depth_scale=*/1.0, impl_->depth_max_m, /*convert_rgb_to_intensity=*/true);
  step.convert_ms = msSince(start);
  if (!impl_->previous) {
    impl_->previous = current;
    step.success = true;
    return step;
  }
  start = std::chrono::steady_clock::now();
  const double cpu_start = processCpuMs();
  // Open3D's defaults (pyramid iterations {20, 10, 5}, depth difference 0.03 m, no minimum
  // depth) but for the depth cut-off, which is the caller's (the refiner's, for a fair pair).
  odo::OdometryOption option;
  option.depth_max_ = impl_->depth_max_m;
  const auto [success, T, information] =
      odo::ComputeRGBDOdometry(*current, *impl_->previous, impl_->intrinsic, impl_->last_motion,
                               odo::RGBDOdometryJacobianFromHybridTerm(), option);
  (void)information;
  step.odometry_ms = msSince(start);
  step.odometry_cpu_ms = processCpuMs() - cpu_start;
  step.success = success;
  if (success) {
    step.T_previous_current = T;
    impl_->last_motion = T;
  } else {
    impl_->last_motion = Eigen::Matrix4d::Identity();
  }
  impl_->previous = current;
  return step;
}

}  // namespace mapfuse::bench
