// `mapfuse bench detector --sequence DIR [--frames N]`: time per 640x480 frame of the
// haar_histogram detector on one core (OpenCV's thread pool set to 1 thread for this command),
// with and without the grey-histogram verification (their difference is the verification's cost),
// and of the apriltag baseline when it is built. Thread CPU time and wall time; the machine may be
// shared, so run it twice.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/detection/detection_eval.hpp"
#include "mapfuse/detection/detector.hpp"
#include "mapfuse/io/image_io.hpp"

namespace mapfuse::cli {
namespace {

double cpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

struct DetectorBenchArgs {
  std::string sequence;
  int frames = 200;
  bool json = false;
};

}  // namespace

void add_bench_detector(CLI::App& bench, Context& ctx) {
  auto* cmd = bench.add_subcommand("detector", "Robot detector: ms per frame on one core");
  auto a = std::make_shared<DetectorBenchArgs>();
  cmd->add_option("--sequence", a->sequence, "Simulated robot folder (associations.txt)")
      ->required();
  cmd->add_option("--frames", a->frames, "Frames timed (evenly spread over the sequence)");
  cmd->add_flag("--json", a->json, "Print one JSON object");
  cmd->callback([a, &ctx] {
    cv::setNumThreads(1);  // one core, as the target says; this command only
    const auto files = detection::listSimFrames(a->sequence);
    if (files.empty()) throw InputError(a->sequence + ": no frames");
    std::vector<Frame> frames;
    const std::size_t n = std::min<std::size_t>(files.size(), static_cast<std::size_t>(a->frames));
    for (std::size_t i = 0; i < n; ++i) {
      const auto& f = files[i * files.size() / n];
      Frame fr;
      fr.color = io::readColorImage(f.rgb);
      fr.depth = io::readDepthImage(f.depth, io::kTumDepthUnitsPerMetre);
      fr.source = f.rgb;
      frames.push_back(std::move(fr));
    }
    auto& reg = ctx.registry.of<Detector>();
    std::vector<std::pair<std::string, std::string>> variants{
        {"haar_histogram (cascade + verification)", "{verify_histogram: true}"},
        {"haar_histogram (cascade only)", "{verify_histogram: false}"}};
    if (reg.has("apriltag")) variants.push_back({"apriltag", "{}"});
    nlohmann::json out = nlohmann::json::array();
    for (const auto& [name, params] : variants) {
      const Config cfg = Config::fromString(params, "<bench>");
      const std::string type = name.rfind("apriltag", 0) == 0 ? "apriltag" : "haar_histogram";
      auto det = reg.create(cfg, StageSpec{type, cfg.root(), cfg.root()});
      std::vector<double> cpu, wall;
      for (int rep = 0; rep < 2; ++rep)  // first pass warms caches, second is timed
        for (const auto& f : frames) {
          const double c0 = cpuMs();
          const auto w0 = std::chrono::steady_clock::now();
          const auto r = det->detect(f);
          if (rep == 1) {
            cpu.push_back(cpuMs() - c0);
            wall.push_back(
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0)
                    .count());
          }
          (void)r;
        }
      const double cm = detection::median(cpu), cp = detection::percentile(cpu, 0.95);
      const double wm = detection::median(wall), wp = detection::percentile(wall, 0.95);
      out.push_back({{"detector", name},
                     {"frames", cpu.size()},
                     {"cpu_ms_median", cm},
                     {"cpu_ms_p95", cp},
                     {"wall_ms_median", wm},
                     {"wall_ms_p95", wp}});
      if (!a->json)
        std::printf("%-42s cpu %.2f ms median, %.2f ms p95 | wall %.2f / %.2f ms (%zu frames)\n",
                    name.c_str(), cm, cp, wm, wp, cpu.size());
    }
    if (a->json) std::cout << out.dump(2) << "\n";
  });
}

}  // namespace mapfuse::cli
