// `mapfuse serve --listen ADDR --store DIR [--tls-ca F --tls-cert F --tls-key F | --insecure]
//                [--robots N] [--pipeline P.yaml] [--out DIR]`
// The server of the distributed runtime (docs/distributed.md): stores every chunk durably before
// acknowledging it, reports what it holds after a restart, and runs the pipeline's fusion when N
// robots have finished (or on a Fuse call), writing the same outputs as `mapfuse run`.
//
// `mapfuse download --server ADDR --out DIR [--wait-s S] [--tls-ca F --tls-cert F --tls-key F |
//                   --insecure]`: fetches the server's fused outputs (DownloadResults), each file
// written atomically. Defined here, next to `serve`, because it needs the same module and options.
#include <atomic>
#include <chrono>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/params.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/download.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/pipeline/fusion_server.hpp"
#include "mapfuse/pipeline/pipeline.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "tls_flags.hpp"
#ifdef MAPFUSE_HAVE_WEB
#include "mapfuse/web/viewer_server.hpp"
#include "view_flags.hpp"
#endif

namespace mapfuse::cli {
namespace {

std::atomic<bool> g_stop{false};  // set by SIGINT / SIGTERM only
extern "C" void onStopSignal(int) {
  g_stop = true;
}

struct ServeArgs {
  std::string listen = "0.0.0.0:50051";
  std::string store;
  net::TlsOptions tls;
  int robots = 0;
  std::string pipeline;
  std::vector<std::string> overrides;
  std::string out = "out";
  std::string sync = "full";
  bool exit_after_fuse = false;
  double exit_grace_s = 10.0;
  int crash_after_chunks = 0;
  double gone_after_s = 0.0;
#ifdef MAPFUSE_HAVE_WEB
  std::string http;  ///< the viewer's ADDR:PORT; "" = no viewer
  HttpViewArgs view;
#endif
};

net::MapServerOptions serverOptions(const ServeArgs& a) {
  if (a.store.empty()) throw ConfigError("--store DIR is required");
  net::MapServerOptions o;
  o.listen_address = a.listen;
  o.store_dir = a.store;
  o.out_dir = a.out;
  o.tls = a.tls;
  o.expected_robots = a.robots;
  o.crash_after_chunks = a.crash_after_chunks;
  if (a.sync != "full" && a.sync != "normal") throw ConfigError("--sync: full or normal");
  o.sync = a.sync == "full" ? net::UploadStore::Sync::kFull : net::UploadStore::Sync::kNormal;
  o.gone_after_s = a.gone_after_s;
  return o;
}

void printHeldUploads(const net::MapServer& server) {
  for (const auto& u : server.store().uploads())
    std::cout << "holds robot " << u.robot << " upload " << u.upload_id << ": " << u.chunks << "/"
              << u.total << " chunks, " << u.keyframes << " keyframes, " << u.bytes << " bytes"
              << (u.complete ? " (complete)" : "") << "\n";
  std::cout << "listening on port " << server.port() << std::endl;
}

/// Until SIGINT/SIGTERM, or with --exit-after-fuse until the fusion has run; then shuts down
/// and reports the fusion's outcome.
void serveUntilStopped(net::MapServer& server, const ServeArgs& a, Context& ctx) {
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (a.exit_after_fuse) {
      const net::FuseOutcome f = server.lastFusion();
      if (f.ok || !f.error.empty()) break;
    }
  }
  // Agents waiting for their peers learn from the status that the server is finishing, so they
  // leave instead of waiting for a server that is gone (issue 22).
  if (a.exit_after_fuse && !g_stop) server.announceFinishing(a.exit_grace_s);
  server.shutdown();
  const net::FuseOutcome f = server.lastFusion();
  if (!f.error.empty()) {
    logger().error("fusion failed: {}", f.error);
    ctx.exit_code = 1;
  }
  for (const auto& out : f.outputs) std::cout << out << "\n";
}

void serve(const ServeArgs& a, Context& ctx) {
  checkTls(a.tls);
  const net::MapServerOptions o = serverOptions(a);
  std::unique_ptr<Config> cfg;
  PipelineSpec spec;
  net::FuseFunction fuse;
  net::LiveHooks live_hooks;
  std::unique_ptr<LiveFusionServer> live;
  const net::UploadStore* store = nullptr;
  if (!a.pipeline.empty()) {
    cfg = std::make_unique<Config>(Config::load(a.pipeline, a.overrides));
    validatePipeline(*cfg, ctx.registry);  // bad YAML fails now, not after the uploads
    spec = parsePipeline(*cfg, ctx.registry);
    checkOutputsCanBeWritten(spec, a.out);
    if (spec.fusion.mode == FusionMode::kLive) {
      live = std::make_unique<LiveFusionServer>(*cfg, ctx.registry, spec, a.out);
      live_hooks = live->hooks();
    }
    fuse = batchFusion(*cfg, ctx.registry, spec, a.out, store);
  }
  net::MapServer server(o, fuse, live_hooks);
  store = &server.store();
  printHeldUploads(server);
#ifdef MAPFUSE_HAVE_WEB
  std::unique_ptr<web::ViewerServer> viewer;  // the out folder, in a browser (docs/viewer.md)
  if (!a.http.empty()) {
    std::filesystem::create_directories(a.out);
    HttpViewArgs v = a.view;
    v.http = a.http;
    viewer = startViewer(a.out, v);
  }
#endif
  serveUntilStopped(server, a, ctx);
}

struct DownloadArgs {
  net::DownloadOptions options;
  std::string out = "results";
};

void download(const DownloadArgs& a, Context& ctx) {
  checkTls(a.options.tls);
  const net::DownloadReport r = net::downloadResults(a.options, a.out);
  for (const auto& f : r.files) std::cout << f << "\n";
  std::cout << r.files.size() << " files, " << r.bytes << " bytes" << std::endl;
  if (r.failed.empty()) return;
  // A partial fusion: what could be written is here; say what is missing and why, and exit 1.
  std::cerr << "mapfuse: error: the server's fusion wrote " << r.files.size() << " files but "
            << r.failed.size() << " of its outputs failed:\n";
  for (const auto& f : r.failed) std::cerr << "  " << f.name << ": " << f.reason << "\n";
  ctx.exit_code = 1;
}

void addDownloadCommand(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<DownloadArgs>();
  auto* cmd = app.add_subcommand("download", "Fetch the fused outputs from a `mapfuse serve`");
  cmd->add_option("--server", a->options.server_address, "Server address HOST:PORT")->required();
  cmd->add_option("--out,-o", a->out, "Folder for the outputs")->capture_default_str();
  cmd->add_option("--wait-s", a->options.wait_for_fusion_s,
                  "Wait this long for the server to finish fusing (s; 0: fail if it has not)")
      ->capture_default_str();
  cmd->add_option("--server-wait-s", a->options.retry.unreachable_wait_s,
                  "Keep retrying an unreachable server this long (s)")
      ->capture_default_str();
  addTlsOptions(cmd, a->options.tls);
  cmd->callback([a, &ctx] { download(*a, ctx); });
}

}  // namespace

void add_serve_command(CLI::App& app, Context& ctx) {
  addDownloadCommand(app, ctx);
  auto a = std::make_shared<ServeArgs>();
  auto* cmd = app.add_subcommand("serve", "Server of the distributed runtime: store uploads, fuse");
  cmd->add_option("--listen", a->listen, "Address to listen on (HOST:PORT; port 0 picks one)")
      ->capture_default_str();
  cmd->add_option("--store", a->store, "Folder of the durable store (SQLite)")->required();
  addTlsOptions(cmd, a->tls);
  cmd->add_option("--robots", a->robots, "Fuse when this many robots have finished (0: on Fuse)");
  cmd->add_option("--pipeline", a->pipeline, "Pipeline YAML whose fusion: and outputs: to run");
  cmd->add_option("--set", a->overrides, "Override a pipeline value: key.path=value");
  cmd->add_option("--out,-o", a->out, "Output folder of the fusion")->capture_default_str();
  cmd->add_option("--sync", a->sync, "SQLite synchronous mode: full (fsync per chunk) or normal")
      ->capture_default_str();
  cmd->add_flag("--exit-after-fuse", a->exit_after_fuse, "Exit once the fusion has run");
  cmd->add_option("--exit-grace-s", a->exit_grace_s,
                  "With --exit-after-fuse: stay this long at most for every robot to learn that "
                  "the server is finishing (s)")
      ->capture_default_str();
  cmd->add_option("--gone-after-s", a->gone_after_s,
                  "Live: robots silent this long (or that never streamed, since the start) once "
                  "the others have ended are taken as gone and the final fusion uses what they "
                  "streamed; one that streams again later is fused in a new final round (s; 0: "
                  "wait for them)")
      ->capture_default_str();
  cmd->add_option("--crash-after-chunks", a->crash_after_chunks,
                  "Fault injection for tests: SIGKILL itself after storing N chunks")
      ->group("");  // hidden from --help
#ifdef MAPFUSE_HAVE_WEB
  cmd->add_option("--http", a->http, "Also show the out folder in a browser at ADDR:PORT");
  addHttpViewOptions(cmd, a->view);
#endif
  cmd->callback([a, &ctx] { serve(*a, ctx); });
}

}  // namespace mapfuse::cli
