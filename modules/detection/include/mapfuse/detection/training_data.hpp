#pragma once
// Training and evaluation data for the robot detector, from the simulator's output (visibility.txt,
// docs/simulator.md) and from folders of images without robots.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/detection/cascade_trainer.hpp"

namespace mapfuse::detection {

/// One line of visibility.txt: robot `robot_id` as seen in frame `frame` of this robot.
struct VisibilityRecord {
  double timestamp_s = 0;
  int frame = 0;
  int robot_id = 0;
  bool in_view = false;
  double visible_fraction = 0;
  int visible_px = 0;
  int u_min = -1, v_min = -1, u_max = -1, v_max = -1;  ///< inclusive box, px
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
};

/// Parses visibility.txt. Throws IoError with file:line on a malformed line.
std::vector<VisibilityRecord> readVisibility(const std::string& path);

/// A simulated robot folder (TUM layout): frames in associations.txt order, rgb and depth paths.
struct SimFrameFiles {
  double timestamp_s = 0;
  int frame = 0;  ///< index from the file name order, matched to visibility by timestamp
  std::string rgb, depth;
};
/// Frames of a TUM folder from associations.txt (else rgb.txt); paths made absolute.
std::vector<SimFrameFiles> listSimFrames(const std::string& robot_dir);
/// Robot folders under `dir`: dir itself when it holds visibility.txt, else its sub-folders that
/// do.
std::vector<std::string> findRobotFolders(const std::string& dir);

struct TrainingDataParams {
  int window_width = 18, window_height = 24;  ///< px
  double min_visible_fraction = 0.7;
  int min_box_height_px = 36;
  double box_margin = 0.08;     ///< crop = box grown by this share of its height, window aspect
  int augmentations = 6;        ///< extra jittered copies per positive (flip, shift, scale, light)
  double max_shift = 0.05;      ///< of the crop size
  double max_scale = 0.08;      ///< relative
  double max_brightness = 0.2;  ///< relative gain change
  int negative_frame_stride = 3;  ///< every n-th robot-free frame becomes a negative image
  int max_negative_images = 600;  ///< cap per source folder
  std::uint64_t seed = 1;
};

struct TrainingData {
  CascadeTrainingSet set;           ///< window-sized positives and negative images
  std::vector<GrayImage> crops;     ///< un-augmented positive crops (histogram template)
  std::vector<int> crop_robot_ids;  ///< the robot each crop shows
  std::size_t sim_frames = 0, positive_boxes = 0, negative_images = 0;
};

/// The crop box (x, y, w, h) the trainer and the detector agree on for a robot box: the visible
/// box grown by `margin` of its height, widened or narrowed to the window's aspect ratio.
std::array<int, 4> cropForBox(int u_min, int v_min, int u_max, int v_max, double margin,
                              int window_width, int window_height);

/// Adds positives (robots in view with enough visible) and negatives (frames with no robot box,
/// robot boxes forbidden in frames that have one) of the simulated robot folders.
void addSimulatedSequences(const std::vector<std::string>& sim_dirs, const TrainingDataParams& p,
                           TrainingData& data);
/// Adds every `stride`-th .png/.jpg image under `dir` (recursively, sorted; 7-Scenes colour
/// frames, ...) as a robot-free negative image. `first`/`last` select file indices.
void addNegativeImages(const std::string& dir, int stride, int first, int last, TrainingData& data);

/// A photo with the robot boxes drawn on it (inclusive u_min, v_min, u_max, v_max, px).
struct AnnotatedImage {
  std::string image;
  std::vector<std::array<int, 4>> boxes;
  /// Per box its appearance label: the YOLO class (robots of one look share a class, and the
  /// histogram template keeps one histogram per class); -1 from opencv_annotation files.
  std::vector<int> labels;
};
/// opencv_annotation's file: "image n x y w h [x y w h ...]" per line, image paths relative to
/// the file. IoError naming file:line when malformed.
std::vector<AnnotatedImage> readOpencvAnnotations(const std::string& path);
/// A YOLO-labelled folder: each image with a .txt beside it ("class cx cy w h" per robot,
/// normalised to the image size; an empty .txt: a photo without robots), or the images/ +
/// labels/ layout of Ultralytics data sets (labels/x.txt for images/x.png). Images without a
/// label file are skipped.
std::vector<AnnotatedImage> readYoloFolder(const std::string& dir);
/// A folder: YOLO; a file: opencv_annotation.
std::vector<AnnotatedImage> readAnnotations(const std::string& path);
/// Positives from the boxes (at least min_box_height_px high; cropped and jittered exactly like
/// the simulator's) and the photos as negatives with their robots forbidden.
void addAnnotatedImages(const std::vector<AnnotatedImage>& images, const TrainingDataParams& p,
                        TrainingData& data);

/// Grey version of an RGB image (OpenCV weights).
GrayImage toGrey(const ColorImage& rgb);
/// Reads an image file as grey; throws IoError naming the file.
GrayImage readGrey(const std::string& path);

}  // namespace mapfuse::detection
