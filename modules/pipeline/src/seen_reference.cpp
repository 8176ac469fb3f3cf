#include "mapfuse/pipeline/seen_reference.hpp"

#include <algorithm>

#include <yaml-cpp/yaml.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"

namespace mapfuse {
namespace fs = std::filesystem;

namespace {

bool isTumFolder(const fs::path& p) {
  return fs::is_regular_file(p / "depth.txt") && fs::is_regular_file(p / "groundtruth.txt");
}

}  // namespace

std::vector<fs::path> tumRecordings(const std::string& arg) {
  const fs::path p(arg);
  if (isTumFolder(p)) return {p};
  std::vector<fs::path> out;
  if (fs::is_directory(p))
    for (const auto& e : fs::directory_iterator(p))
      if (e.is_directory() && isTumFolder(e.path())) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  if (out.empty())
    throw ConfigError("--seen " + arg +
                      ": neither a TUM folder with depth.txt and groundtruth.txt nor a folder "
                      "holding such folders");
  return out;
}

io::TumParams seenRecordingParams(const fs::path& folder) {
  io::TumParams p;
  p.path = folder.string();
  p.load_color = false;
  for (const fs::path& scene : {folder / "scene.yaml", folder.parent_path() / "scene.yaml"}) {
    if (!fs::is_regular_file(scene)) continue;
    const YAML::Node cam = YAML::LoadFile(scene.string())["camera"];
    if (!cam || !cam["fx"]) break;
    p.camera = io::TumCamera::kCustom;
    p.custom.fx = cam["fx"].as<double>();
    p.custom.fy = cam["fy"].as<double>();
    p.custom.cx = cam["cx"].as<double>();
    p.custom.cy = cam["cy"].as<double>();
    p.custom.width = cam["width"].as<int>();
    p.custom.height = cam["height"].as<int>();
    break;
  }
  return p;
}

SeenCrop cropToSeen(const std::vector<Eigen::Vector3f>& samples,
                    const std::vector<Eigen::Vector3f>& normals, const SeenCropOptions& options) {
  // Rule 4 (hidden back faces) needs the reference mesh's face normals.
  const std::vector<Eigen::Vector3f>* n = normals.empty() ? nullptr : &normals;
  SeenCrop crop;
  crop.back_faces_culled = n != nullptr;
  std::vector<std::uint16_t> count(samples.size(), 0);
  for (const std::string& arg : options.recordings) {
    for (const fs::path& folder : tumRecordings(arg)) {
      io::TumParams params = seenRecordingParams(folder);
      params.range.stride = options.stride;
      io::TumGrabber grabber(params);
      std::size_t views = 0;
      for (;;) {
        GrabResult g = grabber.grab();
        if (g.status == GrabResult::Status::kEnd) break;
        if (g.status != GrabResult::Status::kOk || !g.frame.T_world_camera_gt) continue;
        mapping::accumulateSeen(samples, g.frame.depth, g.frame.intrinsics,
                                *g.frame.T_world_camera_gt, options.seen, count, n);
        ++views;
      }
      crop.sequences.push_back(folder.string());
      crop.views += views;
      logger().info("eval map: {} views of {}", views, folder.string());
    }
  }
  crop.samples = mapping::keepSeen(samples, count, options.seen);
  crop.samples_total = samples.size();
  return crop;
}

SeenMapQuality evaluateMapOnSeen(const mapping::TriangleMesh& map,
                                 const mapping::TriangleMesh& reference,
                                 const mapping::MapQualityOptions& options,
                                 const SeenCropOptions& seen) {
  if (const std::string problem = seen.seen.validate(); !problem.empty())
    throw ConfigError("--seen: " + problem);
  if (const std::string problem = options.validate(); !problem.empty()) throw ConfigError(problem);
  std::vector<Eigen::Vector3f> normals;
  const std::vector<Eigen::Vector3f> samples = mapping::sampleSurface(
      reference, options.reference_samples, options.seed, seen.two_sided ? nullptr : &normals);
  SeenMapQuality r;
  r.crop = cropToSeen(samples, normals, seen);
  const std::vector<Eigen::Vector3f> map_pts =
      options.map_samples > 0 ? mapping::sampleSurface(map, options.map_samples, options.seed + 1)
                              : map.vertices.points;
  r.quality = mapping::evaluateMapPoints(map_pts, r.crop.samples, options.threshold_m, {},
                                         options.outlier_distance_m);
  // Outliers are what lies off every surface, seen or not: against the whole reference.
  r.quality.outliers = mapping::countOutliers(map_pts, samples, options.outlier_distance_m);
  r.quality.outlier_fraction = static_cast<double>(r.quality.outliers) /
                               static_cast<double>(std::max<std::size_t>(1, r.quality.map_points));
  return r;
}

}  // namespace mapfuse
