// integrate() on one 640x480 frame (a real 7-Scenes frame when the shared data is present, else a
// synthetic slanted plane), beside pcl::VoxelGrid on the same world points, and the open-addressing
// table against std::unordered_map on the same keys.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unordered_map>

#include <benchmark/benchmark.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bench_input.hpp"
#include "mapfuse/mapping/voxel_mapper.hpp"
#include "voxel_table.hpp"

namespace {

using mapfuse::bench::input;
using mapfuse::bench::Input;

void BM_VoxelIntegrate(benchmark::State& state) {
  const Input& in = input();
  mapfuse::mapping::VoxelMapperParams p;
  p.leaf_size_m = state.range(0) / 1000.0;
  for (auto _ : state) {
    state.PauseTiming();
    mapfuse::mapping::VoxelMapper mapper(p);
    state.ResumeTiming();
    mapper.integrate(in.frame, in.T_world_camera);
    benchmark::DoNotOptimize(mapper.stats().cells);
  }
  state.SetLabel(in.name);
}
BENCHMARK(BM_VoxelIntegrate)->Arg(10)->Arg(20)->Arg(50)->Unit(benchmark::kMillisecond);

// The same frame into a map that already holds it (the steady state of a long replay).
void BM_VoxelIntegrateWarm(benchmark::State& state) {
  const Input& in = input();
  mapfuse::mapping::VoxelMapper mapper(mapfuse::mapping::VoxelMapperParams{});
  mapper.integrate(in.frame, in.T_world_camera);
  for (auto _ : state) mapper.integrate(in.frame, in.T_world_camera);
  state.counters["cells"] = static_cast<double>(mapper.stats().cells);
  // The mapper's own split of one call (medians, ms).
  const auto& times = mapper.times().all();
  state.counters["cloud_ms"] = times.at("cloud_creation").median();
  state.counters["insert_ms"] = times.at("voxel_insert").median();
  state.SetLabel(in.name);
}
BENCHMARK(BM_VoxelIntegrateWarm)->Unit(benchmark::kMillisecond);

void BM_VoxelExtract(benchmark::State& state) {
  const Input& in = input();
  mapfuse::mapping::VoxelMapper mapper(mapfuse::mapping::VoxelMapperParams{});
  mapper.integrate(in.frame, in.T_world_camera);
  for (auto _ : state) benchmark::DoNotOptimize(mapper.extractPointCloud().size());
}
BENCHMARK(BM_VoxelExtract)->Unit(benchmark::kMillisecond);

pcl::PointCloud<pcl::PointXYZRGB>::Ptr worldCloud() {
  const Input& in = input();
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>();
  const auto& K = in.frame.intrinsics;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const float z = in.frame.depth.at(u, v);
      if (!(z >= 0.3f && z <= 4.0f)) continue;
      const Eigen::Vector3f p = (in.T_world_camera * K.backProject(u, v, z)).cast<float>();
      pcl::PointXYZRGB q;
      q.x = p.x();
      q.y = p.y();
      q.z = p.z();
      q.r = in.frame.color.at(u, v, 0);
      q.g = in.frame.color.at(u, v, 1);
      q.b = in.frame.color.at(u, v, 2);
      cloud->push_back(q);
    }
  return cloud;
}

// pcl::VoxelGrid on the already back-projected world points (cloud creation not included).
void BM_PclVoxelGrid(benchmark::State& state) {
  const auto cloud = worldCloud();
  pcl::VoxelGrid<pcl::PointXYZRGB> grid;
  grid.setLeafSize(0.01f, 0.01f, 0.01f);
  grid.setInputCloud(cloud);
  pcl::PointCloud<pcl::PointXYZRGB> out;
  for (auto _ : state) {
    grid.filter(out);
    benchmark::DoNotOptimize(out.size());
  }
  state.counters["cells"] = static_cast<double>(out.size());
}
BENCHMARK(BM_PclVoxelGrid)->Unit(benchmark::kMillisecond);

std::vector<std::uint64_t> frameKeys() {
  std::vector<std::uint64_t> keys;
  const auto cloud = worldCloud();
  for (const auto& p : cloud->points)
    keys.push_back(
        mapfuse::mapping::detail::packKey(static_cast<std::int64_t>(std::floor(p.x * 100)),
                                          static_cast<std::int64_t>(std::floor(p.y * 100)),
                                          static_cast<std::int64_t>(std::floor(p.z * 100))));
  return keys;
}

// The voxel keys of one frame, in pixel order, looked up in a table that already holds them (no
// growth, no page faults: what a long replay does).
void BM_TableOpenAddressing(benchmark::State& state) {
  const auto keys = frameKeys();
  mapfuse::mapping::detail::VoxelTable table;
  for (auto k : keys) ++table.findOrInsert(k).count;
  for (auto _ : state)
    for (auto k : keys) ++table.findOrInsert(k).count;
  benchmark::DoNotOptimize(table.size());
}
BENCHMARK(BM_TableOpenAddressing)->Unit(benchmark::kMillisecond);

void BM_TableStdUnorderedMap(benchmark::State& state) {
  const auto keys = frameKeys();
  std::unordered_map<std::uint64_t, mapfuse::mapping::detail::Voxel> table;
  table.reserve(1 << 17);
  for (auto k : keys) ++table[k].count;
  for (auto _ : state)
    for (auto k : keys) ++table[k].count;
  benchmark::DoNotOptimize(table.size());
}
BENCHMARK(BM_TableStdUnorderedMap)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
