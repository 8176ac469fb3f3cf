#include "mapfuse/bench/open3d_tsdf.hpp"

#include <chrono>
#include <cstring>
#include <ctime>

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

namespace mapfuse::bench {

namespace integ = open3d::pipelines::integration;

struct Open3dTsdf::Impl {
  integ::ScalableTSDFVolume volume;
  double max_depth_m;
  Impl(double voxel, double trunc, double max_depth)
      : volume(voxel, trunc, integ::TSDFVolumeColorType::RGB8), max_depth_m(max_depth) {}
};

Open3dTsdf::Open3dTsdf(double voxel_m, double truncation_m, double max_depth_m, int threads)
    : impl_(std::make_unique<Impl>(voxel_m, truncation_m, max_depth_m)) {
#if defined(_OPENMP)
  omp_set_num_threads(threads);  // benchmark process only: Open3D's parallel loops
#else
  (void)threads;
#endif
}
Open3dTsdf::~Open3dTsdf() = default;

namespace {
double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
}  // namespace

Open3dTsdf::Timing Open3dTsdf::integrate(const std::uint8_t* rgb, const float* depth_m, int width,
                                         int height, double fx, double fy, double cx, double cy,
                                         const Eigen::Matrix4d& T_world_camera) {
  open3d::geometry::Image color, depth;
  color.Prepare(width, height, 3, 1);
  depth.Prepare(width, height, 1, 4);
  std::memcpy(color.data_.data(), rgb, static_cast<std::size_t>(width) * height * 3);
  std::memcpy(depth.data_.data(), depth_m, static_cast<std::size_t>(width) * height * 4);
  // Depth already in metres: scale 1; Open3D zeroes readings beyond depth_trunc.
  const auto rgbd = open3d::geometry::RGBDImage::CreateFromColorAndDepth(
      color, depth, 1.0, impl_->max_depth_m, /*convert_rgb_to_intensity=*/false);
  const open3d::camera::PinholeCameraIntrinsic K(width, height, fx, fy, cx, cy);
  const Eigen::Matrix4d extrinsic = T_world_camera.inverse();  // world -> camera
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = processCpuMs();
  impl_->volume.Integrate(*rgbd, K, extrinsic);
  Timing t;
  t.cpu_ms = processCpuMs() - c0;
  t.wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

double Open3dTsdf::extractMesh(std::vector<Eigen::Vector3f>& vertices,
                               std::vector<std::array<std::uint32_t, 3>>& triangles) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto mesh = impl_->volume.ExtractTriangleMesh();
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  vertices.clear();
  triangles.clear();
  for (const auto& v : mesh->vertices_) vertices.push_back(v.cast<float>());
  for (const auto& t : mesh->triangles_)
    triangles.push_back({static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                         static_cast<std::uint32_t>(t[2])});
  return ms;
}

}  // namespace mapfuse::bench
