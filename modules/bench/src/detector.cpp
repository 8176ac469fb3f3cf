#include "mapfuse/bench/detector.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/stats.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/detection/detection_eval.hpp"
#include "mapfuse/detection/detector.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::bench {
namespace {

/// OpenCV's pool at one thread while this object lives; the previous setting is restored.
class OneOpenCvThread {
 public:
  OneOpenCvThread() : previous_(cv::getNumThreads()) { cv::setNumThreads(1); }
  ~OneOpenCvThread() { cv::setNumThreads(previous_); }
  OneOpenCvThread(const OneOpenCvThread&) = delete;
  OneOpenCvThread& operator=(const OneOpenCvThread&) = delete;

 private:
  int previous_;
};

struct Variant {
  std::string name, stage_yaml;
};

std::vector<Variant> variantsOf(const DetectorBenchOptions& a, bool have_apriltag) {
  std::vector<Variant> v;
  for (const auto& s : a.variants) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw ConfigError("--variant '" + s + "': expected NAME={type: T, params: {...}}");
    v.push_back({s.substr(0, eq), s.substr(eq + 1)});
  }
  if (!v.empty()) return v;
  v.push_back({"haar_histogram (cascade + verification)",
               "{type: haar_histogram, params: {verify_histogram: true}}"});
  v.push_back({"haar_histogram (cascade only)",
               "{type: haar_histogram, params: {verify_histogram: false}}"});
  if (have_apriltag) v.push_back({"apriltag", "{type: apriltag}"});
  return v;
}

}  // namespace

BenchReport runDetectorBench(const DetectorBenchOptions& a, PluginRegistry& registry) {
  const OneOpenCvThread one_core;  // the target is per frame on one core
  const auto files = detection::listSimFrames(a.sequence);
  if (files.empty()) throw InputError(a.sequence + ": no frames");
  std::vector<Frame> frames;
  const std::size_t n = std::min<std::size_t>(files.size(), static_cast<std::size_t>(a.frames));
  for (std::size_t i = 0; i < n; ++i) {
    const auto& f = files[i * files.size() / n];
    Frame fr;
    fr.color = io::readColorImage(f.rgb);
    fr.depth = io::readDepthImage(f.depth, io::kTumDepthUnitsPerMetre);
    fr.source = f.rgb;
    frames.push_back(std::move(fr));
  }
  auto& reg = registry.of<Detector>();
  nlohmann::json out = nlohmann::json::array();
  std::string table;
  double first_cpu = 0;
  for (const auto& v : variantsOf(a, reg.has("apriltag"))) {
    const Config cfg = Config::fromString(v.stage_yaml, "<--variant " + v.name + ">");
    auto det = reg.create(cfg, parseStageSpec(cfg, cfg.root(), "detector"));
    std::vector<double> cpu, wall;
    std::size_t found = 0;
    for (int rep = 0; rep < 2; ++rep)  // first pass warms caches, second is timed
      for (const auto& f : frames) {
        const double c0 = threadCpuMs();
        const auto w0 = std::chrono::steady_clock::now();
        const auto r = det->detect(f);
        if (rep == 1) {
          cpu.push_back(threadCpuMs() - c0);
          wall.push_back(msSince(w0));
          found += r.detections.empty() ? 0 : 1;
        }
      }
    const double cm = median(cpu), cp = percentile(cpu, 95.0);
    const double wm = median(wall), wp = percentile(wall, 95.0);
    if (out.empty()) first_cpu = cm;
    out.push_back({{"detector", v.name},
                   {"stage", v.stage_yaml},
                   {"frames", cpu.size()},
                   {"frames_with_detection", found},
                   {"cpu_ms_median", cm},
                   {"cpu_ms_p95", cp},
                   {"wall_ms_median", wm},
                   {"wall_ms_p95", wp},
                   {"cpu_ratio_to_first", first_cpu > 0 ? cm / first_cpu : 1.0}});
    char line[512];
    std::snprintf(line, sizeof(line),
                  "%-42s cpu %6.2f ms median, %6.2f p95 | wall %6.2f / %6.2f | x%.2f of first | "
                  "%zu/%zu frames with a detection\n",
                  v.name.c_str(), cm, cp, wm, wp, first_cpu > 0 ? cm / first_cpu : 1.0, found,
                  cpu.size());
    table += line;
  }
  return {out, table};
}

}  // namespace mapfuse::bench
