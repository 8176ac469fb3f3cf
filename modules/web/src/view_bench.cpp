#include "mapfuse/web/view_bench.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/web/map_payload.hpp"
#include "mapfuse/web/output_folder.hpp"
#include "mapfuse/web/viewer_server.hpp"

namespace mapfuse::web {
namespace {

// Everything the run reports from the page's Performance API, in one evaluation.
const char* const kTimingScript = R"js((() => {
  const nav = performance.getEntriesByType('navigation')[0];
  const res = performance.getEntriesByType('resource');
  const entry = (e) => ({start: e.startTime, request: e.requestStart,
                         response_start: e.responseStart, end: e.responseEnd,
                         bytes: e.transferSize, body: e.encodedBodySize,
                         decoded: e.decodedBodySize});
  const resources = {'': Object.assign(entry(nav), {
    fetch: nav.fetchStart, connect: nav.connectStart, connected: nav.connectEnd,
    dom_interactive: nav.domInteractive, dom_content_loaded: nav.domContentLoadedEventStart})};
  for (const e of res) resources[e.name.replace(location.origin + '/', '')] = entry(e);
  return {
    marks: Object.fromEntries(performance.getEntriesByType('mark').map(
        (m) => [m.name, m.startTime])),
    resources,
    bytes: [nav].concat(res).reduce((s, e) => s + e.transferSize, 0),
  };
})())js";

double loadAverage() {
  std::ifstream in("/proc/loadavg");
  double l = 0;
  in >> l;
  return l;
}

double at(const nlohmann::json& j, const std::string& key, double fallback = 0) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

}  // namespace

nlohmann::json breakdownOf(const nlohmann::json& m, const nlohmann::json& resources) {
  const auto end_of = [&](const std::string& name) {
    return resources.contains(name) ? at(resources[name], "end") : 0.0;
  };
  const double page = end_of("");
  const double scripts =
      std::max({end_of("three/three.min.js"), end_of("three/examples/js/controls/OrbitControls.js"),
                end_of("viewer.js"), page});
  const double script = std::max(at(m, "script"), scripts);
  const double context = std::max(at(m, "webgl_context"), script);
  double data = 0;
  for (const auto& [name, t] : m.items())
    if (name.size() > 9 && name.compare(name.size() - 9, 9, "_received") == 0)
      data = std::max(data, t.get<double>());
  data = std::max(data, context);
  const double loaded = std::max(at(m, "loaded"), data);
  const double submitted = std::max(at(m, "render_submitted"), loaded);
  const double rendered = std::max(at(m, "rendered"), submitted);
  const double first = std::max(at(m, "first_frame"), rendered);
  nlohmann::json b = nlohmann::json::object();
  b["page"] = page;
  b["scripts_download"] = scripts - page;
  b["scripts_compile"] = script - scripts;
  b["webgl_context"] = context - script;
  b["wait_data"] = data - context;
  b["build"] = loaded - data;
  b["render_submit"] = submitted - loaded;
  b["gpu_draw"] = rendered - submitted;
  b["present"] = first - rendered;
  return b;
}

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
    // The browser is started and has a blank page loaded before the page is opened in it, as a
    // user's browser would: its own start-up is not the viewer's time (nor CPU).
    browser.open("about:blank");
    browser.waitFor("document.readyState === 'complete'", o.timeout_s);
    const auto by0 = browser.cpuSecondsByProcess();
    const double cpu0 = browser.cpuSeconds();
    browser.navigate(server.url());
    browser.waitFor("document.body.dataset.ready || document.body.dataset.error", o.timeout_s);
    const auto by1 = browser.cpuSecondsByProcess();
    const double cpu1 = browser.cpuSeconds();
    if (const auto err = browser.evaluate("document.body.dataset.error || ''");
        !err.get<std::string>().empty())
      throw Error("bench view: the page failed: " + err.get<std::string>());
    ViewBenchRun run;
    run.first_frame_ms =
        std::stod(browser.evaluate("document.body.dataset.firstFrameMs").get<std::string>());
    const nlohmann::json timing = browser.evaluate(kTimingScript);
    run.load_average = loadAverage();
    run.bytes_transferred = timing.at("bytes").get<double>();
    run.milestones = timing.at("marks");
    run.resources = timing.at("resources");
    run.breakdown = breakdownOf(run.milestones, run.resources);
    run.points_shown = std::stoul(
        browser.evaluate("document.getElementById('status').dataset.points").get<std::string>());
    // The waits (50 ms evaluations) run in the page too: a few ms, counted here.
    run.browser_cpu_ms = 1e3 * (cpu1 - cpu0);
    run.cpu_ms_by_process = nlohmann::json::object();
    for (const auto& [kind, s] : by1) {
      const auto before = by0.find(kind);
      run.cpu_ms_by_process[kind] = 1e3 * (s - (before == by0.end() ? 0.0 : before->second));
    }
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
                    {"load_average", run.load_average},
                    {"bytes_transferred", run.bytes_transferred},
                    {"points_shown", run.points_shown},
                    {"browser_cpu_ms", run.browser_cpu_ms},
                    {"cpu_ms_by_process", run.cpu_ms_by_process},
                    {"breakdown_ms", run.breakdown},
                    {"milestones_ms", run.milestones},
                    {"resources", run.resources}});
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
