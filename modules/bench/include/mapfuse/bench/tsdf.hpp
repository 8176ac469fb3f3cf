#pragma once
// `mapfuse bench tsdf`: the TSDF mapper beside Open3D's ScalableTSDFVolume (when built) on the
// same 7-Scenes frames at their ground-truth poses, one thread each, ratios from one run. Engines
// run one after the other, each over a fresh read of the frames, so the peak RSS after the
// mapfuse engine is its own (plus the program's baseline). Timed: integration of one frame
// (Mapper::integrate on the decoded frame; Open3D's Integrate on an RGBDImage already built from
// the same buffers) and the final mesh extraction. Decoding the images is never timed.
#include <string>
#include <vector>

#include "mapfuse/bench/report.hpp"
#include "mapfuse/mapping/tsdf_mapper.hpp"

namespace mapfuse::bench {

struct TsdfBenchOptions {
  std::string sequence;
  int first = 0;       ///< first frame number
  int last = -1;       ///< last frame number (-1: to the end)
  bool quiet = false;  ///< no progress and notes (the JSON goes to stdout)
  int stride = 1;
  mapping::TsdfMapperParams tsdf;
  std::vector<std::string> engines{"mapfuse", "open3d"};
  std::string mesh_path;  ///< mapfuse's mesh, when given
  bool compare = true;    ///< score mapfuse's mesh against Open3D's
};

BenchReport runTsdfBench(const TsdfBenchOptions& o);

}  // namespace mapfuse::bench
