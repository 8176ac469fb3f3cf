#pragma once
// Grabber `tum`: a TUM RGB-D benchmark folder.
//   rgb.txt, depth.txt      "timestamp path" lines, '#' comments
//   associations.txt        optional "t_rgb rgb/x.png t_depth depth/x.png" (associate.py output);
//                           used instead of timestamp matching when present
//   groundtruth.txt         optional "timestamp tx ty tz qx qy qz qw" (camera-to-world)
//   rgb/, depth/            8-bit colour PNG, 16-bit depth PNG with 5000 units per metre
// Depth is the master: each depth image is paired with the nearest colour image within
// max_time_diff_s (unique pairs, closest first, as associate.py), and the frame carries the depth
// timestamp plus clock_offset_s (ground truth is looked up at the file's own time). Ground truth is
// interpolated between the two samples around that time when they are at most gt_max_gap_s apart,
// else the nearest sample within max_time_diff_s, else none.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mapfuse/core/params.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/io/folder_grabber.hpp"
#include "mapfuse/io/grabber_params.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::io {

enum class TumCamera { kKinectV1, kFreiburg1, kFreiburg2, kFreiburg3, kCustom };

/// Intrinsics of the TUM presets (ROS default calibration published with the benchmark).
Intrinsics tumIntrinsics(TumCamera camera);

struct TumParams {
  std::string path;
  FrameRange range;
  TumCamera camera = TumCamera::kKinectV1;
  PinholeParams custom;  ///< used only with camera: custom
  double max_time_diff_s = 0.02;
  double gt_max_gap_s = 0.1;
  double depth_units_per_m = 5000.0;
  bool load_color = true;
  double clock_offset_s = 0.0;

  template <class V>
  void visit(V& v) {
    v.param("path", path, "", "TUM sequence folder with rgb.txt and depth.txt.");
    range.visit(v);
    v.choice("camera", camera,
             EnumTable<TumCamera>{{"kinect_v1", TumCamera::kKinectV1},
                                  {"freiburg1", TumCamera::kFreiburg1},
                                  {"freiburg2", TumCamera::kFreiburg2},
                                  {"freiburg3", TumCamera::kFreiburg3},
                                  {"custom", TumCamera::kCustom}},
             "Intrinsics preset; 'custom' uses fx, fy, cx, cy, width, height.");
    custom.visit(v);
    v.param("max_time_diff_s", max_time_diff_s, "s",
            "Largest colour/depth (and ground-truth) timestamp difference accepted.");
    v.param("gt_max_gap_s", gt_max_gap_s, "s",
            "Interpolate ground truth between samples at most this far apart.");
    v.param("depth_units_per_m", depth_units_per_m, "1/m", "Raw depth units per metre.");
    v.param("load_color", load_color, "", "Decode the colour images (false: depth only).");
    v.param("clock_offset_s", clock_offset_s, "s",
            "Added to every frame's stamp: puts robots recorded on separate clocks on one clock "
            "(robots exchange data by time).");
  }
  std::string validate() const;
};

/// One associated colour/depth pair (paths relative to the sequence folder).
struct TumAssociation {
  double rgb_time_s = 0, depth_time_s = 0;
  std::string rgb, depth;
};

/// "timestamp path" lines of rgb.txt / depth.txt; '#' comments. IoError file:line when malformed.
std::vector<std::pair<double, std::string>> readTumFileList(const std::string& path);

/// Pairs each depth entry with the nearest unused colour entry within max_dt_s (closest pairs
/// first); result sorted by depth time.
std::vector<TumAssociation> associateByTimestamp(
    const std::vector<std::pair<double, std::string>>& rgb,
    const std::vector<std::pair<double, std::string>>& depth, double max_dt_s);

/// Pose at time t from a time-sorted trajectory: interpolated (slerp) when the samples around t
/// are at most max_gap_s apart, else the nearest sample within max_dt_s, else nullopt.
std::optional<Eigen::Isometry3d> poseAtTime(const Trajectory& trajectory, double t_s,
                                            double max_gap_s, double max_dt_s);

class TumGrabber final : public FolderGrabber<std::size_t> {
 public:
  using Params = TumParams;
  explicit TumGrabber(Params params);

  const Intrinsics& intrinsics() const { return intrinsics_; }
  bool hasGroundTruth() const { return !groundtruth_.empty(); }
  const std::vector<TumAssociation>& associations() const { return all_; }

 protected:
  GrabResult doGrab() override;
  std::string doDescribe() const override;

 private:
  Params p_;
  Intrinsics intrinsics_;
  std::vector<TumAssociation> all_;
  Trajectory groundtruth_;
  bool from_associations_file_ = false;
};

}  // namespace mapfuse::io
