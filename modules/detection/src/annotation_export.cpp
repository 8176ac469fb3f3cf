#include "mapfuse/detection/annotation_export.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include <yaml-cpp/yaml.h>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/detection/training_data.hpp"

namespace mapfuse::detection {
namespace fs = std::filesystem;

AnnotationFormat parseAnnotationFormat(const std::string& name) {
  if (name == "opencv" || name == "opencv_annotation") return AnnotationFormat::kOpencv;
  if (name == "yolo") return AnnotationFormat::kYolo;
  throw ConfigError("annotation format '" + name + "' is unknown (valid: opencv, yolo)");
}

std::string AnnotationExportParams::validate() const {
  if (!(min_visible_fraction >= 0 && min_visible_fraction <= 1))
    return "min_visible_fraction must be in [0, 1]";
  if (negative_frame_stride < 1) return "negative_frame_stride must be >= 1";
  if (stride < 1) return "stride must be >= 1";
  return "";
}

namespace {

void writeCameraYaml(const fs::path& path, const Intrinsics& k) {
  std::ofstream out(path);
  out << "# The simulated camera (ROS camera-info YAML; no distortion).\n"
      << "image_width: " << k.width << "\nimage_height: " << k.height
      << "\ncamera_name: mapfuse_sim\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << k.fx
      << ", 0, " << k.cx << ", 0, " << k.fy << ", " << k.cy << ", 0, 0, 1]\n"
      << "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
      << "  data: [0, 0, 0, 0, 0]\n";
  if (!out) throw IoError("cannot write '" + path.string() + "'");
}

void linkOrCopy(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_hard_link(from, to, ec);
  if (!ec) return;
  fs::copy_file(from, to, ec);
  if (ec)
    throw IoError("cannot copy '" + from.string() + "' to '" + to.string() + "': " + ec.message());
}

/// The simulator's depth (TUM, 5000 per metre) as millimetres, 7-Scenes' convention.
void writeDepthMillimetres(const std::string& from, const fs::path& to) {
  const cv::Mat d = cv::imread(from, cv::IMREAD_ANYDEPTH);
  if (d.empty() || d.type() != CV_16UC1) throw IoError(from + ": cannot read 16-bit depth");
  cv::Mat mm;
  d.convertTo(mm, CV_16U, 1.0 / 5.0);  // rounds to nearest
  if (!cv::imwrite(to.string(), mm)) throw IoError("cannot write '" + to.string() + "'");
}

/// One YOLO label line, normalised to the photo's size (width x height).
std::string yoloLine(const VisibilityRecord& r, int width, int height) {
  const double w = r.u_max - r.u_min + 1, h = r.v_max - r.v_min + 1;
  char line[128];
  // Class: the robot's appearance (robot_id - 1), so the histogram template keeps one
  // histogram per robot as it does when training from the simulator folders.
  std::snprintf(line, sizeof line, "%d %.8f %.8f %.8f %.8f\n", std::max(0, r.robot_id - 1),
                (r.u_min + w / 2) / width, (r.v_min + h / 2) / height, w / width, h / height);
  return line;
}

std::string temporaryName(const fs::path& out) {
  std::random_device rd;
  return out.string() + ".tmp-" + std::to_string(rd());
}

}  // namespace

Intrinsics simulatedCamera(const std::string& robot_dir) {
  Intrinsics k;
  const fs::path scene = fs::path(robot_dir).parent_path() / "scene.yaml";
  if (!fs::exists(scene)) return k;
  try {
    const YAML::Node cam = YAML::LoadFile(scene.string())["camera"];
    if (cam && cam.IsMap()) {
      if (cam["fx"]) k.fx = cam["fx"].as<double>();
      if (cam["fy"]) k.fy = cam["fy"].as<double>();
      if (cam["cx"]) k.cx = cam["cx"].as<double>();
      if (cam["cy"]) k.cy = cam["cy"].as<double>();
      if (cam["width"]) k.width = cam["width"].as<int>();
      if (cam["height"]) k.height = cam["height"].as<int>();
    }
  } catch (const YAML::Exception& e) {
    throw IoError("cannot read '" + scene.string() + "': " + e.what());
  }
  return k;
}

namespace {

/// The boxes of the robots of frame `f` that may be annotated (visible enough); nullopt when a
/// robot is in view but only partly visible (an ambiguous frame, left out).
std::optional<std::vector<VisibilityRecord>> annotatableBoxes(
    const std::map<long long, std::vector<VisibilityRecord>>& vis, const SimFrameFiles& f,
    double min_visible_fraction) {
  std::vector<VisibilityRecord> boxes;
  bool partial = false;
  const auto it = vis.find(std::llround(f.timestamp_s * 1e6));
  if (it != vis.end())
    for (const auto& r : it->second) {
      if (r.visible_px <= 0 || r.u_min < 0) continue;
      if (r.in_view && r.visible_fraction >= min_visible_fraction)
        boxes.push_back(r);
      else
        partial = true;
    }
  if (partial) return std::nullopt;
  return boxes;
}

/// Writes the photos and labels into the temporary folder `tmp` (renamed by the caller).
class AnnotationWriter {
 public:
  AnnotationWriter(const fs::path& tmp, const AnnotationExportParams& p) : tmp_(tmp), p_(p) {
    fs::create_directories(tmp_ / "images");
    if (p_.format == AnnotationFormat::kOpencv) opencv_.open(tmp_ / "annotations.txt");
  }

  /// Every stride-th frame of one simulated robot folder.
  void addRobot(const std::string& robot) {
    const fs::path dir(robot);
    const Intrinsics k = simulatedCamera(dir.string());
    if (!camera_) camera_ = k;
    std::map<long long, std::vector<VisibilityRecord>> vis;
    for (const auto& r : readVisibility((dir / "visibility.txt").string()))
      vis[std::llround(r.timestamp_s * 1e6)].push_back(r);
    // <sim>_<robot>: unique as long as the simulator folders have different names.
    const std::string prefix =
        fs::absolute(dir).lexically_normal().parent_path().filename().string() + "_" +
        dir.filename().string();
    ++s_.robot_folders;
    int free_count = 0;
    const auto frames = listSimFrames(robot);
    for (std::size_t i = 0; i < frames.size(); i += static_cast<std::size_t>(p_.stride)) {
      const SimFrameFiles& f = frames[i];
      const auto boxes = annotatableBoxes(vis, f, p_.min_visible_fraction);
      if (!boxes) {
        ++s_.skipped_partial;
        continue;
      }
      if (boxes->empty() && free_count++ % p_.negative_frame_stride != 0) continue;
      char stem[64];
      std::snprintf(stem, sizeof stem, "_%06d", f.frame);
      writePhoto(prefix + stem, f, *boxes);
    }
  }

  /// annotations.txt, or YOLO's classes.txt; camera.yaml.
  AnnotationExportSummary finish(const std::vector<std::string>& robots) {
    if (p_.format == AnnotationFormat::kOpencv) {
      opencv_.close();
      if (!opencv_) throw IoError("cannot write '" + (tmp_ / "annotations.txt").string() + "'");
    } else {
      // classes.txt: YOLO's class names, one per line (robot 1, robot 2, ...).
      int classes = 1;
      for (const auto& robot : robots) {
        for (const auto& r : readVisibility((fs::path(robot) / "visibility.txt").string()))
          classes = std::max(classes, r.robot_id);
      }
      std::ofstream names(tmp_ / "images" / "classes.txt");
      for (int c = 1; c <= classes; ++c) names << "robot" << c << "\n";
    }
    writeCameraYaml(tmp_ / "camera.yaml", camera_.value_or(Intrinsics{}));
    return s_;
  }

 private:
  void writePhoto(const std::string& name, const SimFrameFiles& f,
                  const std::vector<VisibilityRecord>& boxes) {
    linkOrCopy(f.rgb, tmp_ / "images" / (name + ".png"));
    if (p_.depth) writeDepthMillimetres(f.depth, tmp_ / "images" / (name + ".depth.png"));
    if (p_.format == AnnotationFormat::kYolo) {
      std::ofstream txt(tmp_ / "images" / (name + ".txt"));
      if (!boxes.empty()) {  // normalised to the photo itself, whatever the scene file says
        const cv::Mat photo = cv::imread(f.rgb, cv::IMREAD_UNCHANGED);
        if (photo.empty()) throw IoError(f.rgb + ": cannot read image");
        for (const auto& r : boxes) txt << yoloLine(r, photo.cols, photo.rows);
      }
      if (!txt)
        throw IoError("cannot write '" + (tmp_ / "images" / (name + ".txt")).string() + "'");
    } else {
      opencv_ << "images/" << name << ".png " << boxes.size();
      for (const auto& r : boxes)
        opencv_ << " " << r.u_min << " " << r.v_min << " " << r.u_max - r.u_min + 1 << " "
                << r.v_max - r.v_min + 1;
      opencv_ << "\n";
    }
    ++s_.photos;
    s_.boxes += boxes.size();
    if (boxes.empty()) ++s_.negatives;
  }

  const fs::path tmp_;
  const AnnotationExportParams& p_;
  std::ofstream opencv_;
  std::optional<Intrinsics> camera_;
  AnnotationExportSummary s_;
};

}  // namespace

AnnotationExportSummary exportAnnotations(const std::vector<std::string>& sim_dirs,
                                          const std::string& out_dir,
                                          const AnnotationExportParams& p) {
  if (auto e = p.validate(); !e.empty()) throw ConfigError("annotation export: " + e);
  if (sim_dirs.empty()) throw ConfigError("annotation export: no simulator folders given");
  const fs::path out(out_dir);
  if (fs::exists(out)) throw ConfigError("'" + out_dir + "' exists: name a new folder");
  std::vector<std::string> robots;
  for (const auto& d : sim_dirs)
    for (const auto& r : findRobotFolders(d)) robots.push_back(r);

  const fs::path tmp = temporaryName(out);
  AnnotationExportSummary s;
  try {
    AnnotationWriter writer(tmp, p);
    for (const auto& robot : robots) writer.addRobot(robot);
    s = writer.finish(robots);
    fs::rename(tmp, out);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  s.annotations = p.format == AnnotationFormat::kYolo ? (out / "images").string()
                                                      : (out / "annotations.txt").string();
  return s;
}

}  // namespace mapfuse::detection
