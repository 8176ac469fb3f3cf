#pragma once
// Crude relative position of a detected robot from the depth inside its box (paper §III.B: "a
// crude transformation ... is also obtained by using the depth information").
//
// The box of a TurtleBot-like robot holds its front surface and, between the posts and plates,
// the background. A plain median of the box would land between the two, so the statistic is the
// median of the depths in the central part of the box that lie within `surface_band_m` of the
// near quantile: the robot's own surface. The centre of the body is that surface pushed back along
// the viewing ray of the box centre by `body_radius_m`.
#include <string>

#include <Eigen/Core>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::detection {

struct DepthPositionParams {
  double central_fraction = 0.5;  ///< width and height share of the box that is sampled
  double near_quantile = 0.2;     ///< quantile of the sampled depths taken as the near surface
  double surface_band_m = 0.25;   ///< depths up to this far behind the near quantile are kept
  double body_radius_m = 0.175;   ///< from the seen surface to the body centre (m)
  double model_sigma_m = 0.04;    ///< std. dev. added for the body model itself (m)
  int min_valid = 20;             ///< fewer valid depths: no position
  std::string validate() const;
};

struct DepthPosition {
  bool ok = false;
  std::string reason;                                         ///< why not, when !ok
  Eigen::Vector3d position_camera = Eigen::Vector3d::Zero();  ///< m
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();   ///< m²
  int valid = 0;                                              ///< depths used
};

/// `depth` and the box share pixel coordinates (registered RGB-D). Never throws for per-frame
/// problems (empty depth, box outside): ok = false with a reason.
DepthPosition positionFromDepth(const DepthImage& depth, const Intrinsics& k, int x, int y,
                                int width, int height, const DepthPositionParams& p);

}  // namespace mapfuse::detection
