// `mapfuse bench view DIR`: the viewer in headless Chromium, time to the first complete frame and
// bytes loaded (modules/web view_bench.hpp).
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "mapfuse/web/view_bench.hpp"

namespace mapfuse::cli {

void add_bench_view(CLI::App& bench, Context&) {
  auto o = std::make_shared<web::ViewBenchOptions>();
  auto json = std::make_shared<JsonOption>();
  auto* cmd = bench.add_subcommand(
      "view", "Viewer in headless Chromium: time to first complete frame, bytes loaded");
  cmd->add_option("folder", o->folder, "Output folder (e.g. of pipelines/sim_rendezvous.yaml)")
      ->required();
  cmd->add_option("--runs", o->runs, "Page loads, each in a fresh browser")->capture_default_str();
  cmd->add_option("--point-budget", o->point_budget, "Most map points sent")->capture_default_str();
  json->add(*cmd, "the figures");
  cmd->add_option("--screenshot", o->screenshot_path, "Save the first run's first frame (PNG)");
  cmd->add_option("--width", o->browser.width_px, "Browser window width (px)")
      ->capture_default_str();
  cmd->add_option("--height", o->browser.height_px, "Browser window height (px)")
      ->capture_default_str();
  cmd->callback([o, json] {
    const web::ViewBenchResult r = web::benchView(*o);
    std::ostringstream out;
    out << "map: " << r.map_points_total << " points, payload " << r.map_payload_bytes
        << " bytes, server read+encode " << r.server_prepare_ms << " ms\n";
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
      const web::ViewBenchRun& run = r.runs[i];
      out << "run " << i + 1 << ": first complete frame " << run.first_frame_ms << " ms at load "
          << run.load_average << "; " << run.bytes_transferred << " bytes loaded, "
          << run.points_shown << " points drawn\n  phases (ms):";
      for (const char* phase : web::kViewPhases)
        out << " " << phase << " " << static_cast<long>(run.breakdown[phase].get<double>() + 0.5);
      out << "\n  browser CPU " << run.browser_cpu_ms << " ms:";
      for (const auto& [kind, ms] : run.cpu_ms_by_process.items())
        out << " " << kind << " " << ms.get<double>();
      out << "\n";
    }
    const nlohmann::json j = r;
    out << "median first frame " << j["first_frame_ms_median"].get<double>() << " ms\n";
    json->emit(j.dump(2) + "\n", out.str());
  });
}

}  // namespace mapfuse::cli
