#include "mapfuse/sim/sensor_noise.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

namespace mapfuse::sim {
namespace {

bool isEdge(const DepthImage& d, int u, int v, double jump) {
  const float z = d.at(u, v);
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; ++k) {
    const int x = u + du[k], y = v + dv[k];
    if (x < 0 || y < 0 || x >= d.width() || y >= d.height()) continue;
    const float n = d.at(x, y);
    if (!(n > 0) || std::abs(n - z) > jump * z) return true;
  }
  return false;
}

/// cos^2 of the angle between the viewing ray and the surface normal at (u, v), from central
/// differences of the back-projected neighbours; -1 where a neighbour is missing.
double cosIncidenceSquared(const DepthImage& d, const Intrinsics& K, int u, int v) {
  if (u < 1 || v < 1 || u + 1 >= d.width() || v + 1 >= d.height()) return -1;
  const float zl = d.at(u - 1, v), zr = d.at(u + 1, v), zu = d.at(u, v - 1), zd = d.at(u, v + 1);
  if (!(zl > 0 && zr > 0 && zu > 0 && zd > 0)) return -1;
  const Eigen::Vector3d dx = K.backProject(u + 1, v, zr) - K.backProject(u - 1, v, zl);
  const Eigen::Vector3d dy = K.backProject(u, v + 1, zd) - K.backProject(u, v - 1, zu);
  const Eigen::Vector3d n = dx.cross(dy);
  // The ray direction: (u - cx) / fx, (v - cy) / fy, 1 (scale-free).
  const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
  const double dot = n.dot(ray);
  return dot * dot / (n.squaredNorm() * ray.squaredNorm() + 1e-300);
}

std::vector<float> gaussianKernel(double sigma) {
  const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
  std::vector<float> k(2 * r + 1);
  float sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5f * i * i / float(sigma * sigma));
  for (auto& x : k) x /= sum;
  return k;
}

}  // namespace

void applyDepthRange(DepthImage& depth, double min_m, double max_m) {
  float* p = depth.data();
  for (std::size_t i = 0; i < depth.pixelCount(); ++i)
    if (!(p[i] >= min_m && p[i] <= max_m)) p[i] = 0.0f;
}

void applyDepthNoise(DepthImage& depth, const Intrinsics& K, const NoiseParams& p, NoiseRng& rng) {
  if (!p.enabled) return;
  const DepthImage exact = depth;  // decisions are taken on the exact image
  const double grazing = p.grazing_angle_deg * M_PI / 180.0;
  const double cos2_grazing = std::cos(grazing) * std::cos(grazing);
  for (int v = 0; v < depth.height(); ++v) {
    for (int u = 0; u < depth.width(); ++u) {
      float& z = depth.at(u, v);
      if (!(z > 0)) continue;
      if (rng.uniform() < p.random_dropout ||
          (isEdge(exact, u, v, p.edge_jump_m) && rng.uniform() < p.edge_dropout)) {
        z = 0;
        continue;
      }
      const double c2 = cosIncidenceSquared(exact, K, u, v);
      if (c2 >= 0 && c2 < cos2_grazing) {
        const double angle = std::acos(std::sqrt(c2));
        // Certain loss at 90 degrees, rising linearly from the threshold.
        const double drop = (angle - grazing) / (0.5 * M_PI - grazing + 1e-9);
        if (rng.uniform() < drop) {
          z = 0;
          continue;
        }
      }
      double noisy = z + p.axial_coeff * z * z * rng.normal();
      if (p.disparity_step_px > 0 && noisy > 0) {
        const double disparity = p.baseline_focal_px_m / noisy;
        const double q = std::round(disparity / p.disparity_step_px) * p.disparity_step_px;
        noisy = q > 0 ? p.baseline_focal_px_m / q : 0.0;
      }
      z = noisy > 0 ? static_cast<float>(noisy) : 0.0f;
    }
  }
}

void applyColorNoise(ColorImage& color, const NoiseParams& p, NoiseRng& rng) {
  if (!p.enabled) return;
  const int w = color.width(), h = color.height();
  if (p.blur_sigma_px > 0) {
    // Separable Gaussian, rows then columns, with clamped borders.
    const std::vector<float> k = gaussianKernel(p.blur_sigma_px);
    const int r = static_cast<int>(k.size() / 2);
    const int stride = w * 3;
    std::vector<float> line(static_cast<std::size_t>(w + 2 * r) * 3);
    std::vector<float> tmp(static_cast<std::size_t>(w) * h * 3);
    for (int v = 0; v < h; ++v) {
      const std::uint8_t* src = color.row(v);
      for (int u = -r; u < w + r; ++u)
        for (int c = 0; c < 3; ++c) line[(u + r) * 3 + c] = src[std::clamp(u, 0, w - 1) * 3 + c];
      float* out = tmp.data() + static_cast<std::size_t>(v) * stride;
      for (int i = 0; i < stride; ++i) {
        float s = 0;
        for (int j = 0; j <= 2 * r; ++j) s += k[j] * line[i + j * 3];
        out[i] = s;
      }
    }
    std::vector<const float*> rows(k.size());
    for (int v = 0; v < h; ++v) {
      std::uint8_t* dst = color.row(v);
      for (int j = 0; j <= 2 * r; ++j)
        rows[j] = tmp.data() + static_cast<std::size_t>(std::clamp(v + j - r, 0, h - 1)) * stride;
      for (int i = 0; i < stride; ++i) {
        float s = 0;
        for (int j = 0; j <= 2 * r; ++j) s += k[j] * rows[j][i];
        dst[i] = static_cast<std::uint8_t>(std::clamp(s + 0.5f, 0.0f, 255.0f));
      }
    }
  }
  if (p.color_sigma > 0) {
    std::uint8_t* d = color.data();
    for (std::size_t i = 0; i < color.pixelCount() * 3; ++i) {
      const double x = d[i] + p.color_sigma * rng.normal();
      d[i] = static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L));
    }
  }
}

}  // namespace mapfuse::sim
