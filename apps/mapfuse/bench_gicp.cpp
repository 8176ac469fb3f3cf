// `mapfuse bench gicp`: fast_gicp side by side with PCL's (and, when built, Open3D's) GICP on the
// same pair of depth images, many repetitions, ratios from one run (issue 4, DESIGN §7).
//
// What is timed: fast_gicp from the depth images (voxel grid, covariances, registration and
// information matrix); PCL and Open3D from the same voxel clouds (their covariances, kd-trees and
// registration), i.e. their cloud creation is free.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>

#include <time.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/gicp.hpp"
#include "mapfuse/registration/icp.hpp"
#if defined(MAPFUSE_HAVE_OPEN3D_BENCH)
#include "mapfuse/bench/open3d_gicp.hpp"
#endif

namespace mapfuse::cli {
namespace {

struct BenchOptions {
  std::string source, target;
  std::vector<double> intrinsics{585.0, 585.0, 320.0, 240.0};  // 7-Scenes
  double depth_scale = 1000.0;
  double voxel_m = 0.02;
  int threads = 1;
  int repetitions = 15;
  std::vector<std::string> engines{"fast_gicp", "pcl_gicp", "open3d_gicp"};
  bool json = false;
};

struct EngineRun {
  double ms = 0.0;
  int iterations = -1;  ///< -1 when the engine does not report it
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

Frame readDepthFrame(const std::string& path, const BenchOptions& o) {
  const cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw IoError(path + ": cannot read the depth image");
  if (raw.type() != CV_16UC1) throw IoError(path + ": expected a 16-bit single-channel depth PNG");
  Frame f;
  f.source = path;
  f.intrinsics.fx = o.intrinsics[0];
  f.intrinsics.fy = o.intrinsics[1];
  f.intrinsics.cx = o.intrinsics[2];
  f.intrinsics.cy = o.intrinsics[3];
  f.intrinsics.width = raw.cols;
  f.intrinsics.height = raw.rows;
  if (const std::string bad = f.intrinsics.validate(); !bad.empty())
    throw ConfigError("--intrinsics: " + bad);
  f.depth = DepthImage(raw.cols, raw.rows);
  const float scale = static_cast<float>(1.0 / o.depth_scale);
  for (int v = 0; v < raw.rows; ++v)
    for (int u = 0; u < raw.cols; ++u) {
      const std::uint16_t d = raw.at<std::uint16_t>(v, u);
      f.depth.at(u, v) = (d == 0 || d == 65535) ? 0.f : static_cast<float>(d) * scale;
    }
  return f;
}

/// Ground truth from 7-Scenes-style "<stem>.pose.txt" beside "<stem>.depth.png", when present.
std::optional<Eigen::Isometry3d> readPoseBeside(const std::string& depth_path) {
  std::string p = depth_path;
  const auto at = p.rfind(".depth.png");
  if (at == std::string::npos) return std::nullopt;
  p.replace(at, std::string::npos, ".pose.txt");
  std::ifstream in(p);
  if (!in) return std::nullopt;
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) in >> M(r, c);
  if (!in) return std::nullopt;
  return orthonormalized(Eigen::Isometry3d(M));
}

/// Process CPU time in ms: on a machine shared with other jobs it shows what wall time hides.
double cpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

using Engine = std::function<EngineRun()>;

std::map<std::string, Engine> makeEngines(const Frame& target, const Frame& source,
                                          const BenchOptions& o) {
  std::map<std::string, Engine> engines;
  registration::DepthCloudParams cloud;
  cloud.voxel_m = o.voxel_m;
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();

  registration::FastGicpParams fp;
  fp.cloud = cloud;
  fp.threads = o.threads;
  auto fast = std::make_shared<registration::FastGicpRefiner>(fp);
  engines["fast_gicp"] = [fast, &target, &source, guess] {
    const auto t0 = std::chrono::steady_clock::now();
    const RegistrationResult r = fast->refine(target, source, guess);  // from the depth images
    return EngineRun{msSince(t0), r.iterations, r.T_target_source};
  };

  registration::GicpParams gp;
  gp.cloud = cloud;
  gp.max_iterations = 200;  // let PCL converge: the accuracy reference
  auto pcl = std::make_shared<registration::GicpRefiner>(gp);
  auto pcl_t = std::make_shared<RefinerFrame>(pcl->prepare(target));
  auto pcl_s = std::make_shared<RefinerFrame>(pcl->prepare(source));
  engines["pcl_gicp"] = [pcl, pcl_t, pcl_s, guess] {
    const RegistrationResult r = pcl->refine(*pcl_t, *pcl_s, guess);
    return EngineRun{r.time.refine_ms, r.iterations, r.T_target_source};  // align() only
  };

  registration::IcpParams ip;
  ip.cloud = cloud;
  auto icp = std::make_shared<registration::IcpRefiner>(ip);
  auto icp_t = std::make_shared<RefinerFrame>(icp->prepare(target));
  auto icp_s = std::make_shared<RefinerFrame>(icp->prepare(source));
  engines["pcl_icp"] = [icp, icp_t, icp_s, guess] {
    const RegistrationResult r = icp->refine(*icp_t, *icp_s, guess);
    return EngineRun{r.time.refine_ms, r.iterations, r.T_target_source};
  };

#if defined(MAPFUSE_HAVE_OPEN3D_BENCH)
  auto pts_t = std::make_shared<std::vector<Eigen::Vector3f>>(
      registration::voxelCloud(target.depth, target.intrinsics, cloud));
  auto pts_s = std::make_shared<std::vector<Eigen::Vector3f>>(
      registration::voxelCloud(source.depth, source.intrinsics, cloud));
  const int threads = o.threads;
  engines["open3d_gicp"] = [pts_t, pts_s, threads, gp] {
    const bench::Open3dGicpRun r = bench::open3dGicp(*pts_t, *pts_s, Eigen::Matrix4d::Identity(),
                                                     gp.max_correspondence_m, 200, threads);
    return EngineRun{r.ms, -1, Eigen::Isometry3d(r.T_target_source)};
  };
#endif
  return engines;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct Summary {
  double median = 0, min = 0, max = 0, median_cpu = 0;
  int iterations = -1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

void runBench(const BenchOptions& o) {
  if (o.intrinsics.size() != 4) throw ConfigError("--intrinsics expects fx,fy,cx,cy");
  if (!(o.depth_scale > 0)) throw ConfigError("--depth-scale must be > 0");
  if (!(o.voxel_m > 0.001)) throw ConfigError("--voxel must be > 0.001 m");
  if (o.threads < 1) throw ConfigError("--threads must be >= 1");
  if (o.repetitions < 1) throw ConfigError("--repetitions must be >= 1");
  const Frame target = readDepthFrame(o.target, o), source = readDepthFrame(o.source, o);
  auto engines = makeEngines(target, source, o);
  std::vector<std::string> names;
  for (const auto& name : o.engines) {
    if (!engines.count(name)) {
      if (name == "open3d_gicp") {
        std::cerr << "open3d_gicp: this build has no Open3D; skipped\n";
        continue;
      }
      std::vector<std::string> valid;
      for (const auto& kv : engines) valid.push_back(kv.first);
      throw ConfigError("--engines: unknown engine '" + name + "'; valid: " + joinNames(valid));
    }
    names.push_back(name);
  }
  if (names.empty()) throw ConfigError("--engines: nothing to run");

  std::map<std::string, Summary> results;
  for (const auto& name : names) {
    std::vector<double> ms, cpu;
    EngineRun last;
    engines[name]();  // warm-up (page faults, lazy allocations)
    for (int i = 0; i < o.repetitions; ++i) {
      const double c0 = cpuMs();
      last = engines[name]();
      cpu.push_back(cpuMs() - c0);
      ms.push_back(last.ms);
    }
    Summary s;
    s.median = median(ms);
    s.median_cpu = median(cpu);
    s.min = *std::min_element(ms.begin(), ms.end());
    s.max = *std::max_element(ms.begin(), ms.end());
    s.iterations = last.iterations;
    s.T = last.T;
    results[name] = s;
  }

  // Reference for the accuracy columns: the engine closest to the ground truth when the dataset
  // has poses beside the depth images, otherwise PCL's GICP (or the first engine).
  const auto pose_t = readPoseBeside(o.target), pose_s = readPoseBeside(o.source);
  std::optional<Eigen::Isometry3d> gt;
  if (pose_t && pose_s) gt = pose_t->inverse() * *pose_s;
  std::string reference = results.count("pcl_gicp") ? "pcl_gicp" : names.front();
  if (gt) {
    double best = 1e9;
    for (const auto& [name, s] : results) {
      const Eigen::Isometry3d E = gt->inverse() * s.T;
      const double err = E.translation().norm() + 0.1 * rotationAngle(E);  // 1 cm ~ 0.1 rad·0.1
      if (err < best) {
        best = err;
        reference = name;
      }
    }
  }
  const std::string ours = results.count("fast_gicp") ? "fast_gicp" : names.front();

  nlohmann::json j;
  j["default"] = ours;
  j["reference"] = reference;
  j["repetitions"] = o.repetitions;
  j["threads"] = o.threads;
  j["voxel_m"] = o.voxel_m;
  std::ostringstream table;
  char line[256];
  const bool have_pcl = results.count("pcl_gicp") != 0;
  std::snprintf(line, sizeof(line), "%-12s %9s %9s %9s %9s %6s %10s %10s %10s %10s %8s\n", "engine",
                "median_ms", "min_ms", "max_ms", "cpu_ms", "iters", "dt_ref_mm", "dr_ref_deg",
                "dt_pcl_mm", "dr_pcl_deg", "x_ours");
  table << line;
  for (const auto& name : names) {
    const Summary& s = results[name];
    const Eigen::Isometry3d E = results[reference].T.inverse() * s.T;
    const double dt_mm = E.translation().norm() * 1e3, dr_deg = rotationAngle(E) * 180.0 / M_PI;
    const double ratio = s.median / results[ours].median;
    const Eigen::Isometry3d P = have_pcl ? results["pcl_gicp"].T.inverse() * s.T : E;
    const double dt_pcl_mm = P.translation().norm() * 1e3;
    const double dr_pcl_deg = rotationAngle(P) * 180.0 / M_PI;
    std::snprintf(line, sizeof(line),
                  "%-12s %9.2f %9.2f %9.2f %9.2f %6s %10.3f %10.4f %10.3f %10.4f %8.1f\n",
                  name.c_str(), s.median, s.min, s.max, s.median_cpu,
                  s.iterations < 0 ? "-" : std::to_string(s.iterations).c_str(), dt_mm, dr_deg,
                  dt_pcl_mm, dr_pcl_deg, ratio);
    table << line;
    nlohmann::json e;
    e["median_ms"] = s.median;
    e["min_ms"] = s.min;
    e["max_ms"] = s.max;
    e["median_cpu_ms"] = s.median_cpu;
    e["iterations"] = s.iterations;
    const auto rm = toRowMajor(s.T);
    e["T_target_source"] = std::vector<double>(rm.begin(), rm.end());
    e["translation_diff_to_reference_m"] = dt_mm * 1e-3;
    e["rotation_diff_to_reference_deg"] = dr_deg;
    e["time_ratio_to_default"] = ratio;
    if (have_pcl) {
      e["translation_diff_to_pcl_gicp_m"] = dt_pcl_mm * 1e-3;
      e["rotation_diff_to_pcl_gicp_deg"] = dr_pcl_deg;
    }
    if (gt) {
      const Eigen::Isometry3d G = gt->inverse() * s.T;
      e["translation_error_gt_m"] = G.translation().norm();
      e["rotation_error_gt_deg"] = rotationAngle(G) * 180.0 / M_PI;
    }
    j["engines"][name] = e;
  }
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "gicp: " << o.source << " -> " << o.target << ", voxel " << o.voxel_m << " m, "
              << o.threads << " thread(s), " << o.repetitions << " repetitions\n"
              << table.str() << "reference for dt/dr: " << reference
              << (gt ? " (closest to the dataset's ground truth)" : "") << "; x_ours = median / "
              << ours << "'s median\n";
  }
}

}  // namespace

void add_bench_gicp(CLI::App& bench, Context& /*ctx*/) {
  auto* cmd = bench.add_subcommand("gicp", "fast_gicp vs PCL / Open3D GICP on two depth images");
  auto o = std::make_shared<BenchOptions>();
  cmd->add_option("--source", o->source, "Source depth image (16-bit PNG)")->required();
  cmd->add_option("--target", o->target, "Target depth image (16-bit PNG)")->required();
  cmd->add_option("--intrinsics", o->intrinsics, "fx,fy,cx,cy in pixels (default: 7-Scenes)")
      ->delimiter(',')
      ->expected(4);
  cmd->add_option("--depth-scale", o->depth_scale, "Depth units per metre (7-Scenes 1000)");
  cmd->add_option("--voxel", o->voxel_m, "Voxel size in metres");
  cmd->add_option("--threads", o->threads, "Threads per engine");
  cmd->add_option("--repetitions", o->repetitions, "Timed runs per engine");
  cmd->add_option("--engines", o->engines, "fast_gicp, pcl_gicp, pcl_icp, open3d_gicp")
      ->delimiter(',');
  cmd->add_flag("--json", o->json, "Print one JSON object on stdout instead of the table");
  cmd->callback([o] { runBench(*o); });
}

}  // namespace mapfuse::cli
