// `mapfuse run PIPELINE.yaml [--set key.path=value]... [--out DIR]`
// `mapfuse run --from out/report.json [--set ...] [--out DIR]`: the configuration a run recorded.
#include <filesystem>
#include <iostream>

#include "cli.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/pipeline/pipeline.hpp"
#include "mapfuse/pipeline/provenance.hpp"
#ifdef MAPFUSE_HAVE_WEB
#include "mapfuse/web/viewer_server.hpp"
#include "view_flags.hpp"
#endif

namespace mapfuse::cli {

void add_run_command(CLI::App& app, Context& ctx) {
  struct Args {
    std::string pipeline;
    std::string from_report;
    std::vector<std::string> overrides;
    std::string out = "out";
    bool no_progress = false;
    bool view = false;
#ifdef MAPFUSE_HAVE_WEB
    HttpViewArgs http;
    CLI::Option* http_option = nullptr;  ///< --http given: view
#endif
  };
  auto args = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("run", "Run a pipeline and write its outputs");
  auto* pipeline = cmd->add_option("pipeline", args->pipeline, "Pipeline YAML file");
  auto* from = cmd->add_option("--from", args->from_report,
                               "Run the configuration a report.json recorded (instead of a YAML)")
                   ->check(CLI::ExistingFile);
  pipeline->excludes(from);
  cmd->add_option("--set", args->overrides, "Override a value: key.path=value (repeatable)");
  cmd->add_option("--out,-o", args->out, "Output folder")->capture_default_str();
  cmd->add_flag("--no-progress", args->no_progress, "No progress bar");
#ifdef MAPFUSE_HAVE_WEB
  cmd->add_flag("--view", args->view,
                "Show the run in a browser while it goes on (the live folder with fusion.mode: "
                "live), then its outputs until Ctrl-C");
  args->http_option =
      cmd->add_option("--http", args->http.http,
                      "The viewer's address (ADDR:PORT; port 0 picks one); implies --view")
          ->capture_default_str();
  addHttpViewOptions(cmd, args->http);
#endif
  cmd->callback([&ctx, args] {
    if (args->pipeline.empty() && args->from_report.empty())
      throw CLI::RequiredError("a pipeline YAML file or --from REPORT.json");
    const Config cfg = args->from_report.empty()
                           ? Config::load(args->pipeline, args->overrides)
                           : configFromReport(args->from_report, args->overrides);
    RunOptions options;
    options.out_dir = args->out;
    options.progress = !args->no_progress;
    options.overrides = args->overrides;
#ifdef MAPFUSE_HAVE_WEB
    // The viewer starts before the run: it shows <out>/live while a live run publishes there,
    // then the final outputs (docs/viewer.md).
    std::unique_ptr<web::ViewerServer> viewer;
    if (args->view || args->http_option->count() > 0) {
      std::filesystem::create_directories(args->out);
      viewer = startViewer(args->out, args->http);
    }
#endif
    const RunSummary summary = runPipeline(cfg, ctx.registry, options);
    std::cout << "mapfuse run: " << summary.report.value("frames_read", 0) << " frames, "
              << summary.report["map"].value("points", 0) << " map points, "
              << summary.report.value("wall_time_s", 0.0) << " s\n";
    for (const auto& f : summary.outputs) std::cout << "  wrote " << f << "\n";
#ifdef MAPFUSE_HAVE_WEB
    if (viewer) serveUntilStopped(*viewer, args->out);
#endif
    // Outputs fail one at a time (the others are written); a run that lost one still fails.
    const auto failed = summary.report.value("outputs_failed", nlohmann::json::object());
    if (!failed.empty()) {
      std::string what;
      for (const auto& [name, why] : failed.items())
        what += (what.empty() ? "" : "; ") + name + " (" + why.get<std::string>() + ")";
      throw IoError(std::to_string(failed.size()) + " output(s) not written: " + what +
                    "; the others are in " + args->out + " (report.json lists them)");
    }
  });
}

void add_validate_command(CLI::App& app, Context& ctx) {
  auto pipeline = std::make_shared<std::string>();
  auto overrides = std::make_shared<std::vector<std::string>>();
  auto* cmd =
      app.add_subcommand("validate", "Check a pipeline (names, keys, types) without running it");
  cmd->add_option("pipeline", *pipeline, "Pipeline YAML file")->required();
  cmd->add_option("--set", *overrides, "Override a value: key.path=value (repeatable)");
  cmd->callback([&ctx, pipeline, overrides] {
    const Config cfg = Config::load(*pipeline, *overrides);
    validatePipeline(cfg, ctx.registry);
    std::cout << *pipeline << ": valid\n";
  });
}

}  // namespace mapfuse::cli
