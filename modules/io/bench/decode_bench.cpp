// Decode cost per frame of the dataset grabbers (the 1000-frame 7-Scenes replay budget is 30 s
// end to end, so decoding must stay a small part of ~30 ms per frame). Compares our depth
// conversion with OpenCV's convertTo, and the whole grab() with the two imreads alone.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/seven_scenes.hpp"

namespace {

namespace fs = std::filesystem;

fs::path sevenScenes() {
  const char* env = std::getenv("MAPFUSE_DATA");
  return fs::path(env && *env ? env : MAPFUSE_DEFAULT_DATA_DIR) / "7scenes-redkitchen";
}

bool haveData(benchmark::State& state) {
  if (fs::exists(sevenScenes() / "frame-000000.depth.png")) return true;
  state.SkipWithError("7scenes-redkitchen not found (set MAPFUSE_DATA)");
  return false;
}

void BM_DepthDecode_mapfuse(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto path = (sevenScenes() / "frame-000000.depth.png").string();
  for (auto _ : state) benchmark::DoNotOptimize(mapfuse::io::readDepthImage(path, 1000.0));
}
BENCHMARK(BM_DepthDecode_mapfuse)->Unit(benchmark::kMillisecond);

void BM_DepthDecode_mapfuseReusedDecoder(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto path = (sevenScenes() / "frame-000000.depth.png").string();
  mapfuse::io::ImageDecoder decoder;
  for (auto _ : state) benchmark::DoNotOptimize(decoder.readDepth(path, 1000.0));
}
BENCHMARK(BM_DepthDecode_mapfuseReusedDecoder)->Unit(benchmark::kMillisecond);

void BM_DepthDecode_opencvImreadConvertTo(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto path = (sevenScenes() / "frame-000000.depth.png").string();
  for (auto _ : state) {
    cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED), m;
    raw.convertTo(m, CV_32F, 1.0 / 1000.0);
    benchmark::DoNotOptimize(m.data);
  }
}
BENCHMARK(BM_DepthDecode_opencvImreadConvertTo)->Unit(benchmark::kMillisecond);

void BM_ColorDecode_mapfuse(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto path = (sevenScenes() / "frame-000000.color.jpg").string();
  for (auto _ : state) benchmark::DoNotOptimize(mapfuse::io::readColorImage(path));
}
BENCHMARK(BM_ColorDecode_mapfuse)->Unit(benchmark::kMillisecond);

void BM_ColorDecode_opencvImread(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto path = (sevenScenes() / "frame-000000.color.jpg").string();
  for (auto _ : state) benchmark::DoNotOptimize(cv::imread(path, cv::IMREAD_COLOR).data);
}
BENCHMARK(BM_ColorDecode_opencvImread)->Unit(benchmark::kMillisecond);

/// A whole grab() (colour + depth + pose file), cycling through the first 100 frames.
void BM_SevenScenesGrab(benchmark::State& state) {
  if (!haveData(state)) return;
  mapfuse::io::SevenScenesParams p;
  p.path = sevenScenes().string();
  p.range.last = 99;
  auto g = std::make_unique<mapfuse::io::SevenScenesGrabber>(p);
  for (auto _ : state) {
    auto r = g->grab();
    if (r.status == mapfuse::GrabResult::Status::kEnd) {
      state.PauseTiming();
      g = std::make_unique<mapfuse::io::SevenScenesGrabber>(p);
      state.ResumeTiming();
      r = g->grab();
    }
    benchmark::DoNotOptimize(r.frame.depth.data());
  }
}
// Process CPU time: OpenCV may use worker threads, and page faults count too.
BENCHMARK(BM_SevenScenesGrab)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
