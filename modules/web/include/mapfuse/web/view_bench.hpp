#pragma once
// `mapfuse bench view`: how long the viewer takes, in a real browser (headless Chromium with
// software WebGL), from navigation start to the first complete frame of an output folder's map,
// and how many bytes the page loads for it.
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/web/headless_browser.hpp"

namespace mapfuse::web {

struct ViewBenchOptions {
  std::string folder;
  std::size_t point_budget = 1000000;
  int runs = 3;  ///< each in a fresh browser (cold cache)
  double timeout_s = 120;
  BrowserOptions browser;
  std::string screenshot_path;  ///< "": none; else the first run's first frame as PNG
};

struct ViewBenchRun {
  double first_frame_ms = 0;     ///< performance.now() at the first complete frame
  double bytes_transferred = 0;  ///< every resource of the page (transferSize, headers too)
  std::size_t points_shown = 0;
  /// CPU (user + system) of every browser process from navigation start to the first complete
  /// frame: the cost a busy machine does not inflate, unlike the wall time above.
  double browser_cpu_ms = 0;
  nlohmann::json milestones;  ///< ms since navigation start: script, map_fetched, map_built, ...
  nlohmann::json resources;   ///< per loaded file: [start, end] in ms since navigation start
};

struct ViewBenchResult {
  double server_prepare_ms = 0;  ///< reading and encoding the map before serving
  std::size_t map_payload_bytes = 0;
  std::size_t map_points_total = 0;
  std::vector<ViewBenchRun> runs;
};

ViewBenchResult benchView(const ViewBenchOptions& options);
void to_json(nlohmann::json& j, const ViewBenchResult& r);

}  // namespace mapfuse::web
