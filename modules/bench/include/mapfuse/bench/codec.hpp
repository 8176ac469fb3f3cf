#pragma once
// `mapfuse bench codec`: bytes and encode/decode time per frame of the keyframe codec's depth
// and colour codecs, side by side with what a user would otherwise pick (OpenCV's imencode PNG /
// JPEG, zstd of the raw depth) as ratios, and whole keyframes of every codec profile. The
// sequence is a 7-Scenes folder or a TUM-layout folder (the simulator writes those). Times are
// CPU time of the process (wall time too); the check that depth came back exact is not timed,
// nor the colour's PSNR against the input. `kinds` selects the rows (depth, colour, frame).
#include <string>
#include <vector>

#include <algorithm>
#include "mapfuse/bench/report.hpp"

namespace mapfuse::bench {

struct CodecBenchOptions {
  std::string sequence;
  int frames = 40;
  int stride = 25;
  double units_per_metre = 5000.0;  ///< what the pipeline uses (KeyframeCodecOptions default)
  std::vector<int> jpeg_qualities{90, 80, 70};
  std::vector<std::string> kinds{"depth", "colour", "frame"};  ///< which rows to measure
  bool wants(const char* kind) const {
    return std::find(kinds.begin(), kinds.end(), kind) != kinds.end();
  }
};

BenchReport runCodecBench(const CodecBenchOptions& a);

}  // namespace mapfuse::bench
