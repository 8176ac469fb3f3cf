#pragma once
// Grabber `seven_scenes`: a Microsoft 7-Scenes sequence folder.
//   frame-%06d.color.jpg   640x480 8-bit colour
//   frame-%06d.depth.png   640x480 16-bit depth, millimetres; 0 and 65535 are invalid
//   frame-%06d.pose.txt    4x4 camera-to-world of the depth camera (KinectFusion) -> ground truth
//   camera-intrinsics.txt  3x3 K (fx = fy = 585, cx = 320, cy = 240), else the fx.. parameters
// There are no timestamps: frame i is at i / fps. Colour and depth come from the Kinect's two
// cameras and are not registered; the colour image is kept as it is and frame.color_intrinsics is
// set (to the same numbers, the dataset gives no others), so consumers know lookups are
// approximate.
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/io/folder_grabber.hpp"
#include "mapfuse/io/grabber_params.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::io {

struct SevenScenesParams {
  std::string path;  ///< the sequence folder
  FrameRange range;
  PinholeParams camera{585.0, 585.0, 320.0, 240.0, 640, 480};
  double depth_units_per_m = 1000.0;
  double fps = 30.0;
  bool load_color = true;
  /// The colour camera's pinhole (frame.color_intrinsics); 0 = the depth camera's numbers.
  double color_fx = 0.0, color_fy = 0.0, color_cx = 0.0, color_cy = 0.0;

  template <class V>
  void visit(V& v) {
    v.param("path", path, "", "Sequence folder with frame-XXXXXX.{color.jpg,depth.png,pose.txt}.");
    range.visit(v);
    camera.visit(v);
    visitFolderFrames(v, depth_units_per_m, fps, load_color);
    v.param("color_fx", color_fx, "px",
            "Colour camera focal length along u (0: the depth camera's; the dataset gives none).");
    v.param("color_fy", color_fy, "px", "Colour camera focal length along v (0: as depth).");
    v.param("color_cx", color_cx, "px", "Colour camera principal point u (0: as depth).");
    v.param("color_cy", color_cy, "px", "Colour camera principal point v (0: as depth).");
  }
  std::string validate() const;
};

class SevenScenesGrabber final : public FolderGrabber<std::int64_t> {
 public:
  using Params = SevenScenesParams;
  /// Lists the folder; throws IoError when it is missing or holds no frames.
  explicit SevenScenesGrabber(Params params);

  const Intrinsics& intrinsics() const { return intrinsics_; }
  /// True when camera-intrinsics.txt was found and used.
  bool intrinsicsFromFile() const { return intrinsics_from_file_; }

 protected:
  GrabResult doGrab() override;
  std::string doDescribe() const override;

 private:
  Params p_;
  Intrinsics intrinsics_;
  Intrinsics color_intrinsics_;  ///< intrinsics_ with the color_* parameters that are set
  bool intrinsics_from_file_ = false;
};

/// A 7-Scenes pose file (frame-XXXXXX.pose.txt: the depth camera's 4x4 camera-to-world), checked
/// as the grabber checks it; IoError naming the file when it is unreadable or not a rigid 4x4.
Eigen::Isometry3d readSevenScenesPose(const std::string& path);

}  // namespace mapfuse::io
