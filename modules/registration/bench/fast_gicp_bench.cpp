// Google Benchmark micro-benchmarks of fast_gicp's kernels on frame-000100 -> frame-000105 of
// 7-Scenes redkitchen (MAPFUSE_DATA, default ../shared/data). One thread unless stated.
#include <cstdio>
#include <cstdlib>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>

#include "fast_gicp_kernels.hpp"
#include "grid_cloud.hpp"
#include "mapfuse/registration/builtins.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"

namespace {

using namespace mapfuse;
using namespace mapfuse::registration;
namespace detail = mapfuse::registration::detail;

std::string dataDir() {
  const char* env = std::getenv("MAPFUSE_DATA");
  return std::string(env && *env ? env : MAPFUSE_DEFAULT_DATA_DIR) + "/7scenes-redkitchen/";
}

/// Depth (and colour, RGB) of one 7-Scenes frame.
Frame loadDepth(int index) {
  const std::string dir = dataDir();
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06d.depth.png", index);
  const cv::Mat mm = cv::imread(dir + name, cv::IMREAD_UNCHANGED);
  Frame f;
  f.intrinsics.fx = f.intrinsics.fy = 585.0;
  f.intrinsics.cx = 320.0;
  f.intrinsics.cy = 240.0;
  if (mm.empty()) return f;
  f.depth = DepthImage(mm.cols, mm.rows);
  for (int v = 0; v < mm.rows; ++v)
    for (int u = 0; u < mm.cols; ++u) {
      const auto d = mm.at<std::uint16_t>(v, u);
      f.depth.at(u, v) = (d == 0 || d == 65535) ? 0.f : d * 1e-3f;
    }
  std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", index);
  const cv::Mat bgr = cv::imread(dir + name, cv::IMREAD_COLOR);
  if (bgr.empty()) return f;
  f.color = ColorImage(bgr.cols, bgr.rows);
  for (int v = 0; v < bgr.rows; ++v)
    for (int u = 0; u < bgr.cols; ++u)
      for (int c = 0; c < 3; ++c) f.color.at(u, v, c) = bgr.at<cv::Vec3b>(v, u)[2 - c];
  return f;
}

struct Pair {
  Frame target = loadDepth(100), source = loadDepth(105);
  detail::GridCloud t, s;
  Pair() {
    t = detail::voxelizeDepth(target.depth, target.intrinsics, DepthCloudParams{});
    s = detail::voxelizeDepth(source.depth, source.intrinsics, DepthCloudParams{});
    detail::computeGridCovariances(t, 2, 3.0f, 1e-3f);
    detail::computeGridCovariances(s, 2, 3.0f, 1e-3f);
  }
};

const Pair& pair() {
  static const Pair p;  // benchmark fixture data, read once
  return p;
}

bool haveData(benchmark::State& state) {
  if (!pair().target.depth.empty()) return true;
  state.SkipWithError("7scenes-redkitchen not found (set MAPFUSE_DATA)");
  return false;
}

void BM_VoxelizeDepth(benchmark::State& state) {
  if (!haveData(state)) return;
  for (auto _ : state)
    benchmark::DoNotOptimize(
        detail::voxelizeDepth(pair().target.depth, pair().target.intrinsics, DepthCloudParams{}));
  state.counters["points"] = static_cast<double>(pair().t.points.size());
}
BENCHMARK(BM_VoxelizeDepth)->Unit(benchmark::kMillisecond);

void BM_GridCovariances(benchmark::State& state) {
  if (!haveData(state)) return;
  detail::GridCloud c = pair().t;
  for (auto _ : state) {
    detail::computeGridCovariances(c, static_cast<int>(state.range(0)), 3.0f, 1e-3f);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_GridCovariances)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_ProjectiveAssociation(benchmark::State& state) {
  if (!haveData(state)) return;
  const auto& t = pair().t;
  const auto& s = pair().s;
  const int window = static_cast<int>(state.range(0));
  for (auto _ : state) {
    std::size_t found = 0;
    for (const auto& p : s.points) {
      float d2;
      found += detail::associateProjective(t, p, window, 0.01f, d2) >= 0;
    }
    benchmark::DoNotOptimize(found);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.points.size()));
}
BENCHMARK(BM_ProjectiveAssociation)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

void BM_LinearizeGicp(benchmark::State& state) {
  if (!haveData(state)) return;
  detail::LinearizeOptions o;
  o.source_step = static_cast<int>(state.range(0));
  o.threads = static_cast<int>(state.range(1));
  for (auto _ : state)
    benchmark::DoNotOptimize(
        detail::linearizeGicp(pair().t, pair().s, Eigen::Isometry3d::Identity(), o));
}
BENCHMARK(BM_LinearizeGicp)
    ->Args({1, 1})
    ->Args({4, 1})
    ->Args({1, 2})
    ->Unit(benchmark::kMicrosecond);

void BM_FastGicpPrepare(benchmark::State& state) {
  if (!haveData(state)) return;
  const FastGicpRefiner refiner(FastGicpParams{});
  for (auto _ : state) benchmark::DoNotOptimize(refiner.prepare(pair().target));
}
BENCHMARK(BM_FastGicpPrepare)->Unit(benchmark::kMillisecond);

void BM_FastGicpRefinePrepared(benchmark::State& state) {
  if (!haveData(state)) return;
  const FastGicpRefiner refiner(FastGicpParams{});
  const RefinerFrame t = refiner.prepare(pair().target), s = refiner.prepare(pair().source);
  for (auto _ : state)
    benchmark::DoNotOptimize(refiner.refine(t, s, Eigen::Isometry3d::Identity()).T_target_source);
}
BENCHMARK(BM_FastGicpRefinePrepared)->Unit(benchmark::kMillisecond);

void BM_FastGicpFromDepth(benchmark::State& state) {
  if (!haveData(state)) return;
  FastGicpParams p;
  p.threads = static_cast<int>(state.range(0));
  const FastGicpRefiner refiner(p);
  int iterations = 0;
  for (auto _ : state) {
    const RegistrationResult r =
        refiner.refine(pair().target, pair().source, Eigen::Isometry3d::Identity());
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.T_target_source);
  }
  state.counters["gn_iterations"] = iterations;
}
BENCHMARK(BM_FastGicpFromDepth)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

/// The per-frame SLAM front-end against a cached keyframe: features + matching + RANSAC of the
/// new frame (keypoint plugin by index: akaze, orb, sift), then fast_gicp prepared + refined.
void BM_FrontEndPerFrame(benchmark::State& state) {
  if (!haveData(state)) return;
  PluginRegistry registry;
  registerBuiltins(registry);
  const auto types = registry.of<KeypointRegistration>().types();
  const auto reg =
      registry.of<KeypointRegistration>().create(types[static_cast<std::size_t>(state.range(0))]);
  const FastGicpRefiner refiner(FastGicpParams{});
  const FeatureSet kf = reg->extract(pair().target);
  const RefinerFrame kf_cloud = refiner.prepare(pair().target);
  double features = 0, matching = 0, ransac = 0, refine = 0;
  for (auto _ : state) {
    const RegistrationResult k = reg->match(kf, reg->extract(pair().source));
    const RegistrationResult r =
        refiner.refine(kf_cloud, refiner.prepare(pair().source),
                       k.ok() ? k.T_target_source : Eigen::Isometry3d::Identity());
    features += k.time.features_ms;
    matching += k.time.matching_ms;
    ransac += k.time.ransac_ms;
    refine += r.time.total_ms();
  }
  state.SetLabel(types[static_cast<std::size_t>(state.range(0))]);
  const double n = static_cast<double>(state.iterations());
  state.counters["features_ms"] = features / n;
  state.counters["matching_ms"] = matching / n;
  state.counters["ransac_ms"] = ransac / n;
  state.counters["refine_ms"] = refine / n;
}
BENCHMARK(BM_FrontEndPerFrame)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
