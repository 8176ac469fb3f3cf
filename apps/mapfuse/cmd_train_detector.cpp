// `mapfuse train-detector`: trains the robot cascade (paper §III.B) from simulator output,
// annotated photos and robot-free images, writes the OpenCV cascade XML and the grey-histogram
// template beside it. `mapfuse train-detector export` writes simulator output as annotated
// photo folders (opencv_annotation or YOLO), the form a real robot's photos come in.
#include <chrono>
#include <iostream>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/detection/annotation_export.hpp"
#include "mapfuse/detection/cascade_trainer.hpp"
#include "mapfuse/detection/grey_histogram.hpp"
#include "mapfuse/detection/training_data.hpp"

namespace mapfuse::cli {

namespace {
struct TrainArgs {
  std::vector<std::string> positives, annotated, negatives;
  std::string out;
  int negative_stride = 5;
  FrameRangeOption negatives_range;  ///< --negative-first / --negative-frames
  detection::CascadeTrainerParams trainer;
  detection::TrainingDataParams data;
  int histogram_bins = 32;
  double histogram_central = 0.6;
};

struct ExportArgs {
  std::vector<std::string> sim_dirs;
  std::string out, format = "yolo";
  detection::AnnotationExportParams params;
};

void add_export_command(CLI::App& parent) {
  auto* cmd = parent.add_subcommand(
      "export",
      "Write simulator output as an annotated photo folder (YOLO labels or an opencv_annotation "
      "file) for --annotated");
  auto a = std::make_shared<ExportArgs>();
  cmd->add_option("sim_dirs", a->sim_dirs,
                  "Simulator output folders (or robot folders) with visibility.txt")
      ->required();
  cmd->add_option("--out,-o", a->out, "Folder to create (must not exist)")->required();
  cmd->add_option("--format", a->format, "yolo or opencv")->capture_default_str();
  cmd->add_option("--min-visible", a->params.min_visible_fraction,
                  "A robot less visible than this makes its frame ambiguous: left out")
      ->capture_default_str();
  cmd->add_option("--negative-stride", a->params.negative_frame_stride,
                  "Write every n-th robot-free frame as a photo without robots")
      ->capture_default_str();
  cmd->add_option("--stride", a->params.stride, "Consider every n-th frame")->capture_default_str();
  cmd->add_flag("--depth", a->params.depth,
                "Also write <photo>.depth.png (16-bit millimetres) beside each photo, for "
                "eval detection's size check and positions");
  cmd->callback([a] {
    a->params.format = detection::parseAnnotationFormat(a->format);
    const auto s = detection::exportAnnotations(a->sim_dirs, a->out, a->params);
    std::cout << "exported " << s.photos << " photos (" << s.boxes << " robot boxes, "
              << s.negatives << " without robots; " << s.skipped_partial
              << " frames with a partly visible robot left out) from " << s.robot_folders
              << " robot folders; train with --annotated " << s.annotations << "\n";
  });
}
}  // namespace

void add_train_detector_command(CLI::App& app, Context& /*ctx*/) {
  auto* cmd = app.add_subcommand(
      "train-detector",
      "Train the Haar cascade and grey-histogram template of the haar_histogram detector");
  auto a = std::make_shared<TrainArgs>();
  cmd->add_option("--positives", a->positives,
                  "Simulator output folders (or robot folders) with visibility.txt: robots in "
                  "view give positives, robot-free frames negatives");
  cmd->add_option("--annotated", a->annotated,
                  "Annotated photos of the robot: an opencv_annotation file ('image n x y w h "
                  "...' per line) or a YOLO folder (image + .txt 'class cx cy w h' normalised)");
  cmd->add_option("--negatives", a->negatives,
                  "Folders of robot-free images (.png/.jpg, e.g. a 7-Scenes sequence)");
  cmd->add_option("--negative-stride", a->negative_stride, "Use every n-th image of --negatives");
  a->negatives_range.add(*cmd, /*old_last=*/true, "negative-", "First image index of --negatives",
                         "How many images of --negatives from --negative-first (0: all)");
  cmd->add_option("--output,-o", a->out,
                  "Cascade XML to write; the template goes to <name>_histogram.yaml");
  addDeprecatedAlias(*cmd, "--out", "--output", a->out);
  auto& t = a->trainer;
  cmd->add_option("--window-width", t.window_width, "Detection window width, px");
  cmd->add_option("--window-height", t.window_height, "Detection window height, px");
  cmd->add_option("--stages", t.stages, "Maximum number of stages");
  cmd->add_option("--min-hit-rate", t.min_hit_rate, "Per-stage hit rate on the positives");
  cmd->add_option("--max-false-alarm", t.max_false_alarm, "Per-stage false-alarm rate");
  cmd->add_option("--max-weak", t.max_weak_per_stage, "Stumps per stage at most");
  cmd->add_option("--features-per-stage", t.features_per_stage, "Features sampled per stage");
  cmd->add_option("--negatives-per-positive", t.negatives_per_positive,
                  "Mined negatives per positive");
  cmd->add_option("--seed", t.seed, "Random seed (sampling, augmentation)");
  auto& d = a->data;
  cmd->add_option("--min-visible", d.min_visible_fraction,
                  "Smallest visible fraction of a positive");
  cmd->add_option("--augmentations", d.augmentations, "Jittered copies per positive");
  cmd->add_option("--histogram-bins", a->histogram_bins, "Bins of the grey-histogram template");
  add_export_command(*cmd);
  cmd->callback([a, cmd] {
    if (cmd->get_subcommand("export")->parsed()) return;
    if (a->out.empty()) throw ConfigError("train-detector: --output FILE.xml is required");
    const auto start = std::chrono::steady_clock::now();
    auto& log = logger();
    a->data.window_width = a->trainer.window_width;
    a->data.window_height = a->trainer.window_height;
    a->data.seed = a->trainer.seed;
    if (a->out.size() < 5 || a->out.substr(a->out.size() - 4) != ".xml")
      throw ConfigError("--output must name a .xml file, got '" + a->out + "'");
    detection::TrainingData data;
    if (a->positives.empty() && a->annotated.empty())
      throw ConfigError("train-detector: give --positives (simulator folders) or --annotated");
    detection::addSimulatedSequences(a->positives, a->data, data);
    for (const auto& path : a->annotated)
      detection::addAnnotatedImages(detection::readAnnotations(path), a->data, data);
    for (const auto& n : a->negatives)
      detection::addNegativeImages(n, a->negative_stride, a->negatives_range.first,
                                   a->negatives_range.last(a->negative_stride), data);
    log.info("train-detector: {} sim frames, {} robot boxes -> {} positives, {} negative images",
             data.sim_frames, data.positive_boxes, data.set.positives.size(), data.negative_images);
    if (data.set.positives.empty())
      throw InputError(
          "train-detector: no robot in view with enough visible in --positives / --annotated");
    const auto model = detection::trainCascade(data.set, a->trainer,
                                               [&](const std::string& s) { log.info("{}", s); });
    detection::writeCascadeXml(model, a->out, a->trainer);
    const auto tmpl = detection::buildHistogramTemplate(
        data.crops, data.crop_robot_ids, a->histogram_bins, a->histogram_central, 0.98);
    const std::string tpath = a->out.substr(0, a->out.size() - 4) + "_histogram.yaml";
    detection::saveHistogramTemplate(tmpl, tpath);
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "trained " << model.stages.size() << " stages, " << model.features.size()
              << " features -> " << a->out << " and " << tpath << " in " << s << " s\n";
  });
}

}  // namespace mapfuse::cli
