#pragma once
// Simulator output -> annotated photo folders (docs/detection.md, "Annotated folders from the
// simulator"): the frames of rendered robot folders written as photos with robot boxes, in the
// formats `train-detector --annotated` and `eval detection --annotated` read (opencv_annotation's
// file, or YOLO labels beside the images). The boxes are the simulator's visible boxes
// (visibility.txt), so a detector trained from the export sees what an annotator would have
// drawn, and nothing the simulator knows beyond that.
//
// Which frames: a frame whose every visible robot is in view with at least min_visible_fraction
// visible is written with one box per robot; a robot-free frame is written (no boxes, a negative
// photo) every negative_frame_stride-th time; a frame showing a robot that is only partly visible
// (cut by the border or an occluder) is left out, as an annotator would leave out a photo where
// "is this a robot?" has no clear answer.
#include <cstddef>
#include <string>
#include <vector>

#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::detection {

enum class AnnotationFormat { kOpencv, kYolo };

/// "opencv" or "yolo"; ConfigError naming the valid ones otherwise.
AnnotationFormat parseAnnotationFormat(const std::string& name);

struct AnnotationExportParams {
  AnnotationFormat format = AnnotationFormat::kYolo;
  double min_visible_fraction = 0.7;  ///< a robot less visible than this makes a frame ambiguous
  int negative_frame_stride = 3;      ///< every n-th robot-free frame is written as a negative
  bool depth = false;  ///< also write <stem>.depth.png (16-bit, millimetres) beside each photo
  int stride = 1;      ///< consider every n-th frame of each robot folder
  std::string validate() const;
};

struct AnnotationExportSummary {
  std::size_t photos = 0;           ///< images written
  std::size_t boxes = 0;            ///< robot boxes written
  std::size_t negatives = 0;        ///< photos without robots among them
  std::size_t skipped_partial = 0;  ///< frames left out: a robot only partly visible
  std::size_t robot_folders = 0;    ///< simulated robot folders read
  std::string annotations;          ///< what to pass to --annotated: the file or the folder
};

/// The camera of a simulated robot folder SIMDIR/robotK: SIMDIR/scene.yaml's `camera:` (fx, fy, cx,
/// cy, width, height; absent keys and an absent file give the simulator's default, Intrinsics{}).
/// IoError naming the file when it cannot be read.
Intrinsics simulatedCamera(const std::string& robot_dir);

/// Writes the annotated folder `out_dir` from simulator output folders (SIMDIR or SIMDIR/robotK):
///   images/<sim>_<robot>_<frame>.png   the colour frames (hard links where the file system
///                                      allows, else copies)
///   images/<stem>.txt + classes.txt    YOLO: "0 cx cy w h" per robot, normalised
///   annotations.txt                    opencv_annotation: "images/<stem>.png n x y w h ..."
///   camera.yaml                        the simulated camera as a ROS camera-info YAML
/// Written to a temporary folder beside out_dir and renamed at the end, so a failure leaves no
/// partial folder. Throws ConfigError when out_dir exists, IoError for unreadable input.
AnnotationExportSummary exportAnnotations(const std::vector<std::string>& sim_dirs,
                                          const std::string& out_dir,
                                          const AnnotationExportParams& p);

}  // namespace mapfuse::detection
