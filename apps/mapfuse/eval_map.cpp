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

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/io/tum.hpp"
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
  std::vector<std::string> seen_dirs;
  mapping::SeenOptions seen;
  int seen_stride = 1;
  bool seen_two_sided = false;  ///< do not cull back faces of a reference mesh (rule 4 off)
  std::string seen_out;         ///< write the cropped reference samples here (PLY points)
  std::string map_transform;    ///< report/ATE JSON or 16 numbers; "" = identity
};

/// What --seen found: frames used per sequence and the crop.
struct SeenSummary {
  std::vector<std::string> sequences;
  std::size_t views = 0;
  std::size_t samples_total = 0, samples_seen = 0;
  bool back_faces_culled = false;
};

namespace fs = std::filesystem;

bool isTumFolder(const fs::path& p) {
  return fs::is_regular_file(p / "depth.txt") && fs::is_regular_file(p / "groundtruth.txt");
}

/// The TUM folders of a --seen argument: the folder itself, or its sub-folders (a simulator
/// output holds one per robot), in name order.
std::vector<fs::path> tumFolders(const std::string& arg) {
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

/// Camera of a sequence: the `camera` block of a simulator's scene.yaml beside (or above) the
/// folder when there is one, else Kinect v1 (the TUM default).
io::TumParams tumParamsFor(const fs::path& folder) {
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

/// Keeps the reference samples the sequences saw (rule: mapping::SeenOptions).
std::vector<Eigen::Vector3f> cropToSeen(const MapEvalArgs& a,
                                        const std::vector<Eigen::Vector3f>& samples,
                                        const std::vector<Eigen::Vector3f>& normals,
                                        SeenSummary& summary) {
  // Rule 4 (hidden back faces) needs the reference mesh's face normals.
  const std::vector<Eigen::Vector3f>* n = normals.empty() ? nullptr : &normals;
  summary.back_faces_culled = n != nullptr;
  std::vector<std::uint16_t> count(samples.size(), 0);
  for (const std::string& arg : a.seen_dirs) {
    for (const fs::path& folder : tumFolders(arg)) {
      io::TumParams params = tumParamsFor(folder);
      params.range.stride = a.seen_stride;
      io::TumGrabber grabber(params);
      std::size_t views = 0;
      for (;;) {
        GrabResult g = grabber.grab();
        if (g.status == GrabResult::Status::kEnd) break;
        if (g.status != GrabResult::Status::kOk || !g.frame.T_world_camera_gt) continue;
        mapping::accumulateSeen(samples, g.frame.depth, g.frame.intrinsics,
                                *g.frame.T_world_camera_gt, a.seen, count, n);
        ++views;
      }
      summary.sequences.push_back(folder.string());
      summary.views += views;
      logger().info("eval map: {} views of {}", views, folder.string());
    }
  }
  std::vector<Eigen::Vector3f> kept = mapping::keepSeen(samples, count, a.seen);
  summary.samples_total = samples.size();
  summary.samples_seen = kept.size();
  return kept;
}

/// x_reference = T · x_map, from --map-transform: 16 numbers (row-major), or a JSON file holding
/// `T_gt_est` where `mapfuse run` (accuracy.group1.ate_joint, robots[0].ate) or
/// `mapfuse eval ate --json` (transform) put it.
Eigen::Matrix4d parseMapTransform(const std::string& arg) {
  std::vector<double> v;
  if (fs::is_regular_file(arg)) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(readFile(arg));
    } catch (const nlohmann::json::exception& e) {
      throw InputError("--map-transform " + arg + ": not JSON (" + e.what() + ")");
    }
    const nlohmann::json::json_pointer candidates[] = {
        nlohmann::json::json_pointer("/accuracy/group1/ate_joint/transform/T_gt_est"),
        nlohmann::json::json_pointer("/robots/0/ate/transform/T_gt_est"),
        nlohmann::json::json_pointer("/transform/T_gt_est")};
    for (const auto& ptr : candidates)
      if (j.contains(ptr) && j.at(ptr).is_array()) {
        v = j.at(ptr).get<std::vector<double>>();
        break;
      }
    if (v.empty())
      throw InputError("--map-transform " + arg +
                       ": no T_gt_est at accuracy.group1.ate_joint.transform, robots[0].ate."
                       "transform or transform");
  } else {
    std::string s = arg;
    for (char& c : s)
      if (c == ',') c = ' ';
    std::istringstream in(s);
    double x;
    while (in >> x) v.push_back(x);
    if (!in.eof())
      throw ConfigError("--map-transform: '" + arg + "' is neither a file nor 16 numbers");
  }
  if (v.size() != 16)
    throw InputError("--map-transform " + arg + ": 16 numbers expected (row-major 4x4), got " +
                     std::to_string(v.size()));
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
  if (!T.allFinite() || (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError("--map-transform " + arg + ": not a finite rigid 4x4 (last row 0 0 0 1)");
  return T;
}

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

std::string table(const MapEvalArgs& a, const mapping::MapQuality& q, const SeenSummary& seen) {
  std::ostringstream s;
  s << "map quality  " << a.map_path << "  vs  " << a.reference_path << "\n";
  if (!a.seen_dirs.empty())
    s << "  reference seen    " << seen.samples_seen << " of " << seen.samples_total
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
    << (a.seen_dirs.empty() ? "" : " from the whole reference") << "\n";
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
  cmd->add_option("--outlier-distance", args->quality.outlier_distance_m,
                  "Map points farther than this from the reference are outliers (robots in a map "
                  "of a static scene), m; with --seen from the whole reference")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--reference-samples", args->quality.reference_samples,
                  "Samples drawn from a reference mesh")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--map-samples", args->quality.map_samples,
                  "Samples drawn from a map mesh (0: score its vertices)")
      ->capture_default_str();
  cmd->add_option_function<std::string>(
         "--distance",
         [args](const std::string& d) {
           args->quality.surface.neighbours =
               d == "samples" ? 0 : mapping::SurfaceDistanceOptions{}.neighbours;
         },
         "Accuracy distance: surface (to the local plane of the reference samples where they are "
         "planar, default) or samples (to the nearest reference sample, an upper bound)")
      ->check(CLI::IsMember({"surface", "samples"}));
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
  cmd->add_option("--map-transform", args->map_transform,
                  "Map to reference frame: a JSON with T_gt_est (report.json of `mapfuse run`, "
                  "`eval ate --json`) or 16 numbers, row-major");
  cmd->add_option("--seen", args->seen_dirs,
                  "Keep only reference samples these recordings saw: TUM folders with "
                  "groundtruth.txt, or a folder of them (a simulator output); repeatable")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--seen-stride", args->seen_stride, "Use every n-th frame of --seen")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--seen-tolerance", args->seen.tolerance_m,
                  "Seen: |recorded depth - sample depth| allowed, m (plus the z^2 term)")
      ->capture_default_str();
  cmd->add_option("--seen-tolerance-z2", args->seen.tolerance_per_m2,
                  "Seen: depth tolerance growing as this x z^2, 1/m")
      ->capture_default_str();
  cmd->add_option("--seen-min-depth", args->seen.min_depth_m,
                  "Seen: readings nearer than this do not count, m")
      ->capture_default_str();
  cmd->add_option("--seen-max-depth", args->seen.max_depth_m,
                  "Seen: readings farther than this do not count, m (0: the sensor's range)")
      ->capture_default_str();
  cmd->add_option("--seen-min-views", args->seen.min_views,
                  "Seen: a sample needs this many views that saw it")
      ->capture_default_str();
  cmd->add_flag("--seen-two-sided", args->seen_two_sided,
                "Seen: also count samples on faces turned away from the camera (the older rule; "
                "for a reference mesh whose triangles are not consistently oriented)");
  cmd->add_option("--seen-out", args->seen_out,
                  "Write the seen reference samples as a PLY point cloud (a --reference later)");
  cmd->callback([args] {
    mapping::TriangleMesh map = mapping::readMeshPly(args->map_path);
    if (!args->map_transform.empty()) {
      const Eigen::Matrix4d T = parseMapTransform(args->map_transform);
      const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
      const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
      for (auto& p : map.vertices.points) p = R * p + t;
    }
    const mapping::TriangleMesh reference = mapping::readMeshPly(args->reference_path);
    mapping::MapQuality q;
    SeenSummary seen;
    if (args->seen_dirs.empty()) {
      q = mapping::evaluateMap(map, reference, args->quality);
    } else {
      const std::string problem = args->seen.validate();
      if (!problem.empty()) throw ConfigError("--seen: " + problem);
      const std::string qproblem = args->quality.validate();
      if (!qproblem.empty()) throw ConfigError(qproblem);
      std::vector<Eigen::Vector3f> normals;
      const std::vector<Eigen::Vector3f> samples =
          mapping::sampleSurface(reference, args->quality.reference_samples, args->quality.seed,
                                 args->seen_two_sided ? nullptr : &normals);
      const std::vector<Eigen::Vector3f> ref_seen = cropToSeen(*args, samples, normals, seen);
      if (!args->seen_out.empty()) {
        mapping::TriangleMesh out;
        out.vertices.points = ref_seen;
        out.vertices.colors.assign(ref_seen.size(), {200, 200, 200});
        mapping::writeMeshPly(out, args->seen_out);
      }
      const std::vector<Eigen::Vector3f> map_pts =
          args->quality.map_samples > 0
              ? mapping::sampleSurface(map, args->quality.map_samples, args->quality.seed + 1)
              : map.vertices.points;
      q = mapping::evaluateMapPoints(map_pts, ref_seen, args->quality.threshold_m, {},
                                     args->quality.outlier_distance_m);
      // Outliers are what lies off every surface, seen or not: against the whole reference.
      q.outliers = mapping::countOutliers(map_pts, samples, args->quality.outlier_distance_m);
      q.outlier_fraction = static_cast<double>(q.outliers) /
                           static_cast<double>(std::max<std::size_t>(1, q.map_points));
    }
    if (!args->png_path.empty()) writeErrorPng(*args, map, q);
    auto j = toJson(*args, q, !map.triangles.empty(), !reference.triangles.empty());
    if (!args->map_transform.empty()) j["map_transform"] = args->map_transform;
    if (!args->seen_dirs.empty()) {
      j["seen"] = {{"sequences", seen.sequences},
                   {"views", seen.views},
                   {"stride", args->seen_stride},
                   {"samples_total", seen.samples_total},
                   {"samples_seen", seen.samples_seen},
                   {"back_faces_culled", seen.back_faces_culled},
                   {"tolerance_m", args->seen.tolerance_m},
                   {"tolerance_per_m2", args->seen.tolerance_per_m2},
                   {"min_depth_m", args->seen.min_depth_m},
                   {"max_depth_m", args->seen.max_depth_m},
                   {"min_views", args->seen.min_views}};
    }
    if (args->json && (args->json_path.empty() || args->json_path == "-")) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << table(*args, q, seen);
    if (args->json) writeOutput(args->json_path, j.dump(2) + "\n");
  });
}

}  // namespace mapfuse::cli
