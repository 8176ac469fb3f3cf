#include "mapfuse/io/depth_registration.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io {

std::string DepthRegistrationParams::validate() const {
  if (T_color_depth.size() != 7)
    return "registration.T_color_depth needs 7 numbers (tx ty tz qx qy qz qw), got " +
           std::to_string(T_color_depth.size());
  for (double x : T_color_depth)
    if (!std::isfinite(x)) return "registration.T_color_depth holds a value that is not finite";
  const double n =
      Eigen::Vector4d(T_color_depth[3], T_color_depth[4], T_color_depth[5], T_color_depth[6])
          .norm();
  if (std::abs(n - 1.0) > 1e-3)
    return "registration.T_color_depth: the quaternion (qx qy qz qw) has norm " +
           std::to_string(n) + ", expected 1";
  return "";
}

Eigen::Isometry3d DepthRegistrationParams::transform() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto& p = T_color_depth;
  T.linear() = Eigen::Quaterniond(p[6], p[3], p[4], p[5]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return T;
}

DepthRegistration::DepthRegistration(const Intrinsics& depth, const Intrinsics& color,
                                     const Eigen::Isometry3d& T_color_depth)
    : depth_(depth), color_(color), R_(T_color_depth.rotation()), t_(T_color_depth.translation()) {
  if (auto e = depth.validate(); !e.empty())
    throw InputError("depth registration: depth camera: " + e);
  if (auto e = color.validate(); !e.empty())
    throw InputError("depth registration: colour camera: " + e);
}

namespace {

constexpr float kEmpty = std::numeric_limits<float>::infinity();

/// Splats depth pixels into the colour camera's grid, nearest surface first.
class DepthSplatter {
 public:
  // The ray of depth pixel (u, v) in the colour frame is R·((u-cx)/fx, (v-cy)/fy, 1): linear in
  // u and v, so rows and columns add up.
  DepthSplatter(const Intrinsics& depth, const Intrinsics& color, const Eigen::Matrix3d& R,
                const Eigen::Vector3d& t)
      : color_(color),
        t_(t),
        du_(R.col(0) / depth.fx),
        dv_(R.col(1) / depth.fy),
        r00_(R.col(2) - depth.cx * du_ - depth.cy * dv_) {}

  /// Depth pixel (u, v) measured at z > 0 into `out`.
  void splat(int u, int v, double z, DepthImage& out, DepthRegistrationStats& s) const {
    const Eigen::Vector3d ray = r00_ + u * du_ + v * dv_;
    const Eigen::Vector3d centre = z * ray + t_;
    if (centre.z() <= 0) {
      ++s.outside;
      return;
    }
    int c0, c1, l0, l1;
    if (!footprint(ray, z, centre, c0, c1, l0, l1, s)) return;
    const float zc = static_cast<float>(centre.z());
    for (int l = l0; l <= l1; ++l) {
      float* dst = out.row(l);
      for (int c = c0; c <= c1; ++c) {
        if (zc < dst[c]) {
          if (dst[c] != kEmpty) ++s.occluded;
          dst[c] = zc;
        } else {
          ++s.occluded;
        }
      }
    }
  }

 private:
  static constexpr int kMaxFootprintPx = 16;  // a splat larger than this is a point by the lens

  void project(const Eigen::Vector3d& p, double* x, double* y) const {
    *x = color_.fx * p.x() / p.z() + color_.cx;
    *y = color_.fy * p.y() / p.z() + color_.cy;
  }

  /// The colour pixels [c0, c1] x [l0, l1] the depth pixel covers; false when none is in the
  /// image (counted as outside when it lies beyond the image).
  bool footprint(const Eigen::Vector3d& ray, double z, const Eigen::Vector3d& centre, int& c0,
                 int& c1, int& l0, int& l1, DepthRegistrationStats& s) const {
    // The pixel's square: its four corners (u ± 0.5, v ± 0.5) at its depth, projected; the
    // bounding box of all four, since the neighbours' squares share those corners (two
    // diagonal corners alone leave slivers between rows when the cameras are rotated).
    double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
    for (const double su : {-0.5, 0.5})
      for (const double sv : {-0.5, 0.5}) {
        double x, y;
        project(z * (ray + su * du_ + sv * dv_) + t_, &x, &y);
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
    // Colour pixels whose centres lie in [x0, x1) x [y0, y1).
    c0 = static_cast<int>(std::ceil(x0)), c1 = static_cast<int>(std::ceil(x1)) - 1;
    l0 = static_cast<int>(std::ceil(y0)), l1 = static_cast<int>(std::ceil(y1)) - 1;
    if (c1 - c0 >= kMaxFootprintPx || l1 - l0 >= kMaxFootprintPx) {
      double xc, yc;
      project(centre, &xc, &yc);
      c0 = c1 = static_cast<int>(std::lround(xc));
      l0 = l1 = static_cast<int>(std::lround(yc));
    }
    c0 = std::max(c0, 0);
    l0 = std::max(l0, 0);
    c1 = std::min(c1, color_.width - 1);
    l1 = std::min(l1, color_.height - 1);
    if (c0 > c1 || l0 > l1) {
      if (x1 < 0 || y1 < 0 || x0 >= color_.width || y0 >= color_.height) ++s.outside;
      return false;
    }
    return true;
  }

  const Intrinsics& color_;
  const Eigen::Vector3d t_, du_, dv_, r00_;
};

}  // namespace

DepthImage DepthRegistration::apply(const DepthImage& in, const std::string& source,
                                    DepthRegistrationStats* stats) const {
  if (in.width() != depth_.width || in.height() != depth_.height)
    throw IoError(source + ": depth image is " + std::to_string(in.width()) + "x" +
                  std::to_string(in.height()) + ", the depth camera's " +
                  std::to_string(depth_.width) + "x" + std::to_string(depth_.height));
  DepthRegistrationStats s;
  DepthImage out(color_.width, color_.height);
  std::fill(out.data(), out.data() + out.pixelCount(), kEmpty);
  const DepthSplatter splatter(depth_, color_, R_, t_);
  for (int v = 0; v < in.height(); ++v) {
    const float* row = in.row(v);
    for (int u = 0; u < in.width(); ++u) {
      const double z = row[u];
      if (!(z > 0) || !std::isfinite(z)) continue;
      ++s.input_valid;
      splatter.splat(u, v, z, out, s);
    }
  }
  for (std::size_t i = 0; i < out.pixelCount(); ++i) {
    float& d = out.data()[i];
    if (d == kEmpty)
      d = 0.0f;
    else
      ++s.output_valid;
  }
  if (stats) *stats = s;
  return out;
}

}  // namespace mapfuse::io
