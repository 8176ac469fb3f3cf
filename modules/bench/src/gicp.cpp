#include "mapfuse/bench/gicp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>
#include <utility>

#include <sys/resource.h>
#include <time.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/format.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/core/stats.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/gicp.hpp"
#include "mapfuse/registration/icp.hpp"
#if defined(MAPFUSE_HAVE_OPEN3D_BENCH)
#include "mapfuse/bench/open3d_gicp.hpp"
#endif

namespace mapfuse::bench {
namespace {

struct EngineRun {
  double ms = 0.0;
  int iterations = -1;  ///< -1 when the engine does not report it
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  /// What the engine says about its own result (Open3D reports no convergence: kOk when it
  /// found correspondences, kTooFewPoints otherwise).
  RegistrationStatus status = RegistrationStatus::kOk;
  bool converged = true;
};

/// Every engine this build can run, in table order.
std::vector<std::string> knownEngines() {
  std::vector<std::string> names{"fast_gicp", "pcl_gicp", "pcl_icp"};
#if defined(MAPFUSE_HAVE_OPEN3D_BENCH)
  names.push_back("open3d_gicp");
#endif
  return names;
}

Intrinsics benchIntrinsics(const GicpBenchOptions& o, int width, int height) {
  Intrinsics k;
  k.fx = o.intrinsics[0];
  k.fy = o.intrinsics[1];
  k.cx = o.intrinsics[2];
  k.cy = o.intrinsics[3];
  k.width = width;
  k.height = height;
  if (const std::string bad = k.validate(); !bad.empty()) throw ConfigError("--intrinsics: " + bad);
  return k;
}

/// A depth PNG through io's reader (its signature and size checks; 0 and 65535 are no depth).
Frame readDepthFrame(const std::string& path, const GicpBenchOptions& o) {
  Frame f;
  f.source = path;
  f.depth = io::readDepthImage(path, o.depth_scale);
  f.intrinsics = benchIntrinsics(o, f.depth.width(), f.depth.height());
  return f;
}

/// Ground truth from 7-Scenes-style "<stem>.pose.txt" beside "<stem>.depth.png", when present
/// (read and checked by io, as the seven_scenes grabber reads it).
std::optional<Eigen::Isometry3d> readPoseBeside(const std::string& depth_path) {
  std::string p = depth_path;
  const auto at = p.rfind(".depth.png");
  if (at == std::string::npos) return std::nullopt;
  p.replace(at, std::string::npos, ".pose.txt");
  if (!std::filesystem::exists(p)) return std::nullopt;
  return io::readSevenScenesPose(p);
}

/// Minor page faults of the process so far: a call that maps fresh memory (e.g. malloc handing
/// out pages it has just mmapped or trimmed) shows it here, whatever the load of the machine.
long minorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

using Engine = std::function<EngineRun()>;

/// Builds the engines named in `wanted` (all known ones when empty) for one frame pair; the
/// frames must outlive the engines.
std::map<std::string, Engine> makeEngines(const Frame& target, const Frame& source,
                                          const GicpBenchOptions& o,
                                          const std::vector<std::string>& wanted = {}) {
  std::map<std::string, Engine> engines;
  const auto want = [&wanted](const char* name) {
    return wanted.empty() || std::find(wanted.begin(), wanted.end(), name) != wanted.end();
  };
  registration::DepthCloudParams cloud;
  cloud.voxel_m = o.voxel_m;
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();

  registration::FastGicpParams fp;
  fp.cloud = cloud;
  fp.threads = o.threads;
  if (want("fast_gicp")) {
    auto fast = std::make_shared<registration::FastGicpRefiner>(fp);
    engines["fast_gicp"] = [fast, &target, &source, guess] {
      const auto t0 = std::chrono::steady_clock::now();
      const RegistrationResult r = fast->refine(target, source, guess);  // from the depth images
      return EngineRun{msSince(t0), r.iterations, r.T_target_source, r.status, r.converged};
    };
  }

  registration::GicpParams gp;
  gp.cloud = cloud;
  gp.max_iterations = 200;  // let PCL converge: the accuracy reference
  if (want("pcl_gicp")) {
    auto pcl = std::make_shared<registration::GicpRefiner>(gp);
    auto pcl_t = std::make_shared<RefinerFrame>(pcl->prepare(target));
    auto pcl_s = std::make_shared<RefinerFrame>(pcl->prepare(source));
    engines["pcl_gicp"] = [pcl, pcl_t, pcl_s, guess] {
      const RegistrationResult r = pcl->refine(*pcl_t, *pcl_s, guess);
      return EngineRun{r.time.refine_ms, r.iterations, r.T_target_source, r.status,
                       r.converged};  // align() only
    };
  }

  registration::IcpParams ip;
  ip.cloud = cloud;
  if (want("pcl_icp")) {
    auto icp = std::make_shared<registration::IcpRefiner>(ip);
    auto icp_t = std::make_shared<RefinerFrame>(icp->prepare(target));
    auto icp_s = std::make_shared<RefinerFrame>(icp->prepare(source));
    engines["pcl_icp"] = [icp, icp_t, icp_s, guess] {
      const RegistrationResult r = icp->refine(*icp_t, *icp_s, guess);
      return EngineRun{r.time.refine_ms, r.iterations, r.T_target_source, r.status, r.converged};
    };
  }

#if defined(MAPFUSE_HAVE_OPEN3D_BENCH)
  if (want("open3d_gicp")) {
    auto pts_t = std::make_shared<std::vector<Eigen::Vector3f>>(
        registration::voxelCloud(target.depth, target.intrinsics, cloud));
    auto pts_s = std::make_shared<std::vector<Eigen::Vector3f>>(
        registration::voxelCloud(source.depth, source.intrinsics, cloud));
    const int threads = o.threads;
    engines["open3d_gicp"] = [pts_t, pts_s, threads, gp] {
      const bench::Open3dGicpRun r = bench::open3dGicp(*pts_t, *pts_s, Eigen::Matrix4d::Identity(),
                                                       gp.max_correspondence_m, 200, threads);
      return EngineRun{r.ms, -1, Eigen::Isometry3d(r.T_target_source),
                       r.fitness > 0 ? RegistrationStatus::kOk : RegistrationStatus::kTooFewPoints,
                       true};
    };
  }
#endif
  return engines;
}

struct Summary {
  double median = 0, min = 0, max = 0, median_cpu = 0, median_faults = 0;
  int iterations = -1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

void checkCommonOptions(const GicpBenchOptions& o) {
  if (o.intrinsics.size() != 4) throw ConfigError("--intrinsics expects fx,fy,cx,cy");
  if (!(o.depth_scale > 0)) throw ConfigError("--depth-scale must be > 0");
  if (!(o.voxel_m > 0.001)) throw ConfigError("--voxel must be > 0.001 m");
  if (o.threads < 1) throw ConfigError("--threads must be >= 1");
}

/// The requested engines this build has, in the order given; open3d_gicp is skipped with a note
/// when Open3D was not found, any other unknown name is an error.
std::vector<std::string> selectEngines(const GicpBenchOptions& o) {
  const std::vector<std::string> known = knownEngines();
  std::vector<std::string> names;
  for (const auto& name : o.engines) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      if (name == "open3d_gicp") {
        std::cerr << "open3d_gicp: this build has no Open3D; skipped\n";
        continue;
      }
      throw ConfigError("--engines: unknown engine '" + name + "'; valid: " + joinNames(known));
    }
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  if (names.empty()) throw ConfigError("--engines: nothing to run");
  return names;
}

/// Median, min and max time (and CPU time, page faults) of `repetitions` runs after a warm-up.
Summary measure(const Engine& engine, int repetitions) {
  std::vector<double> ms, cpu, faults;
  EngineRun last;
  engine();  // warm-up (page faults, lazy allocations)
  for (int i = 0; i < repetitions; ++i) {
    const long f0 = minorFaults();
    const double c0 = processCpuMs();
    last = engine();
    cpu.push_back(processCpuMs() - c0);
    faults.push_back(static_cast<double>(minorFaults() - f0));
    ms.push_back(last.ms);
  }
  Summary s;
  s.median = median(ms);
  s.median_cpu = median(cpu);
  s.median_faults = median(faults);
  s.min = *std::min_element(ms.begin(), ms.end());
  s.max = *std::max_element(ms.begin(), ms.end());
  s.iterations = last.iterations;
  s.T = last.T;
  return s;
}

/// Translation (m) and rotation (degrees) of a pose difference.
std::pair<double, double> poseError(const Eigen::Isometry3d& E) {
  return {E.translation().norm(), rotationAngle(E) * 180.0 / M_PI};
}

/// Reference for the accuracy columns: the engine closest to the ground truth when the dataset
/// has poses beside the depth images, otherwise PCL's GICP (or the first engine).
std::string referenceEngine(const std::map<std::string, Summary>& results,
                            const std::optional<Eigen::Isometry3d>& gt, const std::string& first) {
  std::string reference = results.count("pcl_gicp") ? "pcl_gicp" : first;
  if (!gt) return reference;
  double best = 1e9;
  for (const auto& [name, s] : results) {
    const Eigen::Isometry3d E = gt->inverse() * s.T;
    const double err = E.translation().norm() + 0.1 * rotationAngle(E);  // 1 cm ~ 0.1 rad·0.1
    if (err < best) {
      best = err;
      reference = name;
    }
  }
  return reference;
}

/// One engine's row of the pair mode: its JSON object, and its table line appended to `table`.
nlohmann::json pairRow(const std::string& name, const std::map<std::string, Summary>& results,
                       const std::string& reference, const std::string& ours,
                       const std::optional<Eigen::Isometry3d>& gt, std::string& table) {
  const Summary& s = results.at(name);
  const auto [dt_m, dr_deg] = poseError(results.at(reference).T.inverse() * s.T);
  const double ratio = s.median / results.at(ours).median;
  const bool have_pcl = results.count("pcl_gicp") != 0;
  const auto [dt_pcl_m, dr_pcl_deg] =
      have_pcl ? poseError(results.at("pcl_gicp").T.inverse() * s.T) : std::make_pair(dt_m, dr_deg);
  table += strf("%-12s %9.2f %9.2f %9.2f %9.2f %7.0f %6s %10.3f %10.4f %10.3f %10.4f %8.1f\n",
                name.c_str(), s.median, s.min, s.max, s.median_cpu, s.median_faults,
                s.iterations < 0 ? "-" : std::to_string(s.iterations).c_str(), dt_m * 1e3, dr_deg,
                dt_pcl_m * 1e3, dr_pcl_deg, ratio);
  nlohmann::json e;
  e["median_ms"] = s.median;
  e["min_ms"] = s.min;
  e["max_ms"] = s.max;
  e["median_cpu_ms"] = s.median_cpu;
  e["median_page_faults"] = s.median_faults;
  e["iterations"] = s.iterations;
  const auto rm = toRowMajor(s.T);
  e["T_target_source"] = std::vector<double>(rm.begin(), rm.end());
  e["translation_diff_to_reference_m"] = dt_m;
  e["rotation_diff_to_reference_deg"] = dr_deg;
  e["time_ratio_to_default"] = ratio;
  if (have_pcl) {
    e["translation_diff_to_pcl_gicp_m"] = dt_pcl_m;
    e["rotation_diff_to_pcl_gicp_deg"] = dr_pcl_deg;
  }
  if (gt) {
    const auto [t_gt, r_gt] = poseError(gt->inverse() * s.T);
    e["translation_error_gt_m"] = t_gt;
    e["rotation_error_gt_deg"] = r_gt;
  }
  return e;
}

BenchReport runPairBench(const GicpBenchOptions& o) {
  checkCommonOptions(o);
  if (o.repetitions < 1) throw ConfigError("--repetitions must be >= 1");
  if (o.source.empty() || o.target.empty())
    throw ConfigError("bench gicp: give --source and --target, or --sequence");
  const std::vector<std::string> names = selectEngines(o);
  const Frame target = readDepthFrame(o.target, o), source = readDepthFrame(o.source, o);
  auto engines = makeEngines(target, source, o, names);
  std::map<std::string, Summary> results;
  for (const auto& name : names) results[name] = measure(engines[name], o.repetitions);

  const auto pose_t = readPoseBeside(o.target), pose_s = readPoseBeside(o.source);
  std::optional<Eigen::Isometry3d> gt;
  if (pose_t && pose_s) gt = pose_t->inverse() * *pose_s;
  const std::string reference = referenceEngine(results, gt, names.front());
  const std::string ours = results.count("fast_gicp") ? "fast_gicp" : names.front();

  nlohmann::json j;
  j["default"] = ours;
  j["reference"] = reference;
  j["repetitions"] = o.repetitions;
  j["threads"] = o.threads;
  j["voxel_m"] = o.voxel_m;
  std::string table = strf("%-12s %9s %9s %9s %9s %7s %6s %10s %10s %10s %10s %8s\n", "engine",
                           "median_ms", "min_ms", "max_ms", "cpu_ms", "faults", "iters",
                           "dt_ref_mm", "dr_ref_deg", "dt_pcl_mm", "dr_pcl_deg", "x_ours");
  for (const auto& name : names)
    j["engines"][name] = pairRow(name, results, reference, ours, gt, table);
  std::ostringstream text;
  text << "gicp: " << o.source << " -> " << o.target << ", voxel " << o.voxel_m << " m, "
       << o.threads << " thread(s), " << o.repetitions << " repetitions\n"
       << table << "reference for dt/dr: " << reference
       << (gt ? " (closest to the dataset's ground truth)" : "") << "; x_ours = median / " << ours
       << "'s median\n";
  return {j, text.str()};
}

// ---- --sequence: failure rate over a whole sequence ----------------------------------------

/// The frames first..last of a 7-Scenes folder through the `seven_scenes` grabber (depth only),
/// read in order and handed out by frame number; a frame without ground truth is an error (a
/// sequence benchmark without it measures nothing).
class SequenceFrames {
 public:
  explicit SequenceFrames(const GicpBenchOptions& o) : grabber_(params(o)) {
    const int last = o.last;
    last_ = last >= 0 ? last : o.first + static_cast<int>(grabber_.size().value_or(0)) - 1;
  }
  int last() const { return last_; }
  /// Frame `index` (not before the previous call's oldest kept frame) and its pose.
  const std::pair<Frame, Eigen::Isometry3d>& at(int index) {
    while (cache_.empty() || cache_.rbegin()->first < index) {
      GrabResult g = grabber_.grab();
      if (g.status == GrabResult::Status::kEnd)
        throw IoError(grabber_.describe() + ": no frame " + std::to_string(index));
      if (g.status != GrabResult::Status::kOk) continue;
      if (!g.frame.T_world_camera_gt)
        throw IoError(g.frame.source + ": no ground-truth pose (frame-N.pose.txt) beside it");
      const auto n = static_cast<int>(g.frame.sequence);
      const Eigen::Isometry3d T = *g.frame.T_world_camera_gt;
      cache_.emplace(n, std::make_pair(std::move(g.frame), T));
    }
    const auto it = cache_.find(index);
    if (it == cache_.end())
      throw IoError(grabber_.describe() + ": no frame " + std::to_string(index));
    return it->second;
  }
  /// Frames before `index` are not needed again.
  void dropBefore(int index) { cache_.erase(cache_.begin(), cache_.lower_bound(index)); }

 private:
  static io::SevenScenesParams params(const GicpBenchOptions& o) {
    io::SevenScenesParams p;
    p.path = o.sequence;
    p.range.first = o.first;
    p.range.last = o.last;
    const Intrinsics k = benchIntrinsics(o, p.camera.width, p.camera.height);
    p.camera.fx = k.fx;
    p.camera.fy = k.fy;
    p.camera.cx = k.cx;
    p.camera.cy = k.cy;
    p.depth_units_per_m = o.depth_scale;
    p.load_color = false;
    return p;
  }
  io::SevenScenesGrabber grabber_;
  int last_ = -1;
  std::map<int, std::pair<Frame, Eigen::Isometry3d>> cache_;
};

struct PairOutcome {
  int target = 0, source = 0;
  double t_err_m = 0, r_err_deg = 0, ms = 0;
  int iterations = -1;
  RegistrationStatus status = RegistrationStatus::kOk;
  bool converged = true;
  bool failed = false;
  std::string reason;  ///< "status:<s>", "not_converged", "error" when failed
};

void checkSequenceOptions(const GicpBenchOptions& o) {
  checkCommonOptions(o);
  if (!std::filesystem::is_directory(o.sequence))
    throw IoError(o.sequence + ": --sequence is not a directory");
  if (o.stride < 1) throw ConfigError("--stride must be >= 1");
  if (o.gaps.empty()) throw ConfigError("--gaps: give at least one gap, e.g. 1,5");
  for (const int g : o.gaps)
    if (g < 1) throw ConfigError("--gaps: every gap must be >= 1 (got " + std::to_string(g) + ")");
  if (!(o.max_translation_error_m > 0)) throw ConfigError("--max-translation-error must be > 0");
  if (!(o.max_rotation_error_deg > 0)) throw ConfigError("--max-rotation-error-deg must be > 0");
}

/// One engine's run on one pair, scored against the ground truth `gt` (T_target_source).
PairOutcome score(const EngineRun& run, const Eigen::Isometry3d& gt, int target, int source,
                  const GicpBenchOptions& o) {
  PairOutcome p;
  p.target = target;
  p.source = source;
  std::tie(p.t_err_m, p.r_err_deg) = poseError(gt.inverse() * run.T);
  if (!std::isfinite(p.t_err_m) || !std::isfinite(p.r_err_deg)) {
    p.t_err_m = std::numeric_limits<double>::infinity();
    p.r_err_deg = 180.0;
  }
  p.ms = run.ms;
  p.iterations = run.iterations;
  p.status = run.status;
  p.converged = run.converged;
  if (run.status != RegistrationStatus::kOk) {
    p.failed = true;
    p.reason = std::string("status:") + toString(run.status);
  } else if (!run.converged) {
    p.failed = true;
    p.reason = "not_converged";
  } else if (p.t_err_m > o.max_translation_error_m || p.r_err_deg > o.max_rotation_error_deg) {
    p.failed = true;
    p.reason = "error";
  }
  return p;
}

/// Outcomes by engine and gap.
using Outcomes = std::map<std::string, std::map<int, std::vector<PairOutcome>>>;

/// Every stride-th frame i in first..last against i + gap for each gap. Frames are loaded once
/// and dropped when no later pair needs them (targets advance).
Outcomes runPairs(const GicpBenchOptions& o, const std::vector<std::string>& names,
                  const std::vector<int>& gaps, SequenceFrames& frames) {
  const int last = frames.last();
  std::size_t total_pairs = 0;
  for (int i = o.first; i <= last; i += o.stride)
    for (const int g : gaps)
      if (i + g <= last) ++total_pairs;
  if (total_pairs == 0) throw ConfigError("--first/--frames/--gaps: no frame pair in range");
  Outcomes outcomes;
  Progress progress("bench gicp sequence", total_pairs);
  for (int i = o.first; i <= last; i += o.stride) {
    frames.dropBefore(i);
    for (const int g : gaps) {
      if (i + g > last) continue;
      const auto& target = frames.at(i);
      const auto& source = frames.at(i + g);
      const Eigen::Isometry3d gt = target.second.inverse() * source.second;
      auto engines = makeEngines(target.first, source.first, o, names);
      for (const auto& name : names)
        outcomes[name][g].push_back(score(engines[name](), gt, i, i + g, o));
      progress.tick();
    }
  }
  progress.finish();
  return outcomes;
}

/// The summary of one engine at one gap: its JSON object, and its table line appended to `table`.
nlohmann::json gapRow(const std::string& name, int gap, const std::vector<PairOutcome>& v,
                      std::string& table) {
  std::vector<double> t, r, ms;
  int failures = 0, status_failures = 0, error_failures = 0;
  std::map<std::string, int> reasons;
  nlohmann::json failed = nlohmann::json::array();
  for (const auto& p : v) {
    t.push_back(p.t_err_m);
    r.push_back(p.r_err_deg);
    ms.push_back(p.ms);
    if (!p.failed) continue;
    ++failures;
    ++reasons[p.reason];
    (p.reason == "error" ? error_failures : status_failures) += 1;
    failed.push_back({{"target", p.target},
                      {"source", p.source},
                      {"reason", p.reason},
                      {"translation_error_m", std::isfinite(p.t_err_m) ? p.t_err_m : -1.0},
                      {"rotation_error_deg", p.r_err_deg}});
  }
  const double rate = static_cast<double>(failures) / static_cast<double>(v.size());
  nlohmann::json e;
  e["pairs"] = v.size();
  e["failures"] = failures;
  e["failure_rate"] = rate;
  e["status_failures"] = status_failures;  // not ok / not converged, as the engine says
  e["error_failures"] = error_failures;    // ok, but beyond a threshold
  e["failure_reasons"] = reasons;
  e["median_translation_error_m"] = median(t);
  e["p95_translation_error_m"] = percentile(t, 95.0);
  e["median_rotation_error_deg"] = median(r);
  e["p95_rotation_error_deg"] = percentile(r, 95.0);
  e["median_ms"] = median(ms);
  e["failed_pairs"] = failed;
  table += strf("%-12s %4d %6zu %8d %8.2f%% %9d %9.2f %9.2f %9.3f %9.3f %8.2f\n", name.c_str(), gap,
                v.size(), failures, 100.0 * rate, status_failures, median(t) * 1e3,
                percentile(t, 95.0) * 1e3, median(r), percentile(r, 95.0), median(ms));
  return e;
}

BenchReport runSequenceBench(const GicpBenchOptions& o) {
  checkSequenceOptions(o);
  const std::vector<std::string> names = selectEngines(o);
  SequenceFrames frames(o);  // the grabber checks the folder, its frames and the range
  const int last = frames.last();
  std::vector<int> gaps = o.gaps;
  std::sort(gaps.begin(), gaps.end());
  gaps.erase(std::unique(gaps.begin(), gaps.end()), gaps.end());
  Outcomes outcomes = runPairs(o, names, gaps, frames);

  nlohmann::json j;
  j["settings"] = {{"first", o.first},
                   {"last", last},
                   {"stride", o.stride},
                   {"gaps", gaps},
                   {"voxel_m", o.voxel_m},
                   {"threads", o.threads},
                   {"max_translation_error_m", o.max_translation_error_m},
                   {"max_rotation_error_deg", o.max_rotation_error_deg},
                   {"guess", "identity"}};
  std::string table =
      strf("%-12s %4s %6s %8s %9s %9s %9s %9s %9s %9s %8s\n", "engine", "gap", "pairs", "failures",
           "fail_rate", "status", "t_med_mm", "t_p95_mm", "r_med_deg", "r_p95_deg", "ms_med");
  for (const auto& name : names)
    for (const int g : gaps)
      if (!outcomes[name][g].empty())
        j["sequence"][name]["gap_" + std::to_string(g)] = gapRow(name, g, outcomes[name][g], table);
  std::ostringstream text;
  text << "gicp sequence: " << o.sequence << ", frames " << o.first << ".." << last << " every "
       << o.stride << ", identity guess, voxel " << o.voxel_m << " m, " << o.threads
       << " thread(s); failure = status not ok, not converged, or error > "
       << o.max_translation_error_m * 1e3 << " mm / " << o.max_rotation_error_deg
       << " deg against the ground truth\n"
       << table
       << "status = failures the engine reported itself; errors over all pairs; ms as in the "
          "pair mode (fast_gicp from depth, PCL align only)\n";
  return {j, text.str()};
}

}  // namespace

BenchReport runGicpBench(const GicpBenchOptions& o) {
  return o.sequence.empty() ? runPairBench(o) : runSequenceBench(o);
}

}  // namespace mapfuse::bench
