#pragma once
// A calibrated camera: pinhole intrinsics plus lens distortion, read from a ROS CameraInfo (or
// its YAML file, camera_calibration's output) or Open3D's camera_intrinsic.json, and removed from
// the images at the grabber, so every frame inside mapfuse is an undistorted pinhole image with
// the same K (core's Intrinsics has no distortion on purpose).
//   radtan (ROS plumb_bob, OpenCV's default model): k1 k2 p1 p2 [k3]; rational_polynomial adds
//   k4 k5 k6 (OpenCV's 8-coefficient model)
//   equidistant (ROS, OpenCV fisheye, Kalibr): k1 k2 k3 k4 on theta = atan(r)
// Undistortion uses OpenCV's precomputed maps (computed once per camera); colour is interpolated
// bilinearly, depth takes the nearest pixel so that no depth is ever blended across an edge.
#include <memory>
#include <string>
#include <vector>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::io {

enum class DistortionModel { kNone, kRadTan, kEquidistant };

struct CameraModel {
  Intrinsics pinhole;
  DistortionModel model = DistortionModel::kNone;
  std::vector<double> coefficients;  ///< see the header comment; empty or all 0: none

  bool distorted() const;
  std::string describe() const;  ///< "radtan k = (-0.2, 0.05, 0, 0, 0)"
};

/// From a CameraInfo's fields: distortion_model "plumb_bob", "rational_polynomial", "radtan",
/// "equidistant" or "fisheye" ("" with no coefficients: none). Throws IoError naming `where` for
/// an unknown model, a wrong number of coefficients or an unusable K.
CameraModel cameraModelFromRos(const std::string& distortion_model, const std::vector<double>& d,
                               const double k[9], int width, int height, const std::string& where);

/// A ROS camera-info YAML (image_width, image_height, camera_matrix, distortion_model,
/// distortion_coefficients) or Open3D's camera_intrinsic.json (width, height, intrinsic_matrix in
/// column-major order; no distortion), by extension (.yaml/.yml or .json). IoError naming the file.
CameraModel readCameraModel(const std::string& path);

/// Removes a CameraModel's distortion; the output keeps its K and size.
class Undistorter {
 public:
  explicit Undistorter(const CameraModel& model);
  ~Undistorter();
  Undistorter(Undistorter&&) noexcept;
  Undistorter& operator=(Undistorter&&) noexcept;

  /// Bilinear; `image` must be of the model's size (IoError naming `source` otherwise).
  ColorImage color(const ColorImage& image, const std::string& source) const;
  /// Nearest neighbour: every output depth is one measured depth, never a blend.
  DepthImage depth(const DepthImage& image, const std::string& source) const;

 private:
  struct Maps;
  std::unique_ptr<Maps> maps_;
};

/// The forward model, for tests and simulation: the distorted pixel of undistorted pixel (u, v).
void distortPixel(const CameraModel& model, double u, double v, double* u_d, double* v_d);

}  // namespace mapfuse::io
