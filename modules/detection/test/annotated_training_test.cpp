// A detector trained only from annotated photo folders (docs/detection.md, "Annotated folders
// from the simulator"), short version of the full training: a stretch of a training scene is
// rendered, exported as a YOLO folder, read back as annotations (no visibility.txt from here on),
// a small cascade and its histogram template are trained from them, and the detector must find
// the robots of a scene it never saw (the lab, frames held out from everything). Needs a display
// (ctest runs under xvfb-run); skips with the reason otherwise. The full training and its figures
// are in docs/detection.md.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "mapfuse/detection/annotation_export.hpp"
#include "mapfuse/detection/cascade_trainer.hpp"
#include "mapfuse/detection/detection_eval.hpp"
#include "mapfuse/detection/grey_histogram.hpp"
#include "mapfuse/detection/haar_histogram.hpp"
#include "mapfuse/detection/training_data.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/sim/scene.hpp"
#include "mapfuse/sim/simulator.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::detection {
namespace {

namespace fs = std::filesystem;

void render(const std::string& scene_file, const std::vector<std::string>& sets, int first,
            int last, int stride, const fs::path& out) {
  const sim::Scene scene =
      sim::loadScene((test::sourceDir() / "resources/sim" / scene_file).string(), sets);
  sim::SimulateOptions opt;
  opt.out_dir = out.string();
  opt.first_frame = first;
  opt.frames = last;
  opt.stride = stride;
  opt.top_view = false;
  opt.progress = false;
  sim::simulate(scene, opt);
}

TEST(AnnotatedTraining, CascadeFromExportedAnnotationsFindsRobotsOfAnUnseenScene) {
  if (const std::string why = render::offscreenUnavailableReason(); !why.empty())
    GTEST_SKIP() << "rendering needs a display (" << why << ")";
  test::TempDir dir;
  // Training: the office (three robots) at a seed the shipped detector's evaluation does not use.
  render("three_robots_office.yaml", {"seed=21"}, 0, 1200, 12, dir / "office_s21");
  AnnotationExportParams ex;
  ex.format = AnnotationFormat::kYolo;
  const AnnotationExportSummary s =
      exportAnnotations({(dir / "office_s21").string()}, (dir / "yolo").string(), ex);
  std::printf("exported %zu photos, %zu boxes, %zu without robots, %zu left out\n", s.photos,
              s.boxes, s.negatives, s.skipped_partial);
  ASSERT_GT(s.boxes, 40u);

  TrainingDataParams tp;
  tp.augmentations = 4;
  TrainingData data;
  addAnnotatedImages(readAnnotations(s.annotations), tp, data);
  CascadeTrainerParams cp;
  cp.stages = 8;
  cp.features_per_stage = 800;
  cp.max_weak_per_stage = 30;
  const CascadeModel model = trainCascade(data.set, cp, {});
  const std::string xml = (dir / "small_haar.xml").string();
  writeCascadeXml(model, xml, cp);
  saveHistogramTemplate(buildHistogramTemplate(data.crops, data.crop_robot_ids, 32, 0.6, 0.98),
                        (dir / "small_haar_histogram.yaml").string());

  // Held out: the lab (other room, textures, robot colours), both robots.
  render("two_robots_lab.yaml", {}, 880, 1072, 8, dir / "lab");
  HaarHistogramParams hp;
  hp.cascade_path = xml;
  const HaarHistogramDetector detector(hp);
  DetectionScorer score{DetectionEvalOptions{}};
  const sim::Scene lab =
      sim::loadScene((test::sourceDir() / "resources/sim/two_robots_lab.yaml").string());
  for (const std::string& robot : findRobotFolders((dir / "lab").string())) {
    std::map<long long, std::vector<VisibilityRecord>> seen;
    for (const auto& r : readVisibility((fs::path(robot) / "visibility.txt").string()))
      seen[std::llround(r.timestamp_s * 1e6)].push_back(r);
    for (const auto& f : listSimFrames(robot)) {
      Frame frame;
      frame.intrinsics = lab.camera.intrinsics();
      frame.color = io::readColorImage(f.rgb);
      frame.depth = io::readDepthImage(f.depth, io::kTumDepthUnitsPerMetre);
      score.add(seen[std::llround(f.timestamp_s * 1e6)], detector.detect(frame));
    }
  }
  const DetectionScore& r = score.score();
  std::printf("%zu stages; lab 880-1072/8: precision %.3f (%zu TP, %zu FP), recall %.3f of %zu\n",
              model.stages.size(), r.precision(), r.tp, r.fp, r.recall(), r.targets);
  // Measured: 91 boxes exported (137 photos), 8 stages; on the lab stretch precision 1.000
  // (38 TP, 0 FP), recall 1.000 of 38. The targets (precision 0.95, recall 0.85), less a
  // little for a cascade this small: 4 false positives or 6 misses fail.
  ASSERT_GE(r.targets, 30u);
  EXPECT_GE(r.precision(), 0.9);
  EXPECT_GE(r.recall(), 0.85);
}

}  // namespace
}  // namespace mapfuse::detection
