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
  double first_frame_ms = 0;  ///< performance.now() at the first complete frame
  /// The machine's 1-minute load average (/proc/loadavg) when the run ended: wall times are
  /// comparable only at a similar load.
  double load_average = 0;
  double bytes_transferred = 0;  ///< every resource of the page (transferSize, headers too)
  std::size_t points_shown = 0;
  /// CPU (user + system) of every browser process from navigation start to the first complete
  /// frame: the cost a busy machine does not inflate, unlike the wall time above.
  double browser_cpu_ms = 0;
  /// The same per kind of process (HeadlessBrowser::cpuSecondsByProcess), ms.
  nlohmann::json cpu_ms_by_process;
  /// The page's performance marks: ms since navigation start (head, script, webgl_context,
  /// map_received, <part>_received, map_parsed, map_built, loaded, render_submitted, rendered,
  /// first_frame).
  nlohmann::json milestones;
  /// Per loaded file: {start, request, response_start, end} in ms since navigation start, and
  /// bytes (transfer, body as sent, body decoded); "" is the page itself.
  nlohmann::json resources;
  /// The first frame's wall time cut into consecutive phases (ms, they sum to first_frame_ms):
  /// see breakdownOf.
  nlohmann::json breakdown;
};

/// The phases of breakdownOf, in order.
inline const char* const kViewPhases[] = {"page",          "scripts_download", "scripts_compile",
                                          "webgl_context", "wait_data",        "build",
                                          "render_submit", "gpu_draw",         "present"};

/// Consecutive phases of a run from its milestones and resources, in order: page (index.html
/// received), scripts_download (the last of three.js, OrbitControls and viewer.js received),
/// scripts_compile (until viewer.js runs), webgl_context (the renderer made), wait_data (until
/// the last of the map and the JSON parts arrived, 0 when they were there), build (map parsed,
/// geometry, table: JavaScript), render_submit (three.js compiles shaders, uploads buffers,
/// queues the draws), gpu_draw (gl.finish: the GPU process draws; SwiftShader rasterises on the
/// CPU), present (until the next animation frame).
nlohmann::json breakdownOf(const nlohmann::json& milestones, const nlohmann::json& resources);

struct ViewBenchResult {
  double server_prepare_ms = 0;  ///< reading and encoding the map before serving
  std::size_t map_payload_bytes = 0;
  std::size_t map_points_total = 0;
  std::vector<ViewBenchRun> runs;
};

ViewBenchResult benchView(const ViewBenchOptions& options);
void to_json(nlohmann::json& j, const ViewBenchResult& r);

}  // namespace mapfuse::web
