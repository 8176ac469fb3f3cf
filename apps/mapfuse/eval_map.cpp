// `mapfuse eval map`: accuracy and completeness of a map (points or mesh PLY) against reference
// geometry (a mesh, sampled uniformly by area, or a point cloud), optionally with a PNG of the
// map coloured by its error (issue 10). The metrics live in mapping/map_quality.hpp.
// --seen crops the reference to what recorded RGB-D sequences (TUM folders with ground truth, as
// the simulator writes them) saw; --map-transform brings a SLAM map into the reference's frame.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/mapping/map_quality.hpp"
#include "mapfuse/pipeline/seen_reference.hpp"
#include "mapfuse/render/scene.hpp"

namespace mapfuse::cli {
namespace {

struct MapEvalArgs {
  std::string map_path, reference_path;
  mapping::MapQualityOptions quality;
  JsonOption json;  ///< --json [FILE]
  std::string png_path;
  std::string view = "perspective";
  double color_max_m = 0.0;   ///< 0: the threshold
  SeenCropOptions seen;       ///< --seen recordings and rule
  std::string seen_output;    ///< write the cropped reference samples here (PLY points)
  std::string map_transform;  ///< report/ATE JSON or 16 numbers; "" = identity
};

nlohmann::json toJson(const MapEvalArgs& a, const mapping::MapQuality& q, bool map_is_mesh,
                      bool reference_is_mesh) {
  return {{"map", a.map_path},
          {"reference", a.reference_path},
          {"map_kind", map_is_mesh ? "mesh" : "points"},
          {"reference_kind", reference_is_mesh ? "mesh" : "points"},
          {"accuracy_mean_m", q.accuracy_mean_m},
          {"accuracy_median_m", q.accuracy_median_m},
          {"accuracy_p90_m", q.accuracy_p90_m},
          {"accuracy_distance", a.quality.surface.neighbours > 0 ? "surface" : "samples"},
          {"sample_accuracy_mean_m", q.sample_accuracy_mean_m},
          {"sample_accuracy_median_m", q.sample_accuracy_median_m},
          {"sample_accuracy_p90_m", q.sample_accuracy_p90_m},
          {"completeness", q.completeness},
          {"precision", q.precision},
          {"fscore", q.fscore},
          {"threshold_m", q.threshold_m},
          {"outlier_distance_m", q.outlier_distance_m},
          {"outliers", q.outliers},
          {"outlier_fraction", q.outlier_fraction},
          {"points", q.map_points},
          {"reference_points", q.reference_points},
          {"seed", a.quality.seed}};
}

std::string table(const MapEvalArgs& a, const mapping::MapQuality& q, const SeenCrop& seen) {
  std::ostringstream s;
  s << "map quality  " << a.map_path << "  vs  " << a.reference_path << "\n";
  if (!a.seen.recordings.empty())
    s << "  reference seen    " << seen.samples.size() << " of " << seen.samples_total
      << " samples, from " << seen.views << " views"
      << (seen.back_faces_culled ? " (back faces culled)" : " (two-sided)") << "\n";
  s << "  map points        " << q.map_points << "\n"
    << "  reference points  " << q.reference_points << "\n"
    << "  accuracy [m]      mean " << fixed(q.accuracy_mean_m, 5) << "  median "
    << fixed(q.accuracy_median_m, 5) << "  p90 " << fixed(q.accuracy_p90_m, 5)
    << (a.quality.surface.neighbours > 0 ? "  (to the surface)" : "  (to the nearest sample)")
    << "\n";
  if (a.quality.surface.neighbours > 0)
    s << "  to nearest sample mean " << fixed(q.sample_accuracy_mean_m, 5) << "  median "
      << fixed(q.sample_accuracy_median_m, 5) << "  p90 " << fixed(q.sample_accuracy_p90_m, 5)
      << "\n";
  s << "  completeness      " << fixed(100.0 * q.completeness, 2) << " % within "
    << fixed(q.threshold_m, 3) << " m\n"
    << "  precision         " << fixed(100.0 * q.precision, 2) << " %   F-score "
    << fixed(100.0 * q.fscore, 2) << " %\n"
    << "  outliers          " << q.outliers << " (" << fixed(100.0 * q.outlier_fraction, 3)
    << " %) farther than " << fixed(q.outlier_distance_m, 3) << " m"
    << (a.seen.recordings.empty() ? "" : " from the whole reference") << "\n";
  return s.str();
}

/// The map coloured by error: the mesh itself when its vertices were scored, else the points.
void writeErrorPng(const MapEvalArgs& a, const mapping::TriangleMesh& map,
                   const mapping::MapQuality& q) {
  const float max_m = static_cast<float>(a.color_max_m > 0 ? a.color_max_m : q.threshold_m);
  render::SnapshotScene scene;
  const bool as_mesh = !map.triangles.empty() && a.quality.map_samples == 0 &&
                       q.map_errors_m.size() == map.vertices.points.size();
  PointCloudRGB& target = as_mesh ? scene.mesh_vertices : scene.points;
  target.points = as_mesh ? map.vertices.points : q.map_samples;
  for (float e : q.map_errors_m) target.colors.push_back(mapping::errorColor(e, max_m));
  if (as_mesh) scene.triangles = map.triangles;
  render::SnapshotOptions o;
  o.view = render::parseView(a.view);
  render::renderSnapshot(scene, {}, o, a.png_path);
}

void addMapEvalOptions(CLI::App& cmd, MapEvalArgs& a) {
  cmd.add_option("--map", a.map_path, "Map to score: PLY points or mesh")
      ->required()
      ->check(CLI::ExistingFile);
  cmd.add_option("--reference", a.reference_path,
                 "Reference geometry: PLY mesh (sampled uniformly) or points")
      ->required()
      ->check(CLI::ExistingFile);
  cmd.add_option("--threshold", a.quality.threshold_m,
                 "Distance within which a point counts as matched (completeness, precision), m")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--outlier-distance", a.quality.outlier_distance_m,
                 "Map points farther than this from the reference are outliers (robots in a map "
                 "of a static scene), m; with --seen from the whole reference")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--reference-samples", a.quality.reference_samples,
                 "Samples drawn from a reference mesh")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--map-samples", a.quality.map_samples,
                 "Samples drawn from a map mesh (0: score its vertices)");
  auto& surface = a.quality.surface;
  cmd.add_option_function<std::string>(
         "--distance",
         [&surface](const std::string& d) {
           surface.neighbours = d == "samples" ? 0 : mapping::SurfaceDistanceOptions{}.neighbours;
         },
         "Accuracy distance: surface (to the local plane of the reference samples where they are "
         "planar, default) or samples (to the nearest reference sample, an upper bound)")
      ->check(CLI::IsMember({"surface", "samples"}));
  cmd.add_option("--seed", a.quality.seed, "Seed of the surface sampling");
  a.json.add(cmd);
  cmd.add_option("--png", a.png_path, "Write the map coloured by error as PNG (VTK off-screen)")
      ->type_name("FILE");
  cmd.add_option("--view", a.view, "View of the PNG")->check(CLI::IsMember({"top", "perspective"}));
  cmd.add_option("--color-max", a.color_max_m,
                 "Error shown in red (blue is 0), m; default: the threshold");
  cmd.add_option("--map-transform", a.map_transform,
                 "Map to reference frame: a JSON with T_gt_est (report.json of `mapfuse run`, "
                 "`eval ate --json`) or 16 numbers, row-major");
}

void addSeenOptions(CLI::App& cmd, MapEvalArgs& a) {
  SeenCropOptions& s = a.seen;
  cmd.add_option("--seen", s.recordings,
                 "Keep only reference samples these recordings saw: TUM folders with "
                 "groundtruth.txt, or a folder of them (a simulator output); repeatable")
      ->check(CLI::ExistingDirectory);
  cmd.add_option("--seen-stride", s.stride, "Use every n-th frame of --seen")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--seen-tolerance", s.seen.tolerance_m,
                 "Seen: |recorded depth - sample depth| allowed, m (plus the z^2 term)");
  cmd.add_option("--seen-tolerance-z2", s.seen.tolerance_per_m2,
                 "Seen: depth tolerance growing as this x z^2, 1/m");
  cmd.add_option("--seen-min-depth", s.seen.min_depth_m,
                 "Seen: readings nearer than this do not count, m");
  cmd.add_option("--seen-max-depth", s.seen.max_depth_m,
                 "Seen: readings farther than this do not count, m (0: the sensor's range)");
  cmd.add_option("--seen-min-views", s.seen.min_views,
                 "Seen: a sample needs this many views that saw it");
  cmd.add_flag("--seen-two-sided", s.two_sided,
               "Seen: also count samples on faces turned away from the camera (the older rule; "
               "for a reference mesh whose triangles are not consistently oriented)");
  cmd.add_option("--seen-output", a.seen_output,
                 "Write the seen reference samples as a PLY point cloud (a --reference later)")
      ->type_name("FILE");
  addDeprecatedAlias(cmd, "--seen-out", "--seen-output", a.seen_output);
}

nlohmann::json seenJson(const MapEvalArgs& a, const SeenCrop& crop) {
  const mapping::SeenOptions& s = a.seen.seen;
  return {{"sequences", crop.sequences},
          {"views", crop.views},
          {"stride", a.seen.stride},
          {"samples_total", crop.samples_total},
          {"samples_seen", crop.samples.size()},
          {"back_faces_culled", crop.back_faces_culled},
          {"tolerance_m", s.tolerance_m},
          {"tolerance_per_m2", s.tolerance_per_m2},
          {"min_depth_m", s.min_depth_m},
          {"max_depth_m", s.max_depth_m},
          {"min_views", s.min_views}};
}

void runMapEval(const MapEvalArgs& a) {
  mapping::TriangleMesh map = mapping::readMeshPly(a.map_path);
  if (!a.map_transform.empty()) {
    const Eigen::Matrix4d T = eval::readTransformArg(a.map_transform, "--map-transform");
    const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
    for (auto& p : map.vertices.points) p = R * p + t;
  }
  const mapping::TriangleMesh reference = mapping::readMeshPly(a.reference_path);
  SeenMapQuality r;
  if (a.seen.recordings.empty()) {
    r.quality = mapping::evaluateMap(map, reference, a.quality);
  } else {
    r = evaluateMapOnSeen(map, reference, a.quality, a.seen);
    if (!a.seen_output.empty()) {
      mapping::TriangleMesh out;
      out.vertices.points = r.crop.samples;
      out.vertices.colors.assign(r.crop.samples.size(), {200, 200, 200});
      mapping::writeMeshPly(out, a.seen_output);
    }
  }
  if (!a.png_path.empty()) writeErrorPng(a, map, r.quality);
  auto j = toJson(a, r.quality, !map.triangles.empty(), !reference.triangles.empty());
  if (!a.map_transform.empty()) j["map_transform"] = a.map_transform;
  if (!a.seen.recordings.empty()) j["seen"] = seenJson(a, r.crop);
  a.json.emit(j.dump(2) + "\n", table(a, r.quality, r.crop));
}

}  // namespace

void add_eval_map(CLI::App& eval_cmd, Context& /*ctx*/) {
  auto args = std::make_shared<MapEvalArgs>();
  auto* cmd = eval_cmd.add_subcommand(
      "map",
      "Map accuracy (map -> reference distances) and completeness (reference covered by the map)");
  addMapEvalOptions(*cmd, *args);
  addSeenOptions(*cmd, *args);
  cmd->callback([args] { runMapEval(*args); });
}

}  // namespace mapfuse::cli
