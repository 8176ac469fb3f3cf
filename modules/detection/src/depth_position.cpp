#include "mapfuse/detection/depth_position.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mapfuse::detection {

std::string DepthPositionParams::validate() const {
  if (!(central_fraction > 0.0 && central_fraction <= 1.0))
    return "depth central_fraction must be in (0, 1]";
  if (!(near_quantile >= 0.0 && near_quantile <= 1.0)) return "near_quantile must be in [0, 1]";
  if (!(surface_band_m > 0.0)) return "surface_band_m must be > 0";
  if (!(body_radius_m >= 0.0)) return "body_radius_m must be >= 0";
  if (!(model_sigma_m >= 0.0)) return "model_sigma_m must be >= 0";
  if (min_valid < 1) return "min_valid must be >= 1";
  return "";
}

DepthPosition positionFromDepth(const DepthImage& depth, const Intrinsics& k, int x, int y,
                                int width, int height, const DepthPositionParams& p) {
  DepthPosition out;
  if (depth.empty()) {
    out.reason = "no depth image";
    return out;
  }
  const double f = p.central_fraction;
  const int x0 = std::max(0, static_cast<int>(std::lround(x + width * (1 - f) / 2)));
  const int y0 = std::max(0, static_cast<int>(std::lround(y + height * (1 - f) / 2)));
  const int x1 = std::min(depth.width(), static_cast<int>(std::lround(x + width * (1 + f) / 2)));
  const int y1 = std::min(depth.height(), static_cast<int>(std::lround(y + height * (1 + f) / 2)));
  std::vector<float> z;
  z.reserve(static_cast<std::size_t>(std::max(0, (x1 - x0) * (y1 - y0))));
  for (int v = y0; v < y1; ++v)
    for (int u = x0; u < x1; ++u) {
      const float d = depth.at(u, v);
      if (d > 0.f && std::isfinite(d)) z.push_back(d);
    }
  if (static_cast<int>(z.size()) < p.min_valid) {
    out.reason = "only " + std::to_string(z.size()) + " valid depths in the box";
    return out;
  }
  std::sort(z.begin(), z.end());
  const double near = z[static_cast<std::size_t>(p.near_quantile * (z.size() - 1))];
  const auto end =
      std::upper_bound(z.begin(), z.end(), static_cast<float>(near + p.surface_band_m));
  const std::size_t n = static_cast<std::size_t>(end - z.begin());
  const double surface = z[n / 2];  // median of the near surface's depths
  std::vector<double> dev(n);
  for (std::size_t i = 0; i < n; ++i) dev[i] = std::abs(z[i] - surface);
  std::nth_element(dev.begin(), dev.begin() + static_cast<std::ptrdiff_t>(n / 2), dev.end());
  const double robust_sigma = 1.4826 * dev[n / 2];

  const double uc = x + 0.5 * (width - 1), vc = y + 0.5 * (height - 1);
  const Eigen::Vector3d ray = k.backProject(uc, vc, 1.0).normalized();
  const Eigen::Vector3d surface_point = k.backProject(uc, vc, surface);
  out.position_camera = surface_point + p.body_radius_m * ray;
  // Along the ray: the spread of the surface depths (as a mean's error), the sensor's axial noise
  // (1.4e-3 z², Khoshelham & Elberink 2012) and the body model. Across: a tenth of the box.
  const double zc = out.position_camera.z();
  const double axial = 1.4e-3 * surface * surface;
  const double s_ray2 = robust_sigma * robust_sigma / static_cast<double>(n) + axial * axial +
                        p.model_sigma_m * p.model_sigma_m;
  const double s_lat = 0.1 * width * zc / k.fx;
  out.covariance = s_ray2 * ray * ray.transpose() +
                   s_lat * s_lat * (Eigen::Matrix3d::Identity() - ray * ray.transpose());
  out.valid = static_cast<int>(n);
  out.ok = true;
  return out;
}

}  // namespace mapfuse::detection
