#pragma once
// Open3D's ScalableTSDFVolume (legacy pipeline, voxel hashing with 16^3 units) as the comparison
// engine of `mapfuse bench tsdf`. Benchmark only: this library exists only when Open3D is found
// and is never linked into a mapfuse module. Its interface is plain memory, so no Open3D header
// leaks.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace mapfuse::bench {

class Open3dTsdf {
 public:
  /// `threads` limits Open3D's OpenMP team (this benchmark process only).
  Open3dTsdf(double voxel_m, double truncation_m, double max_depth_m, int threads);
  ~Open3dTsdf();
  Open3dTsdf(const Open3dTsdf&) = delete;
  Open3dTsdf& operator=(const Open3dTsdf&) = delete;

  /// `rgb`: w*h*3 bytes; `depth_m`: w*h floats (0 invalid); T_world_camera camera-to-world.
  /// Milliseconds of Integrate() alone (image wrapping excluded): wall clock and process CPU.
  struct Timing {
    double wall_ms = 0, cpu_ms = 0;
  };
  Timing integrate(const std::uint8_t* rgb, const float* depth_m, int width, int height, double fx,
                   double fy, double cx, double cy, const Eigen::Matrix4d& T_world_camera);
  /// Marching cubes; returns the milliseconds it took.
  double extractMesh(std::vector<Eigen::Vector3f>& vertices,
                     std::vector<std::array<std::uint32_t, 3>>& triangles);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::bench
