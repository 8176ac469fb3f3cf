#pragma once
// Test fixtures of the keyframe graph builder: the builder with its stages made from the
// registries (as a pipeline would), 7-Scenes frames read through io's `seven_scenes` grabber, and
// the ATE of a builder's trajectory against the frames' ground truth.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/registration/builtins.hpp"

#if defined(MAPFUSE_GRAPH_TESTS_WITH_IO)
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/io/grabber.hpp"
#endif
#if __has_include("mapfuse/eval/trajectory_eval.hpp")
#include "mapfuse/eval/trajectory_eval.hpp"
#define MAPFUSE_GRAPH_TESTS_WITH_EVAL 1
#endif

namespace mapfuse::test {

template <class I>
std::unique_ptr<I> createStage(PluginRegistry& registry, const std::string& yaml) {
  const Config cfg = Config::fromString(yaml, "<test>");
  return registry.of<I>().create(cfg, parseStageSpec(cfg, cfg.root(), "stage"));
}

/// The front-end the kitchen figures are measured with: ORB (600 features), fast_gicp on 3 cm
/// voxels of every third pixel (6 ms a frame), ceres.
struct SlamStages {
  std::string keypoints = "{type: orb, params: {max_features: 600}}";
  std::string refiner = "{type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}";
  std::string optimizer = "{type: ceres}";
  std::string builder = "{type: keyframe_graph}";
};

inline std::unique_ptr<GraphBuilder> makeBuilder(PluginRegistry& registry,
                                                 const SlamStages& stages = {}) {
  if (!registry.of<GraphBuilder>().has("keyframe_graph")) {
    registration::registerBuiltins(registry);
    graph::registerBuiltins(registry);
  }
  auto builder = createStage<GraphBuilder>(registry, stages.builder);
  builder->setStages(createStage<KeypointRegistration>(registry, stages.keypoints),
                     createStage<Refiner>(registry, stages.refiner),
                     createStage<graph::Optimizer>(registry, stages.optimizer));
  return builder;
}

#if defined(MAPFUSE_GRAPH_TESTS_WITH_IO)
/// Frames first..last of a 7-Scenes folder, through the `seven_scenes` grabber.
inline std::vector<Frame> loadSevenScenesFrames(const std::string& dir, int first, int last) {
  PluginRegistry registry;
  io::registerBuiltins(registry);
  auto grabber = createStage<Grabber>(registry, "{type: seven_scenes, params: {path: '" + dir +
                                                    "', first: " + std::to_string(first) +
                                                    ", last: " + std::to_string(last) + "}}");
  std::vector<Frame> frames;
  for (;;) {
    GrabResult g = grabber->grab();
    if (g.status == GrabResult::Status::kEnd) break;
    if (g.status == GrabResult::Status::kOk) frames.push_back(std::move(g.frame));
  }
  return frames;
}
#endif

/// Counters and stage medians, for the figures quoted in comments and reports.
inline void printStats(const SlamStats& s) {
  std::printf(
      "frames %zu tracked %zu keyframes %zu loops %zu/%zu (removed %zu) failures %zu "
      "relocalised %zu lost %zu skipped %zu optimizations %zu\n",
      s.frames, s.tracked, s.keyframes, s.loop_closures_accepted, s.loop_closures_proposed,
      s.loop_closures_removed, s.tracking_failures, s.relocalisations, s.lost, s.skipped,
      s.optimizations);
  for (const auto& [name, t] : s.times.all())
    std::printf("  %-12s n %4zu median %7.2f ms  p95 %7.2f ms  total %8.1f ms\n", name.c_str(),
                t.count(), t.median(), t.percentile(95), t.total());
  for (const auto& [reason, n] : s.reasons) std::printf("  reason '%s': %zu\n", reason.c_str(), n);
}

inline Trajectory groundTruth(const std::vector<Frame>& frames) {
  Trajectory gt;
  for (const Frame& f : frames)
    if (f.T_world_camera_gt) gt.push_back({f.timestamp_s, *f.T_world_camera_gt});
  return gt;
}

}  // namespace mapfuse::test
