#pragma once
// `mapfuse bench frontend`: the single-robot SLAM front-end (keypoints -> RANSAC -> refiner ->
// keyframe graph) frame by frame, side by side with Open3D's RGB-D odometry on the same frames,
// with per-stage medians / 95th percentiles, the ratio, and the ATE of both (docs/slam.md,
// "Frontend benchmark"). With a pipeline the SLAM stack is built exactly as `mapfuse run` builds
// it. The program's registry is used when it has the stages, else the modules' built-ins.
#include <string>
#include <vector>

#include "mapfuse/bench/report.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse::bench {

struct FrontendBenchOptions {
  std::string pipeline;  ///< YAML with robots[0].grabber and optional slam: {...} stages
  std::string sequence;  ///< 7-Scenes folder (when no pipeline)
  int first = 0;
  int frames = 300;
  std::string keypoints = "{type: orb, params: {max_features: 600}}";
  std::string refiner = "fast_gicp";
  std::string optimizer = "ceres";
  std::string builder = "keyframe_graph";
  bool open3d = true;
  int open3d_threads = 1;
  double open3d_depth_max_m = -1.0;  ///< < 0: the refiner's max_depth_m, else Open3D's 4 m
  bool fixed_malloc = true;
  std::string out;  ///< folder for trajectory_mapfuse.txt / trajectory_open3d.txt ("" = none)
  int progress_every = 0;
};

BenchReport runFrontendBench(const FrontendBenchOptions& o, PluginRegistry& program_registry);

}  // namespace mapfuse::bench
