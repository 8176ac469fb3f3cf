#pragma once
// Parameter blocks shared by the dataset grabbers: which frames to yield and the pinhole camera.
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::io {

/// Frames first..last (inclusive; last = -1 means "to the end"), then every stride-th of those.
/// first/last are the dataset's frame numbers (7-Scenes, Redwood) or positions in the frame list
/// (TUM associations).
struct FrameRange {
  int first = 0;
  int last = -1;
  int stride = 1;

  template <class V>
  void visit(V& v) {
    v.param("first", first, "", "First frame number to yield (inclusive).");
    v.param("last", last, "", "Last frame number to yield (inclusive); -1 for the last frame.");
    v.param("stride", stride, "", "Yield every stride-th frame of first..last.");
  }
  std::string validate() const;

  /// The selected entries of `numbers` (ascending frame numbers), in order.
  std::vector<std::size_t> select(const std::vector<std::int64_t>& numbers) const;
  std::string str() const;  ///< "0..999 stride 1"
};

/// Pinhole intrinsics as parameters; defaults are Kinect v1 (fx = fy = 525, cx = 319.5, cy =
/// 239.5).
struct PinholeParams {
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  int width = 640;
  int height = 480;

  template <class V>
  void visit(V& v) {
    v.param("fx", fx, "px", "Focal length along u.");
    v.param("fy", fy, "px", "Focal length along v.");
    v.param("cx", cx, "px", "Principal point u.");
    v.param("cy", cy, "px", "Principal point v.");
    v.param("width", width, "px", "Image width; images of another size are an error.");
    v.param("height", height, "px", "Image height; images of another size are an error.");
  }
  std::string validate() const { return intrinsics().validate(); }
  Intrinsics intrinsics() const { return {fx, fy, cx, cy, width, height}; }
};

/// The keys of a folder grabber's depth scale, frame rate (the folders have no timestamps) and
/// colour switch, the same in every grabber that has them.
template <class V>
void visitFolderFrames(V& v, double& depth_units_per_m, double& fps, bool& load_color) {
  v.param("depth_units_per_m", depth_units_per_m, "1/m", "Raw depth units per metre.");
  v.param("fps", fps, "Hz", "Frame rate; frame i is stamped i / fps.");
  v.param("load_color", load_color, "", "Decode the colour images (false: depth only).");
}

}  // namespace mapfuse::io
