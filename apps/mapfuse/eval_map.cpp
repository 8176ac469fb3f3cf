// `mapfuse eval map`: accuracy and completeness of a map (points or mesh PLY) against reference
// geometry (a mesh, sampled uniformly by area, or a point cloud), optionally with a PNG of the
// map coloured by its error (issue 10). The metrics live in mapping/map_quality.hpp.
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/map_quality.hpp"
#include "mapfuse/render/scene.hpp"

namespace mapfuse::cli {
namespace {

struct MapEvalArgs {
  std::string map_path, reference_path;
  mapping::MapQualityOptions quality;
  bool json = false;
  std::string json_path;  ///< with --json: "" or "-" stdout, else a file
  std::string png_path;
  std::string view = "perspective";
  double color_max_m = 0.0;  ///< 0: the threshold
};

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

nlohmann::json toJson(const MapEvalArgs& a, const mapping::MapQuality& q, bool map_is_mesh,
                      bool reference_is_mesh) {
  return {{"map", a.map_path},
          {"reference", a.reference_path},
          {"map_kind", map_is_mesh ? "mesh" : "points"},
          {"reference_kind", reference_is_mesh ? "mesh" : "points"},
          {"accuracy_mean_m", q.accuracy_mean_m},
          {"accuracy_median_m", q.accuracy_median_m},
          {"accuracy_p90_m", q.accuracy_p90_m},
          {"completeness", q.completeness},
          {"precision", q.precision},
          {"fscore", q.fscore},
          {"threshold_m", q.threshold_m},
          {"points", q.map_points},
          {"reference_points", q.reference_points},
          {"seed", a.quality.seed}};
}

std::string table(const MapEvalArgs& a, const mapping::MapQuality& q) {
  std::ostringstream s;
  s << "map quality  " << a.map_path << "  vs  " << a.reference_path << "\n"
    << "  map points        " << q.map_points << "\n"
    << "  reference points  " << q.reference_points << "\n"
    << "  accuracy [m]      mean " << fixed(q.accuracy_mean_m, 5) << "  median "
    << fixed(q.accuracy_median_m, 5) << "  p90 " << fixed(q.accuracy_p90_m, 5) << "\n"
    << "  completeness      " << fixed(100.0 * q.completeness, 2) << " % within "
    << fixed(q.threshold_m, 3) << " m\n"
    << "  precision         " << fixed(100.0 * q.precision, 2) << " %   F-score "
    << fixed(100.0 * q.fscore, 2) << " %\n";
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

}  // namespace

void add_eval_map(CLI::App& eval_cmd, Context& /*ctx*/) {
  auto args = std::make_shared<MapEvalArgs>();
  auto* cmd = eval_cmd.add_subcommand(
      "map",
      "Map accuracy (map -> reference distances) and completeness (reference covered by the map)");
  cmd->add_option("--map", args->map_path, "Map to score: PLY points or mesh")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--reference", args->reference_path,
                  "Reference geometry: PLY mesh (sampled uniformly) or points")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--threshold", args->quality.threshold_m,
                  "Distance within which a point counts as matched (completeness, precision), m")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--reference-samples", args->quality.reference_samples,
                  "Samples drawn from a reference mesh")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--map-samples", args->quality.map_samples,
                  "Samples drawn from a map mesh (0: score its vertices)")
      ->capture_default_str();
  cmd->add_option("--seed", args->quality.seed, "Seed of the surface sampling")
      ->capture_default_str();
  cmd->add_option("--json", args->json_path,
                  "Print the result as one JSON object (or write it to FILE)")
      ->expected(0, 1)
      ->default_str("-")
      ->each([args](const std::string&) { args->json = true; });
  cmd->add_option("--png", args->png_path,
                  "Write the map coloured by error as PNG (VTK off-screen)");
  cmd->add_option("--view", args->view, "View of the PNG")
      ->check(CLI::IsMember({"top", "perspective"}))
      ->capture_default_str();
  cmd->add_option("--color-max", args->color_max_m,
                  "Error shown in red (blue is 0), m; default: the threshold");
  cmd->callback([args] {
    const mapping::TriangleMesh map = mapping::readMeshPly(args->map_path);
    const mapping::TriangleMesh reference = mapping::readMeshPly(args->reference_path);
    const mapping::MapQuality q = mapping::evaluateMap(map, reference, args->quality);
    if (!args->png_path.empty()) writeErrorPng(*args, map, q);
    const auto j = toJson(*args, q, !map.triangles.empty(), !reference.triangles.empty());
    if (args->json && (args->json_path.empty() || args->json_path == "-")) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << table(*args, q);
    if (args->json) writeOutput(args->json_path, j.dump(2) + "\n");
  });
}

}  // namespace mapfuse::cli
