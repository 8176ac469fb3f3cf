#pragma once
// Parameters shared by the OpenCV keypoint plugins (orb, sift, akaze): how keypoints are lifted
// to 3D, how descriptors are matched, and RANSAC. Each plugin's Params embeds one of these.
#include <string>
#include <vector>

#include "mapfuse/core/params.hpp"
#include "mapfuse/registration/ransac.hpp"

namespace mapfuse::registration {

enum class MatcherKind {
  kBruteForce,  ///< exhaustive (Hamming for binary, L2 for float descriptors)
  kFlann,       ///< approximate: LSH for binary descriptors, KD-trees for float ones
};

/// How the motion is estimated on the RANSAC inliers.
enum class RefitKind {
  kUmeyama,       ///< 3D-3D least squares (depth error at full weight along the ray)
  kReprojection,  ///< bearings in pixels + inverse depth with the sensor noise (reprojection.hpp)
};

struct KeypointFrontEndParams {
  // --- lifting to 3D ---
  /// 7-Scenes colour and depth are not registered (about 10-30 px apart): a colour pixel (u, v)
  /// is looked up in depth at (u + du, v + dv). When the frame carries colour intrinsics the
  /// pixel is first rescaled from the colour to the depth camera.
  std::vector<double> color_to_depth_offset_px{0.0, 0.0};
  int depth_window_px = 1;         ///< median depth over a (2w+1)^2 window around the pixel
  double depth_edge_max_m = 0.04;  ///< reject keypoints whose depth window spans more than this
  /// ... or more than this many depth-noise sigmas (feature_depth_noise * z^2 at the window's
  /// median depth), whichever is larger: far away the noise alone spans more than 4 cm. 0 = off.
  double depth_edge_noise_sigmas = 0.0;
  double min_depth_m = 0.3;
  double max_depth_m = 5.0;
  int min_features = 12;  ///< fewer lifted keypoints: status too_few_features
  /// Detect keypoints only where the depth image has depth in min..max_depth_m: otherwise
  /// keypoints that can never be lifted (beyond the sensor's range, masked robots) take the
  /// max_features budget, and a frame whose strongest corners are far away keeps none.
  bool detect_with_depth_only = true;
  // --- matching ---
  MatcherKind matcher = MatcherKind::kBruteForce;
  double ratio = 0.8;         ///< Lowe's ratio test (best / second best); 1 disables it
  bool cross_check = false;   ///< keep only mutual best matches (doubles the matching time)
  double prior_gate_m = 0.0;  ///< with a prior: drop matches farther apart than this; 0 = off
  // --- RANSAC ---
  RansacParams ransac;
  // --- refit on the inliers ---
  RefitKind refit = RefitKind::kUmeyama;
  double feature_pixel_sigma_px = 1.0;  ///< keypoint position noise
  double feature_depth_noise = 1.6e-3;  ///< sigma_z = c z^2 (Kinect v1, Khoshelham & Elberink)

  template <class V>
  void visit(V& v) {
    v.param("color_to_depth_offset_px", color_to_depth_offset_px, "px",
            "Offset [du, dv] added to a colour pixel to find it in the depth image.");
    v.param("depth_window_px", depth_window_px, "px",
            "Half size w of the (2w+1)^2 depth window whose median lifts a keypoint.");
    v.param("depth_edge_max_m", depth_edge_max_m, "m",
            "Reject keypoints whose depth window spans more than this (depth edges).");
    v.param("depth_edge_noise_sigmas", depth_edge_noise_sigmas, "",
            "Or more than this many depth-noise sigmas (feature_depth_noise z^2) at the "
            "window's median depth, if larger; 0 = depth_edge_max_m only.");
    v.param("min_depth_m", min_depth_m, "m", "Ignore depth below this.");
    v.param("max_depth_m", max_depth_m, "m", "Ignore depth beyond this.");
    v.param("min_features", min_features, "", "Fewer lifted keypoints is too_few_features.");
    v.param("detect_with_depth_only", detect_with_depth_only, "",
            "Detect keypoints only at colour pixels whose depth is in min..max_depth_m, so "
            "keypoints that cannot be lifted (too far, masked) do not take the feature budget.");
    v.choice("matcher", matcher, {{"bf", MatcherKind::kBruteForce}, {"flann", MatcherKind::kFlann}},
             "Descriptor matcher: bf (exhaustive) or flann (LSH / KD-trees).");
    v.param("ratio", ratio, "", "Lowe's ratio test threshold; 1 disables it.");
    v.param("cross_check", cross_check, "", "Keep only mutual best matches.");
    v.param("prior_gate_m", prior_gate_m, "m",
            "With a prior transform, drop matches whose 3D points disagree by more; 0 = off.");
    ransac.visit(v);
    v.choice("refit", refit,
             {{"umeyama", RefitKind::kUmeyama}, {"reprojection", RefitKind::kReprojection}},
             "Motion on the RANSAC inliers: umeyama (3D-3D least squares) or reprojection "
             "(pixels + inverse depth weighted by the depth noise, both directions, Huber).");
    v.param("feature_pixel_sigma_px", feature_pixel_sigma_px, "px",
            "Keypoint position noise of the reprojection residuals.");
    v.param("feature_depth_noise", feature_depth_noise, "1/m",
            "Depth noise sigma_z = c z^2 of the inverse-depth residuals (sigma of 1/z = c).");
  }
  std::string validate() const;
};

}  // namespace mapfuse::registration
