// `mapfuse eval detection`: precision, recall and position error of a pipeline's detector stage on
// a simulated robot folder (visibility.txt), with and without the histogram check, per distance
// band; or false positives per 1000 frames on a robot-free folder (--no-robots, e.g. 7-Scenes); or
// precision, recall and IoU on annotated photos (--annotated: opencv_annotation file or YOLO
// folder, the format train-detector --annotated reads).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/stats.hpp"
#include "mapfuse/detection/annotation_export.hpp"
#include "mapfuse/detection/detection_eval.hpp"
#include "mapfuse/detection/detector.hpp"
#include "mapfuse/io/camera_model.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::cli {
namespace {
namespace fs = std::filesystem;
using detection::DetectionScore;

struct EvalDetectionArgs {
  std::string pipeline, sequence, annotated, camera, dump;
  JsonOption json;
  bool no_robots = false;
  int frames = 0, first = 0, min_height_px = 48;
  detection::DetectionEvalOptions options;
};

nlohmann::json toJson(const DetectionScore& s) {
  nlohmann::json j;
  j["frames"] = s.frames;
  j["targets"] = s.targets;
  j["true_positives"] = s.tp;
  j["false_positives"] = s.fp;
  j["ignored"] = s.ignored;
  j["precision"] = s.precision();
  j["recall"] = s.recall();
  const double med = median(s.position_errors_m);
  j["median_position_error_m"] = std::isnan(med) ? nlohmann::json() : nlohmann::json(med);
  j["id_checked"] = s.id_checked;
  j["id_wrong"] = s.id_wrong;
  const double rot = median(s.rotation_errors_deg);
  j["median_rotation_error_deg"] = std::isnan(rot) ? nlohmann::json() : nlohmann::json(rot);
  j["ms_per_frame"] = median(s.ms);
  j["ms_per_frame_p95"] = percentile(s.ms, 95.0);
  j["false_positives_per_1000_frames"] = s.frames ? 1000.0 * s.fp / s.frames : 0.0;
  nlohmann::json bands = nlohmann::json::array();
  for (const auto& b : s.bands) {
    const double bm = median(b.position_errors_m);
    bands.push_back(
        {{"from_m", b.from_m},
         {"to_m", b.to_m},
         {"targets", b.targets},
         {"true_positives", b.tp},
         {"false_positives", b.fp},
         {"recall", b.targets ? 1.0 * b.tp / b.targets : 0.0},
         {"precision", b.tp + b.fp ? 1.0 * b.tp / (b.tp + b.fp) : 1.0},
         {"median_position_error_m", std::isnan(bm) ? nlohmann::json() : nlohmann::json(bm)}});
  }
  j["bands"] = bands;
  return j;
}

void printText(const std::string& name, const DetectionScore& s) {
  std::printf(
      "%-22s precision %.3f  recall %.3f  (%zu TP, %zu FP, %zu targets, %zu frames)  "
      "median position error %.3f m  %.2f ms/frame  FP/1000 frames %.1f\n",
      name.c_str(), s.precision(), s.recall(), s.tp, s.fp, s.targets, s.frames,
      median(s.position_errors_m), median(s.ms), s.frames ? 1000.0 * s.fp / s.frames : 0.0);
  if (s.id_checked)
    std::printf("    robot ids: %zu wrong of %zu checked\n", s.id_wrong, s.id_checked);
  if (!s.rotation_errors_deg.empty())
    std::printf("    median rotation error %.2f deg\n", median(s.rotation_errors_deg));
  for (const auto& b : s.bands)
    std::printf("    %.1f-%.1f m: recall %.3f (%zu/%zu), precision %.3f, median error %.3f m\n",
                b.from_m, b.to_m, b.targets ? 1.0 * b.tp / b.targets : 0.0, b.tp, b.targets,
                b.tp + b.fp ? 1.0 * b.tp / (b.tp + b.fp) : 1.0, median(b.position_errors_m));
}

/// Frames of the sequence: (colour, depth, timestamp) files. Sim folders: associations.txt;
/// otherwise every *.color.jpg / .png colour image of a 7-Scenes-like folder.
struct FrameFiles {
  double t = 0;
  std::string color, depth;
};
std::vector<FrameFiles> listFrames(const std::string& dir, bool& sim, double& depth_scale) {
  std::vector<FrameFiles> out;
  sim = fs::exists(fs::path(dir) / "associations.txt");
  if (sim) {
    depth_scale = io::kTumDepthUnitsPerMetre;
    for (const auto& f : detection::listSimFrames(dir))
      out.push_back({f.timestamp_s, f.rgb, f.depth});
    return out;
  }
  depth_scale = io::kMillimetreDepthUnitsPerMetre;
  std::vector<std::string> colors;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.find(".color.") != std::string::npos) colors.push_back(e.path().string());
  }
  std::sort(colors.begin(), colors.end());
  for (std::size_t i = 0; i < colors.size(); ++i) {
    std::string d = colors[i];
    d.replace(d.find(".color."), 7, ".depth.");
    d = d.substr(0, d.rfind('.')) + ".png";
    out.push_back({i / 30.0, colors[i], fs::exists(d) ? d : ""});
  }
  if (out.empty()) throw IoError(dir + ": neither associations.txt nor *.color.* images");
  return out;
}

Intrinsics sceneIntrinsics(const std::string& robot_dir, bool sim) {
  if (!sim) return {585.0, 585.0, 320.0, 240.0, 640, 480};  // 7-Scenes
  return detection::simulatedCamera(robot_dir);
}

/// The camera of annotated photos: --camera, else camera.yaml beside the annotations (what
/// `train-detector export` writes), else the Kinect default; nullopt when none (sized per photo).
std::optional<Intrinsics> annotatedCamera(const std::string& annotated, const std::string& camera) {
  if (!camera.empty()) {
    const io::CameraModel m = io::readCameraModel(camera);
    if (m.distorted())
      throw ConfigError("--camera " + camera + ": the photos must be undistorted (" + m.describe() +
                        ")");
    return m.pinhole;
  }
  fs::path path = fs::path(annotated).lexically_normal();
  if (path.filename().empty()) path = path.parent_path();  // "folder/"
  std::vector<fs::path> candidates{path.parent_path() / "camera.yaml"};
  if (fs::is_directory(path)) candidates.insert(candidates.begin(), path / "camera.yaml");
  for (const fs::path& p : candidates)
    if (fs::exists(p)) return io::readCameraModel(p.string()).pinhole;
  return std::nullopt;
}

nlohmann::json toJson(const detection::AnnotatedScore& s) {
  const double iou = s.meanIou();
  return {{"images", s.images},
          {"targets", s.targets},
          {"true_positives", s.tp},
          {"false_positives", s.fp},
          {"ignored", s.ignored},
          {"precision", s.precision()},
          {"recall", s.recall()},
          {"mean_iou", std::isnan(iou) ? nlohmann::json() : nlohmann::json(iou)},
          {"median_iou", s.ious.empty() ? nlohmann::json() : nlohmann::json(median(s.ious))},
          {"ms_per_frame", median(s.ms)}};
}

void printText(const std::string& name, const detection::AnnotatedScore& s) {
  std::printf(
      "%-22s precision %.3f  recall %.3f  (%zu TP, %zu FP, %zu targets, %zu ignored, %zu "
      "photos)  mean IoU %.3f  %.2f ms/photo\n",
      name.c_str(), s.precision(), s.recall(), s.tp, s.fp, s.targets, s.ignored, s.images,
      s.meanIou(), median(s.ms));
}

/// --annotated: every photo of the annotations through each detector. Depth is read from
/// <photo>.depth.png (16-bit millimetres) when it exists beside the photo.
nlohmann::json evalAnnotated(
    const EvalDetectionArgs& a,
    const std::vector<std::pair<std::string, std::unique_ptr<Detector>>>& detectors,
    std::string& dump) {
  const auto images = detection::readAnnotations(a.annotated);
  const auto camera = annotatedCamera(a.annotated, a.camera);
  std::vector<detection::AnnotatedScorer> scorers(
      detectors.size(), detection::AnnotatedScorer(a.options, a.min_height_px));
  const std::size_t first = static_cast<std::size_t>(std::max(0, a.first));
  const std::size_t last = a.frames > 0
                               ? std::min(images.size(), first + static_cast<std::size_t>(a.frames))
                               : images.size();
  for (std::size_t i = first; i < last; ++i) {
    Frame frame;
    frame.sequence = static_cast<std::int64_t>(i);
    frame.source = images[i].image;
    frame.color = io::readColorImage(images[i].image);
    frame.intrinsics = camera.value_or(Intrinsics{});
    if (!camera) {  // unknown camera: the Kinect's focal length on this photo's size
      frame.intrinsics.width = frame.color.width();
      frame.intrinsics.height = frame.color.height();
      frame.intrinsics.cx = (frame.color.width() - 1) / 2.0;
      frame.intrinsics.cy = (frame.color.height() - 1) / 2.0;
    }
    const fs::path depth = fs::path(images[i].image).replace_extension(".depth.png");
    if (fs::exists(depth))
      frame.depth = io::readDepthImage(depth.string(), io::kMillimetreDepthUnitsPerMetre);
    for (std::size_t d = 0; d < detectors.size(); ++d) {
      const DetectionResult result = detectors[d].second->detect(frame);
      const auto outcomes = scorers[d].add(images[i], result);
      if (d != 0 || a.dump.empty()) continue;
      for (std::size_t k = 0; k < result.detections.size(); ++k) {
        const Detection& det = result.detections[k];
        static const char* const kNames[] = {"fp", "tp", "ignored"};
        char line[512];
        std::snprintf(line, sizeof line, "%zu,%s,%d,%d,%d,%d,%.6f,%s\n", i, images[i].image.c_str(),
                      det.x, det.y, det.width, det.height, det.score, kNames[outcomes[k].kind]);
        dump += line;
      }
    }
  }
  nlohmann::json j = toJson(scorers[0].score());
  for (std::size_t d = 1; d < detectors.size(); ++d)
    j[detectors[d].first] = toJson(scorers[d].score());
  if (!a.json.toStdout())  // bare --json: stdout holds the JSON alone
    for (std::size_t d = 0; d < detectors.size(); ++d)
      printText(detectors[d].first, scorers[d].score());
  return j;
}

using Detectors = std::vector<std::pair<std::string, std::unique_ptr<Detector>>>;

/// The pipeline's detector stage and, for haar_histogram, the same stage with the paper's
/// histogram check switched the other way, for the comparison.
Detectors pipelineDetectors(const Config& cfg, const StageSpec& spec, Context& ctx) {
  auto& reg = ctx.registry.of<Detector>();
  Detectors detectors;
  detectors.emplace_back("detector", reg.create(cfg, spec));
  if (spec.type == "haar_histogram") {
    YAML::Node params = spec.params && spec.params.IsMap() ? YAML::Clone(spec.params)
                                                           : YAML::Node(YAML::NodeType::Map);
    const bool on = !params["verify_histogram"] || params["verify_histogram"].as<bool>();
    params["verify_histogram"] = !on;
    StageSpec other{spec.type, params, spec.node};
    detectors.emplace_back(on ? "without_histogram" : "with_histogram", reg.create(cfg, other));
  }
  return detectors;
}

/// --sequence: every frame (of --first/--frames) through each detector, scored against
/// visibility.txt (none with --no-robots); the first detector's detections appended to `dump`.
std::vector<detection::DetectionScorer> evalSequence(const EvalDetectionArgs& a,
                                                     const Detectors& detectors,
                                                     std::string& dump) {
  bool sim = false;
  double depth_scale = 0;
  const auto frames = listFrames(a.sequence, sim, depth_scale);
  const Intrinsics k = sceneIntrinsics(a.sequence, sim);
  std::map<long long, std::vector<detection::VisibilityRecord>> vis;
  if (sim && !a.no_robots)
    for (const auto& r :
         detection::readVisibility((fs::path(a.sequence) / "visibility.txt").string()))
      vis[std::llround(r.timestamp_s * 1e6)].push_back(r);
  std::vector<detection::DetectionScorer> scorers(detectors.size(),
                                                  detection::DetectionScorer(a.options));
  const std::size_t first = static_cast<std::size_t>(std::max(0, a.first));
  const std::size_t last = a.frames > 0
                               ? std::min(frames.size(), first + static_cast<std::size_t>(a.frames))
                               : frames.size();
  for (std::size_t i = first; i < last; ++i) {
    Frame frame;
    frame.intrinsics = k;
    frame.timestamp_s = frames[i].t;
    frame.sequence = static_cast<std::int64_t>(i);
    frame.source = frames[i].color;
    frame.color = io::readColorImage(frames[i].color);
    if (!frames[i].depth.empty()) frame.depth = io::readDepthImage(frames[i].depth, depth_scale);
    const auto it = vis.find(std::llround(frames[i].t * 1e6));
    static const std::vector<detection::VisibilityRecord> none;
    for (std::size_t d = 0; d < detectors.size(); ++d) {
      const DetectionResult result = detectors[d].second->detect(frame);
      const auto outcomes = scorers[d].add(it == vis.end() ? none : it->second, result);
      if (d != 0 || a.dump.empty()) continue;
      for (std::size_t k = 0; k < result.detections.size(); ++k) {
        const Detection& det = result.detections[k];
        static const char* const kNames[] = {"fp", "tp", "ignored"};
        char line[256];
        std::snprintf(line, sizeof line, "%zu,%.6f,%d,%d,%d,%d,%.6f,%s,%.4f,%.4f,%.4f\n", i,
                      frames[i].t, det.x, det.y, det.width, det.height, det.score,
                      kNames[outcomes[k].kind], outcomes[k].distance_m,
                      det.has_position ? det.position_camera.norm() : std::nan(""),
                      det.has_position ? det.position_camera.z() : std::nan(""));
        dump += line;
      }
    }
  }
  return scorers;
}

void addOptions(CLI::App& cmd, EvalDetectionArgs& a) {
  cmd.add_option("--pipeline", a.pipeline, "Pipeline YAML with a top-level detector: stage")
      ->required();
  auto* sequence =
      cmd.add_option("--sequence", a.sequence,
                     "Simulated robot folder (SIMDIR/robotK with visibility.txt), or with "
                     "--no-robots a folder of frames without robots (7-Scenes)");
  auto* annotated = cmd.add_option(
      "--annotated", a.annotated,
      "Annotated photos instead of --sequence: an opencv_annotation file or a YOLO folder (as "
      "train-detector --annotated reads; `train-detector export` writes them)");
  sequence->excludes(annotated);
  cmd.add_option("--camera", a.camera,
                 "--annotated: the photos' camera (ROS camera-info .yaml or Open3D .json); "
                 "default camera.yaml beside the annotations, else 525 px focal length");
  cmd.add_option("--min-height", a.min_height_px,
                 "--annotated: boxes lower than this (px) are not targets (detections on "
                 "them count neither way)")
      ->capture_default_str();
  cmd.add_option("--min-iou", a.options.min_iou,
                 "IoU with a robot's box (grown like the training crops) for a true positive")
      ->capture_default_str();
  cmd.add_flag("--no-robots", a.no_robots,
               "The sequence has no robots: every detection is a false positive");
  cmd.add_option("--frames", a.frames, "Evaluate at most this many frames (0: all)");
  cmd.add_option("--first", a.first, "Index of the first frame evaluated");
  cmd.add_option("--min-visible", a.options.min_visible_fraction, "Target: visible fraction");
  cmd.add_option("--min-distance", a.options.min_distance_m, "Target: nearest distance, m");
  cmd.add_option("--max-distance", a.options.max_distance_m, "Target: farthest distance, m");
  a.json.add(cmd, "the scores");
  addDeprecatedAlias(cmd, "--out", "--json FILE", a.json.path);
  cmd.add_option("--dump", a.dump,
                 "Write every detection of the detector stage to this CSV file (frame, box, "
                 "score, outcome, ground-truth and estimated distance), e.g. to choose a "
                 "threshold on a validation scene");
}

}  // namespace

void add_eval_detection(CLI::App& eval, Context& ctx) {
  auto* cmd = eval.add_subcommand(
      "detection", "Precision, recall and position error of a pipeline's detector stage");
  auto a = std::make_shared<EvalDetectionArgs>();
  addOptions(*cmd, *a);
  cmd->callback([a, &ctx] {
    if (a->sequence.empty() == a->annotated.empty())
      throw ConfigError("eval detection: give --sequence or --annotated");
    const std::string json_path = a->json.target();
    const Config cfg = Config::load(a->pipeline);
    const YAML::Node node = cfg.root()["detector"];
    if (!node) throw ConfigError(a->pipeline + ": no top-level 'detector:' stage");
    const StageSpec spec = parseStageSpec(cfg, node, "detector");
    const Detectors detectors = pipelineDetectors(cfg, spec, ctx);
    if (!a->annotated.empty()) {
      std::string dump = "photo,image,x,y,width,height,score,outcome\n";
      nlohmann::json j = evalAnnotated(*a, detectors, dump);
      if (!a->dump.empty()) writeOutput(a->dump, dump);
      j["pipeline"] = a->pipeline;
      j["annotated"] = a->annotated;
      j["detector_type"] = spec.type;
      if (!json_path.empty()) writeOutput(json_path, j.dump(2) + "\n");
      return;
    }
    std::string dump =
        "frame,timestamp_s,x,y,width,height,score,outcome,gt_distance_m,distance_m,z_m\n";
    const auto scorers = evalSequence(*a, detectors, dump);
    if (!a->dump.empty()) writeOutput(a->dump, dump);
    nlohmann::json j = toJson(scorers[0].score());
    j["pipeline"] = a->pipeline;
    j["sequence"] = a->sequence;
    j["detector_type"] = spec.type;
    j["no_robots"] = a->no_robots;
    for (std::size_t d = 1; d < detectors.size(); ++d)
      j[detectors[d].first] = toJson(scorers[d].score());
    if (!json_path.empty()) writeOutput(json_path, j.dump(2) + "\n");
    if (json_path == "-") return;
    for (std::size_t d = 0; d < detectors.size(); ++d)
      printText(detectors[d].first, scorers[d].score());
  });
}

}  // namespace mapfuse::cli
