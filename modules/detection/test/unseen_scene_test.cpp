// issue 7's targets on a scene never used in training (resources/sim/two_robots_lab.yaml): renders
// a short stretch of it (frames 880-1072 every 4th, both robots: 96 frames, 78 targets 0.8-4 m
// away, 22 / 35 / 21 per band) and runs the default haar_histogram detector on it. Needs a display
// (run under `xvfb-run -a`; ctest does); skips with the reason otherwise. docs/detection.md,
// "Unseen scene", has the numbers on the whole scene.
#include <cmath>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "mapfuse/core/stats.hpp"
#include "mapfuse/detection/detection_eval.hpp"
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

struct Scores {
  DetectionScore with_histogram, without_histogram;
};

/// Renders the stretch once and scores the detector with and without the histogram check.
Scores scoreLabStretch() {
  const sim::Scene scene =
      sim::loadScene((test::sourceDir() / "resources/sim/two_robots_lab.yaml").string());
  test::TempDir dir;
  sim::SimulateOptions opt;
  opt.out_dir = dir.path().string();
  opt.first_frame = 880;
  opt.frames = 1072;
  opt.stride = 4;
  opt.top_view = false;
  opt.progress = false;
  sim::simulate(scene, opt);

  HaarHistogramParams with;
  HaarHistogramParams without = with;
  without.verify_histogram = false;
  const HaarHistogramDetector det_with(with), det_without(without);
  DetectionScorer score_with{DetectionEvalOptions{}}, score_without{DetectionEvalOptions{}};
  const Intrinsics k = scene.camera.intrinsics();
  for (const std::string& robot : findRobotFolders(dir.path().string())) {
    std::map<long long, std::vector<VisibilityRecord>> seen;
    for (const auto& r : readVisibility((fs::path(robot) / "visibility.txt").string()))
      seen[std::llround(r.timestamp_s * 1e6)].push_back(r);
    for (const auto& f : listSimFrames(robot)) {
      Frame frame;
      frame.intrinsics = k;
      frame.timestamp_s = f.timestamp_s;
      frame.color = io::readColorImage(f.rgb);
      frame.depth = io::readDepthImage(f.depth, io::kTumDepthUnitsPerMetre);
      const auto& records = seen[std::llround(f.timestamp_s * 1e6)];
      score_with.add(records, det_with.detect(frame));
      score_without.add(records, det_without.detect(frame));
    }
  }
  return {score_with.score(), score_without.score()};
}

TEST(UnseenScene, LabMeetsTheIssue7Targets) {
  if (const std::string why = render::offscreenUnavailableReason(); !why.empty())
    GTEST_SKIP() << "rendering needs a display (" << why << ")";
  const Scores s = scoreLabStretch();
  const DetectionScore& w = s.with_histogram;
  const DetectionScore& wo = s.without_histogram;
  std::printf(
      "lab 880-1072/4: precision %.3f (%zu TP, %zu FP), recall %.3f of %zu, median error "
      "%.3f m; without histogram %.3f (%zu FP) / %.3f\n",
      w.precision(), w.tp, w.fp, w.recall(), w.targets, median(w.position_errors_m), wo.precision(),
      wo.fp, wo.recall());
  ASSERT_EQ(w.frames, 96u);
  ASSERT_GE(w.targets, 70u);  // 78 when measured: the stretch still shows the robots
  // Targets: precision >= 0.95, recall >= 0.85, median error of the body centre <= 0.10 m.
  // Measured on this stretch (2026-12-13): precision 1.000 (76 TP, 0 FP), recall 0.974, median
  // error 0.051 m (whole scene: 0.996, 0.942, 0.049-0.052 m). Recall and error are asserted
  // tighter than the targets (recall 0.90: 5 misses more than measured; error 0.08 m), so a
  // regression shows before the targets are lost.
  EXPECT_GE(w.precision(), 0.95) << w.tp << " TP, " << w.fp << " FP";
  EXPECT_GE(w.recall(), 0.90) << w.tp << " of " << w.targets;
  EXPECT_LE(median(w.position_errors_m), 0.08);
  // Without the histogram check the cascade keeps at least as many false positives (1 here; on
  // the whole scene 24 against 1).
  EXPECT_LE(w.fp, wo.fp);
}

}  // namespace
}  // namespace mapfuse::detection
