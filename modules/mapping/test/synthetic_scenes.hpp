#pragma once
// Analytic scenes for the mapper tests: depth images ray-cast from a camera into a set of
// axis-aligned boxes (a floor plate is a flat box), coloured by which face was hit.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"

namespace mapfuse::mapping::scenes {

struct Box {
  Eigen::Vector3d lo, hi;
  std::array<std::uint8_t, 3> rgb{200, 120, 60};
};

/// A camera at `eye` looking at `target`, image rows (camera -y) pointing towards `up`.
inline Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ()) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(up).normalized();  // image right
  const Eigen::Vector3d y = z.cross(x);                // image down
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

/// Distance along the ray to the nearest box (slab test), +inf when it misses.
inline double rayCast(const std::vector<Box>& boxes, const Eigen::Vector3d& o,
                      const Eigen::Vector3d& d, const Box** hit = nullptr) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& b : boxes) {
    double t0 = 0, t1 = 1e9;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        if (o[k] < b.lo[k] || o[k] > b.hi[k]) t0 = 1e10;
        continue;
      }
      double a = (b.lo[k] - o[k]) / d[k], c = (b.hi[k] - o[k]) / d[k];
      if (a > c) std::swap(a, c);
      t0 = std::max(t0, a);
      t1 = std::min(t1, c);
    }
    if (t0 < t1 && t0 > 0 && t0 < best) {
      best = t0;
      if (hit) *hit = &b;
    }
  }
  return best;
}

/// A depth + colour frame of `boxes` seen from T_world_camera (depth along the optical axis).
inline Frame renderFrame(const std::vector<Box>& boxes, const Eigen::Isometry3d& T_world_camera,
                         const Intrinsics& K = Intrinsics{160.0, 160.0, 79.5, 59.5, 160, 120}) {
  Frame f;
  f.intrinsics = K;
  f.depth = DepthImage(K.width, K.height, 0.0f);
  f.color = ColorImage(K.width, K.height, 0);
  const Eigen::Vector3d o = T_world_camera.translation();
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray_c = K.backProject(u, v, 1.0);  // z = 1: t is the depth
      const Box* hit = nullptr;
      const double t = rayCast(boxes, o, T_world_camera.linear() * ray_c, &hit);
      if (!std::isfinite(t)) continue;
      f.depth.at(u, v) = static_cast<float>(t);
      for (int c = 0; c < 3; ++c) f.color.at(u, v, c) = hit->rgb[c];
    }
  return f;
}

/// Distance from p to the surface of a box (positive outside and inside alike).
inline double distanceToBoxSurface(const Box& b, const Eigen::Vector3d& p) {
  const Eigen::Vector3d c = 0.5 * (b.lo + b.hi), h = 0.5 * (b.hi - b.lo);
  const Eigen::Vector3d q = (p - c).cwiseAbs() - h;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return std::abs(outside + inside);
}

}  // namespace mapfuse::mapping::scenes
