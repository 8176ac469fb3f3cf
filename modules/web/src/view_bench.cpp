#include "mapfuse/web/view_bench.hpp"

#include <algorithm>
#include <chrono>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/web/map_payload.hpp"
#include "mapfuse/web/output_folder.hpp"
#include "mapfuse/web/viewer_server.hpp"

namespace mapfuse::web {

ViewBenchResult benchView(const ViewBenchOptions& o) {
  if (o.runs < 1) throw ConfigError("bench view: runs must be >= 1");
  ViewBenchResult result;
  {
    // The same work the server does before it prints its URL, timed on its own.
    const auto t0 = std::chrono::steady_clock::now();
    OutputFolder folder(o.folder, o.point_budget);
    const auto payload = folder.mapPayload();
    result.server_prepare_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    result.map_payload_bytes = payload->size();
    std::size_t total = 0;
    (void)decodeMapPayload(*payload, &total);
    result.map_points_total = total;
  }
  ViewerOptions vo;
  vo.folder = o.folder;
  vo.port = 0;
  vo.point_budget = o.point_budget;
  ViewerServer server(vo);
  for (int i = 0; i < o.runs; ++i) {
    HeadlessBrowser browser(o.browser);
    const double cpu0 = browser.cpuSeconds();
    browser.open(server.url());
    browser.waitFor("document.body.dataset.ready || document.body.dataset.error", o.timeout_s);
    const double cpu1 = browser.cpuSeconds();
    if (const auto err = browser.evaluate("document.body.dataset.error || ''");
        !err.get<std::string>().empty())
      throw Error("bench view: the page failed: " + err.get<std::string>());
    ViewBenchRun run;
    run.first_frame_ms =
        std::stod(browser.evaluate("document.body.dataset.firstFrameMs").get<std::string>());
    run.bytes_transferred =
        browser
            .evaluate(
                "performance.getEntriesByType('navigation').concat("
                "performance.getEntriesByType('resource')).reduce((s, e) => s + e.transferSize, 0)")
            .get<double>();
    run.points_shown = std::stoul(
        browser.evaluate("document.getElementById('status').dataset.points").get<std::string>());
    run.milestones = nlohmann::json::parse(
        browser.evaluate("document.body.dataset.marks || '{}'").get<std::string>());
    // The waits (50 ms evaluations) run in the page too: a few ms, counted here.
    run.browser_cpu_ms = 1e3 * (cpu1 - cpu0);
    run.resources = browser.evaluate(
        "Object.fromEntries(performance.getEntriesByType('resource').map((e) => "
        "[e.name.replace(location.origin + '/', ''), [Math.round(e.startTime), "
        "Math.round(e.responseEnd)]]))");
    result.runs.push_back(run);
    if (i == 0 && !o.screenshot_path.empty())
      writeFileAtomically(o.screenshot_path, browser.screenshotPng());
  }
  return result;
}

void to_json(nlohmann::json& j, const ViewBenchResult& r) {
  nlohmann::json runs = nlohmann::json::array();
  std::vector<double> ms;
  for (const auto& run : r.runs) {
    runs.push_back({{"first_frame_ms", run.first_frame_ms},
                    {"bytes_transferred", run.bytes_transferred},
                    {"points_shown", run.points_shown},
                    {"browser_cpu_ms", run.browser_cpu_ms},
                    {"milestones_ms", run.milestones},
                    {"resources_ms", run.resources}});
    ms.push_back(run.first_frame_ms);
  }
  std::sort(ms.begin(), ms.end());
  j = {{"server_prepare_ms", r.server_prepare_ms},
       {"map_payload_bytes", r.map_payload_bytes},
       {"map_points_total", r.map_points_total},
       {"first_frame_ms_median", ms.empty() ? 0.0 : ms[ms.size() / 2]},
       {"first_frame_ms_max", ms.empty() ? 0.0 : ms.back()},
       {"runs", runs}};
}

}  // namespace mapfuse::web
