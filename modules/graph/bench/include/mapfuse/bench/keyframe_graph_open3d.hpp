#pragma once
// Open3D's RGB-D odometry (Steinbrücker et al. 2011 / Park et al. 2017 hybrid term, as
// open3d::pipelines::odometry::ComputeRGBDOdometry) as the comparison engine of
// `mapfuse bench frontend`. Benchmark only: this library exists only when Open3D is found and is
// never linked into a mapfuse module. Its interface is plain memory, so no Open3D header leaks.
#include <cstdint>
#include <memory>

#include <Eigen/Core>

namespace mapfuse::bench {

struct Open3dOdometryStep {
  bool success = false;  ///< Open3D's own verdict
  /// Maps points of the new frame into the previous one (identity for the first frame).
  Eigen::Matrix4d T_previous_current = Eigen::Matrix4d::Identity();
  double convert_ms = 0.0;   ///< building Open3D's RGBDImage from the buffers
  double odometry_ms = 0.0;  ///< ComputeRGBDOdometry, wall
  /// ComputeRGBDOdometry, process CPU time (every thread of Open3D's team; not inflated by a
  /// loaded machine the way the wall time is)
  double odometry_cpu_ms = 0.0;
};

/// Frame-to-frame odometry: each add() registers the frame against the previous one.
class Open3dRgbdOdometry {
 public:
  /// Pinhole intrinsics of the depth image; depth beyond depth_max_m is ignored. `threads` > 0
  /// limits Open3D's OpenMP team (sets OMP_NUM_THREADS and omp_set_num_threads: Open3D 0.16
  /// ignores the latter alone; this benchmark process only); 0 leaves Open3D's choice.
  Open3dRgbdOdometry(int width, int height, double fx, double fy, double cx, double cy,
                     double depth_max_m, int threads);
  ~Open3dRgbdOdometry();
  Open3dRgbdOdometry(const Open3dRgbdOdometry&) = delete;
  Open3dRgbdOdometry& operator=(const Open3dRgbdOdometry&) = delete;

  /// `rgb`: width*height*3 bytes, row-major; `depth_m`: width*height floats, metres, 0 invalid.
  /// Uses the previous step's motion as the initial guess (Open3D's examples start from identity;
  /// this is kinder to it at 30 Hz).
  Open3dOdometryStep add(const std::uint8_t* rgb, const float* depth_m);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::bench
