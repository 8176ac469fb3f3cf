#pragma once
// `mapfuse bench gicp`: fast_gicp against PCL's GICP/ICP and Open3D's GICP (when built). Pair
// mode (source and target): time, transform and its difference to PCL's and to the ground truth
// beside the depth images; sequence mode: every stride-th frame of a 7-Scenes folder against the
// frame `gap` later, failure rates and errors against the ground truth per gap.
#include <string>
#include <vector>

#include "mapfuse/bench/report.hpp"

namespace mapfuse::bench {

struct GicpBenchOptions {
  std::string source, target;
  std::vector<double> intrinsics{585.0, 585.0, 320.0, 240.0};  // 7-Scenes
  double depth_scale = 1000.0;
  double voxel_m = 0.02;
  int threads = 1;
  int repetitions = 15;
  std::vector<std::string> engines{"fast_gicp", "pcl_gicp", "open3d_gicp"};
  // --sequence mode: every stride-th frame i of a 7-Scenes-style folder against i + gap.
  std::string sequence;
  std::vector<int> gaps{1, 5};
  int stride = 1;
  int first = 0;  ///< --sequence: the first frame number
  int last = -1;  ///< --sequence: the last frame number (-1: to the end of the folder)
  double max_translation_error_m = 0.05;
  double max_rotation_error_deg = 2.0;
};

BenchReport runGicpBench(const GicpBenchOptions& o);

}  // namespace mapfuse::bench
