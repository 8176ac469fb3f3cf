#pragma once
// Grabber `redwood`: a Redwood / ICL-NUIM style folder (Open3D's RGB-D layout).
//   color/   colour images (.jpg or .png), sorted by name; frame i is the i-th file
//   depth/   16-bit depth PNGs, millimetres (1000 per metre), same count as color/
//   *.log    optional Open3D trajectory: per frame a line "i j n" and a 4x4 camera-to-world matrix
//            -> ground truth of frame i
// Frames have no timestamps: frame i is at i / fps.
#include <map>
#include <string>
#include <vector>

#include "mapfuse/io/folder_grabber.hpp"
#include "mapfuse/io/grabber_params.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::io {

struct RedwoodParams {
  std::string path;
  FrameRange range;
  PinholeParams camera;  ///< default fx = fy = 525, cx = 319.5, cy = 239.5
  /// "" = the one .log file in the folder if there is exactly one; "none" = no ground truth;
  /// else a path (relative to the folder or absolute).
  std::string trajectory;
  double depth_units_per_m = 1000.0;
  double fps = 30.0;
  bool load_color = true;

  template <class V>
  void visit(V& v) {
    v.param("path", path, "", "Folder with color/ and depth/ sub-folders.");
    range.visit(v);
    camera.visit(v);
    v.param("trajectory", trajectory, "",
            "Open3D .log ground truth: '' finds the folder's one .log, 'none' disables.");
    visitFolderFrames(v, depth_units_per_m, fps, load_color);
  }
  std::string validate() const;
};

/// Reads an Open3D .log trajectory into frame index -> camera-to-world. IoError file:line.
std::map<std::int64_t, Eigen::Isometry3d> readOpen3dLog(const std::string& path);

class RedwoodGrabber final : public FolderGrabber<std::size_t> {
 public:
  using Params = RedwoodParams;
  explicit RedwoodGrabber(Params params);

  const std::string& trajectoryPath() const { return trajectory_path_; }

 protected:
  GrabResult doGrab() override;
  std::string doDescribe() const override;

 private:
  Params p_;
  std::vector<std::string> colors_, depths_;  ///< full paths
  std::map<std::int64_t, Eigen::Isometry3d> groundtruth_;
  std::string trajectory_path_;
};

}  // namespace mapfuse::io
