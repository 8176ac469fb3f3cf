#include "mapfuse/io/seven_scenes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <utility>

#include "dataset_util.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

std::string framePath(const std::string& dir, std::int64_t i, const char* suffix) {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06lld.%s", static_cast<long long>(i), suffix);
  return (fs::path(dir) / name).string();
}

/// Frame number of "frame-000123.depth.png", or -1.
std::int64_t frameNumber(const std::string& name, const std::string& suffix) {
  const std::string prefix = "frame-";
  if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return -1;
  const std::string digits =
      name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
  return std::stoll(digits);
}

}  // namespace

std::string SevenScenesParams::validate() const {
  if (auto e = range.validate(); !e.empty()) return e;
  if (auto e = camera.validate(); !e.empty()) return e;
  if (!(depth_units_per_m > 0)) return "depth_units_per_m must be > 0";
  if (!(fps > 0)) return "fps must be > 0";
  for (const auto& [name, value] : {std::pair<const char*, double>{"color_fx", color_fx},
                                    {"color_fy", color_fy},
                                    {"color_cx", color_cx},
                                    {"color_cy", color_cy}})
    if (!(value >= 0.0) || !std::isfinite(value))
      return std::string(name) + " must be >= 0 (0: the depth camera's), got " +
             std::to_string(value);
  return "";
}

SevenScenesGrabber::SevenScenesGrabber(Params params) : p_(std::move(params)) {
  detail::requireFolder(p_.path, "7-Scenes");
  intrinsics_ = p_.camera.intrinsics();
  const std::string k_path = (fs::path(p_.path) / "camera-intrinsics.txt").string();
  if (fs::exists(k_path)) {
    const auto k = detail::readNumbers(k_path);
    if (k.size() != 9)
      throw IoError(k_path + ": expected a 3x3 matrix (9 numbers), found " +
                    std::to_string(k.size()));
    intrinsics_.fx = k[0];
    intrinsics_.fy = k[4];
    intrinsics_.cx = k[2];
    intrinsics_.cy = k[5];
    if (auto e = intrinsics_.validate(); !e.empty()) throw IoError(k_path + ": " + e);
    intrinsics_from_file_ = true;
  }

  color_intrinsics_ = intrinsics_;
  if (p_.color_fx > 0) color_intrinsics_.fx = p_.color_fx;
  if (p_.color_fy > 0) color_intrinsics_.fy = p_.color_fy;
  if (p_.color_cx > 0) color_intrinsics_.cx = p_.color_cx;
  if (p_.color_cy > 0) color_intrinsics_.cy = p_.color_cy;

  std::vector<std::int64_t> numbers;
  std::set<std::int64_t> colors;
  for (const auto& name : detail::listFiles(p_.path)) {
    if (auto i = frameNumber(name, ".depth.png"); i >= 0) numbers.push_back(i);
    if (auto i = frameNumber(name, ".color.jpg"); i >= 0) colors.insert(i);
  }
  std::sort(numbers.begin(), numbers.end());
  if (numbers.empty())
    throw IoError("7-Scenes folder '" + p_.path + "' holds no frame-XXXXXX.depth.png files");
  // Frames are listed by their depth images: a frame whose colour image is there but whose depth
  // image is missing (deleted, renamed) would otherwise vanish from the sequence silently.
  const std::set<std::int64_t> depths(numbers.begin(), numbers.end());
  std::vector<std::int64_t> all(depths.begin(), depths.end());
  for (auto i : colors)
    if (!depths.count(i)) all.push_back(i);
  std::sort(all.begin(), all.end());
  for (std::size_t k : p_.range.select(all))
    if (!depths.count(all[k]))
      throw IoError("7-Scenes frame " + std::to_string(all[k]) + ": depth image '" +
                    framePath(p_.path, all[k], "depth.png") +
                    "' does not exist (its colour image does)");
  for (std::size_t i : p_.range.select(numbers)) selected_.push_back(numbers[i]);
  if (selected_.empty())
    throw ConfigError("7-Scenes folder '" + p_.path + "' has frames " +
                      std::to_string(numbers.front()) + ".." + std::to_string(numbers.back()) +
                      "; the range " + p_.range.str() + " selects none");
  if (p_.load_color)
    for (auto i : selected_)
      if (!colors.count(i))
        throw IoError("7-Scenes frame " + std::to_string(i) + ": colour image '" +
                      framePath(p_.path, i, "color.jpg") + "' does not exist");
}

GrabResult SevenScenesGrabber::doGrab() {
  GrabResult r;
  const std::optional<std::int64_t> next = nextSelected();
  if (!next) return r;  // kEnd
  const std::int64_t i = *next;
  Frame& f = r.frame;
  f.sequence = i;
  f.timestamp_s = static_cast<double>(i) / p_.fps;
  f.intrinsics = intrinsics_;
  f.color_intrinsics = color_intrinsics_;  // not registered to depth
  detail::decodeImages(f, p_.load_color ? framePath(p_.path, i, "color.jpg") : std::string(),
                       framePath(p_.path, i, "depth.png"), p_.depth_units_per_m, decoder_,
                       mutableTimes());
  if (!p_.load_color) f.color_intrinsics.reset();
  const std::string pose_path = framePath(p_.path, i, "pose.txt");
  if (fs::exists(pose_path)) f.T_world_camera_gt = readSevenScenesPose(pose_path);
  r.status = GrabResult::Status::kOk;
  return r;
}

std::string SevenScenesGrabber::doDescribe() const {
  return "7-Scenes folder " + p_.path + " (frames " + std::to_string(selected_.front()) + ".." +
         std::to_string(selected_.back()) +
         (p_.range.stride != 1 ? " stride " + std::to_string(p_.range.stride) : std::string()) +
         ", " + std::to_string(selected_.size()) + " frames)";
}

Eigen::Isometry3d readSevenScenesPose(const std::string& path) {
  return detail::parseRigid4x4(detail::readNumbers(path), path + ":");
}

}  // namespace mapfuse::io
