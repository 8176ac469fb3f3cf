// The TSDF mapper on one 640x480 frame (7-Scenes frame 0 at its ground-truth pose when the shared
// data is present): integration into an empty volume (allocation included), into a volume that
// already holds the frame (the steady state of a replay), and mesh extraction. Issue 10's target
// is <= 20 ms per frame on one core; `mapfuse bench tsdf` runs a whole sequence beside Open3D.
#include <benchmark/benchmark.h>

#include "bench_input.hpp"
#include "mapfuse/mapping/tsdf_mapper.hpp"

namespace {

using mapfuse::bench::input;
using mapfuse::mapping::TsdfMapper;
using mapfuse::mapping::TsdfMapperParams;

TsdfMapperParams voxel(int mm) {
  TsdfMapperParams p;
  p.voxel_size_m = mm / 1000.0;
  p.truncation_m = 4 * p.voxel_size_m;
  return p;
}

void BM_TsdfIntegrateCold(benchmark::State& state) {
  const auto& in = input();
  for (auto _ : state) {
    state.PauseTiming();
    TsdfMapper mapper(voxel(static_cast<int>(state.range(0))));
    state.ResumeTiming();
    mapper.integrate(in.frame, in.T_world_camera);
    benchmark::DoNotOptimize(mapper.blockCount());
  }
  state.SetLabel(in.name);
}
BENCHMARK(BM_TsdfIntegrateCold)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_TsdfIntegrateWarm(benchmark::State& state) {
  const auto& in = input();
  TsdfMapper mapper(voxel(static_cast<int>(state.range(0))));
  mapper.integrate(in.frame, in.T_world_camera);
  for (auto _ : state) mapper.integrate(in.frame, in.T_world_camera);
  state.counters["blocks"] = static_cast<double>(mapper.blockCount());
  const auto& times = mapper.times().all();
  state.counters["alloc_ms"] = times.at("block_allocation").median();
  state.counters["update_ms"] = times.at("tsdf_update").median();
  state.SetLabel(in.name);
}
BENCHMARK(BM_TsdfIntegrateWarm)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);

// The same at 1 cm with the depth-dependent band (k = 3) and Voxblox's weight drop-off.
void BM_TsdfIntegrateWarmNoiseBandDropoff(benchmark::State& state) {
  const auto& in = input();
  TsdfMapperParams p = voxel(10);
  p.truncation_noise_k = 3.0;
  p.behind_weight_dropoff = true;
  TsdfMapper mapper(p);
  mapper.integrate(in.frame, in.T_world_camera);
  for (auto _ : state) mapper.integrate(in.frame, in.T_world_camera);
  state.counters["blocks"] = static_cast<double>(mapper.blockCount());
  state.SetLabel(in.name);
}
BENCHMARK(BM_TsdfIntegrateWarmNoiseBandDropoff)->Unit(benchmark::kMillisecond);

void BM_TsdfExtractMesh(benchmark::State& state) {
  const auto& in = input();
  TsdfMapper mapper(voxel(10));
  mapper.integrate(in.frame, in.T_world_camera);
  std::size_t triangles = 0;
  for (auto _ : state) triangles = mapper.extractMesh().triangles.size();
  state.counters["triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_TsdfExtractMesh)->Unit(benchmark::kMillisecond);

}  // namespace
