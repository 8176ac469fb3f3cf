#include "mapfuse/bench/tsdf.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>

#include <time.h>

#include <nlohmann/json.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/format.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/mapping/map_quality.hpp"
#include "mapfuse/mapping/tsdf_mapper.hpp"
#if defined(MAPFUSE_HAVE_OPEN3D_TSDF)
#include "mapfuse/bench/open3d_tsdf.hpp"
#endif

namespace mapfuse::bench {
namespace {

struct EngineResult {
  std::string name;
  TimingStats integrate_ms;      ///< wall clock
  TimingStats integrate_cpu_ms;  ///< process CPU time (fairer on a shared machine)
  double extract_ms = 0;
  std::size_t vertices = 0, triangles = 0, memory_bytes = 0, peak_rss_bytes = 0;
  mapping::TriangleMesh mesh;
};

/// Calls `f(frame)` for every selected frame with a ground-truth pose.
template <class F>
std::size_t forEachFrame(const TsdfBenchOptions& o, const std::string& label, F&& f) {
  io::SevenScenesParams p;
  p.path = o.sequence;
  p.range.first = o.first;
  p.range.last = o.last;
  p.range.stride = o.stride;
  if (const std::string bad = p.validate(); !bad.empty()) throw ConfigError("bench tsdf: " + bad);
  io::SevenScenesGrabber grabber(p);
  Progress progress(label, grabber.size().value_or(0), !o.quiet && Progress::stderrIsTerminal());
  std::size_t n = 0;
  for (;;) {
    GrabResult g = grabber.grab();
    if (g.status == GrabResult::Status::kEnd) break;
    if (g.status != GrabResult::Status::kOk || !g.frame.T_world_camera_gt) continue;
    f(g.frame);
    ++n;
    progress.tick();
  }
  return n;
}

EngineResult runMapfuse(const TsdfBenchOptions& o) {
  EngineResult r;
  r.name = "mapfuse";
  mapping::TsdfMapper mapper(o.tsdf);
  forEachFrame(o, "mapfuse tsdf", [&](const Frame& f) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = processCpuMs();
    mapper.integrate(f, *f.T_world_camera_gt);
    r.integrate_cpu_ms.add(processCpuMs() - c0);
    r.integrate_ms.add(msSince(t0));
  });
  const auto t0 = std::chrono::steady_clock::now();
  mapping::TriangleMesh mesh = mapper.extractMesh();
  r.extract_ms = msSince(t0);
  r.vertices = mesh.vertices.points.size();
  r.triangles = mesh.triangles.size();
  r.memory_bytes = mapper.stats().memory_bytes;
  r.peak_rss_bytes = peakRssBytes();
  if (!o.mesh_path.empty()) mapping::writeMeshPly(mesh, o.mesh_path);
  r.mesh = std::move(mesh);
  return r;
}

#if defined(MAPFUSE_HAVE_OPEN3D_TSDF)
EngineResult runOpen3d(const TsdfBenchOptions& o) {
  EngineResult r;
  r.name = "open3d";
  bench::Open3dTsdf volume(o.tsdf.voxel_size_m, o.tsdf.truncation_m, o.tsdf.max_depth_m, 1);
  forEachFrame(o, "open3d tsdf", [&](const Frame& f) {
    // Open3D ignores depth nearer than its own limit only through depth_trunc (far); zero the
    // near readings so both engines see the same pixels.
    DepthImage depth = f.depth;
    const float z_min = static_cast<float>(o.tsdf.min_depth_m);
    for (std::size_t i = 0; i < depth.pixelCount(); ++i)
      if (depth.data()[i] < z_min) depth.data()[i] = 0.0f;
    const auto& K = f.intrinsics;
    const auto t = volume.integrate(f.color.data(), depth.data(), K.width, K.height, K.fx, K.fy,
                                    K.cx, K.cy, f.T_world_camera_gt->matrix());
    r.integrate_ms.add(t.wall_ms);
    r.integrate_cpu_ms.add(t.cpu_ms);
  });
  r.extract_ms = volume.extractMesh(r.mesh.vertices.points, r.mesh.triangles);
  r.vertices = r.mesh.vertices.points.size();
  r.triangles = r.mesh.triangles.size();
  r.peak_rss_bytes = peakRssBytes();
  return r;
}
#endif

std::vector<EngineResult> runEngines(const TsdfBenchOptions& o) {
  std::vector<EngineResult> results;
  for (const auto& e : o.engines) {
    if (e == "mapfuse") {
      results.push_back(runMapfuse(o));
    } else if (e == "open3d") {
#if defined(MAPFUSE_HAVE_OPEN3D_TSDF)
      results.push_back(runOpen3d(o));
#else
      if (!o.quiet) std::cerr << "open3d: not built (Open3D not found), skipped\n";
#endif
    } else {
      throw ConfigError("bench tsdf: unknown engine '" + e + "'; valid engines: mapfuse, open3d");
    }
  }
  return results;
}

/// One engine's JSON object, and its table line appended to `table`.
nlohmann::json engineRow(const EngineResult& r, std::string& table) {
  const double mean = r.integrate_ms.count() ? r.integrate_ms.total() / r.integrate_ms.count() : 0;
  table += strf("  %-8s  %6zu  %9.2f  %6.2f  %7.2f  %6.2f  %7.0f  %9zu  %9zu  %8.0f\n",
                r.name.c_str(), r.integrate_ms.count(), r.integrate_ms.median(),
                r.integrate_cpu_ms.median(), mean, r.integrate_ms.percentile(95), r.extract_ms,
                r.vertices, r.triangles, r.peak_rss_bytes / 1048576.0);
  return {{"frames", r.integrate_ms.count()},
          {"integrate_median_ms", r.integrate_ms.median()},
          {"integrate_cpu_median_ms", r.integrate_cpu_ms.median()},
          {"integrate_mean_ms", mean},
          {"integrate_p95_ms", r.integrate_ms.percentile(95)},
          {"extract_mesh_ms", r.extract_ms},
          {"vertices", r.vertices},
          {"triangles", r.triangles},
          {"map_memory_bytes", r.memory_bytes},
          {"peak_rss_bytes", r.peak_rss_bytes}};
}

/// The second engine against the first: time ratios and, with `compare`, how close the meshes
/// are (into `j` and `table`).
void compareEngines(const TsdfBenchOptions& o, const EngineResult& a, const EngineResult& b,
                    nlohmann::json& j, std::string& table) {
  const double ratio = b.integrate_ms.median() / a.integrate_ms.median();
  const double cpu_ratio = a.integrate_cpu_ms.median() > 0
                               ? b.integrate_cpu_ms.median() / a.integrate_cpu_ms.median()
                               : 0;
  const double mesh_ratio = a.extract_ms > 0 ? b.extract_ms / a.extract_ms : 0;
  j["ratio_integrate_median"] = ratio;
  j["ratio_integrate_cpu_median"] = cpu_ratio;
  j["ratio_extract_mesh"] = mesh_ratio;
  table += "  " + b.name + " / " + a.name + ": integration x" + fixed(ratio, 2) + " (CPU time x" +
           fixed(cpu_ratio, 2) + "), mesh extraction x" + fixed(mesh_ratio, 2) +
           " (above 1: " + a.name + " is faster)\n";
  if (!o.compare || a.mesh.empty() || b.mesh.empty()) return;
  // mapfuse's vertices against Open3D's surface (area samples at 4 per voxel face), so the
  // two engines' lattices (Open3D samples voxel centres, mapfuse voxel corners) do not count.
  mapping::MapQualityOptions q_opt;
  q_opt.threshold_m = o.tsdf.voxel_size_m;
  q_opt.reference_samples = std::min<std::size_t>(8000000, 4 * b.triangles);
  const auto q = mapping::evaluateMap(a.mesh, b.mesh, q_opt);
  j["mesh_agreement"] = {{"median_m", q.accuracy_median_m},
                         {"p90_m", q.accuracy_p90_m},
                         {"completeness", q.completeness},
                         {"threshold_m", q.threshold_m}};
  table += "  mesh agreement (" + a.name + " vertices -> " + b.name + " surface): median " +
           fixed(q.accuracy_median_m * 1000, 2) + " mm, p90 " + fixed(q.accuracy_p90_m * 1000, 2) +
           " mm, " + b.name + " covered " + fixed(100 * q.completeness, 1) +
           " % within one voxel\n";
}

}  // namespace

BenchReport runTsdfBench(const TsdfBenchOptions& o) {
  if (const std::string bad = o.tsdf.validate(); !bad.empty())
    throw ConfigError("bench tsdf: " + bad);
  const std::vector<EngineResult> results = runEngines(o);
  nlohmann::json j;
  j["sequence"] = o.sequence;
  j["voxel_size_m"] = o.tsdf.voxel_size_m;
  j["truncation_m"] = o.tsdf.truncation_m;
  j["max_depth_m"] = o.tsdf.max_depth_m;
  j["threads"] = 1;
  std::ostringstream head;
  head << "TSDF integration, " << o.sequence << ", voxel " << o.tsdf.voxel_size_m
       << " m, truncation " << o.tsdf.truncation_m << " m, depth <= " << o.tsdf.max_depth_m
       << " m, 1 thread\n"
       << "  engine    frames  median ms  cpu ms  mean ms  p95 ms  mesh ms   vertices  triangles  "
          "peak RSS MiB\n";
  std::string table = head.str();
  for (const auto& r : results) j["engines"][r.name] = engineRow(r, table);
  if (results.size() == 2 && results[0].integrate_ms.median() > 0)
    compareEngines(o, results[0], results[1], j, table);
  return {j, table};
}

}  // namespace mapfuse::bench
