// `mapfuse agent PIPELINE.yaml --robot ID --server ADDR --listen ADDR --peers ID=ADDR,...
//                [--state DIR] [--server-wait-s S] [--peer-wait-s S]
//                [--tls-ca F --tls-cert F --tls-key F | --insecure]`
// One robot of a pipeline as its own process (docs/distributed.md): the same RobotRunner as the
// embedded `mapfuse run`, talking to its peers and the server over gRPC. The upload is kept in the
// state folder until the server has acknowledged all of it, so a restarted agent resumes without
// duplicates; one whose upload the server already holds complete does not run its robot again
// unless a peer may still ask it for keyframes. After its upload the agent keeps answering its
// peers until they have uploaded too.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/log_sender.hpp"
#include "mapfuse/pipeline/multi_robot.hpp"
#include "mapfuse/pipeline/pipeline.hpp"
#include "mapfuse/pipeline/simulated_robot.hpp"
#include "tls_flags.hpp"

namespace mapfuse::cli {
namespace {

struct AgentArgs {
  std::string pipeline;
  std::vector<std::string> overrides;
  int robot = 0;
  std::string server;
  std::string listen = "0.0.0.0:0";
  std::vector<std::string> peers;
  std::string state;
  std::string sim_dir;
  net::TlsOptions tls;
  double linger_s = 600.0;
  double server_wait_s = net::RetryPolicy::server().unreachable_wait_s;
  double peer_wait_s = net::RetryPolicy::peer().unreachable_wait_s;
  bool progress = false;
  net::LiveUploadOptions live;
  std::string shared_pose;
};

/// agent_report.json's `live_upload`: what streaming the log did.
nlohmann::json liveUploadJson(const net::LiveUploadReport& r) {
  std::vector<double> lat = r.ack_latency_ms;
  std::sort(lat.begin(), lat.end());
  nlohmann::json j = {{"entries", r.entries},
                      {"skipped_held_by_server", r.skipped_held},
                      {"writes", r.sent},
                      {"acknowledged", r.acknowledged},
                      {"streams", r.streams},
                      {"payload_bytes_sent", r.bytes_sent},
                      {"outbox_peak_bytes", r.outbox_peak_bytes},
                      {"keyframes_memory_only", r.memory_only},
                      {"keyframes_degraded", r.keyframes_degraded},
                      {"degraded_bytes_saved", r.degraded_bytes_saved},
                      {"keyframes_refined", r.keyframes_refined},
                      {"refined_bytes", r.refined_bytes},
                      {"catch_up_s", r.catch_up_s},
                      {"frame_changes", r.frame_changes}};
  if (!lat.empty())
    j["ack_latency_ms"] = {{"median", lat[lat.size() / 2]},
                           {"p95", lat[static_cast<std::size_t>(0.95 * (lat.size() - 1))]}};
  if (r.frame) {
    const Eigen::Isometry3d& T = r.frame->T_group_robot;
    std::vector<double> m;
    for (int row = 0; row < 4; ++row)
      for (int c = 0; c < 4; ++c) m.push_back(T.matrix()(row, c));
    j["shared_frame"] = {{"reference_robot", r.frame->reference_robot},
                         {"members", r.frame->members},
                         {"T_group_robot", m},
                         {"version", r.frame->version}};
  }
  return j;
}

/// A simulated robot (no grabber in the pipeline) reads the rendering of the pipeline's scene:
/// `mapfuse simulate SCENE --out DIR` (or an earlier `mapfuse run`, in <out>/sim).
void useSimulation(const Config& cfg, PipelineSpec& spec, const std::string& sim_dir) {
  for (auto& r : spec.robots) {
    if (!r.grabber.type.empty()) continue;
    if (sim_dir.empty())
      throw ConfigError("robot " + std::to_string(r.id) + " is simulated: give the rendering of " +
                        spec.simulate.scene + " with --sim-dir (mapfuse simulate SCENE --out DIR)");
    const auto folder = std::filesystem::path(sim_dir) / r.name;
    if (!std::filesystem::is_directory(folder))
      throw ConfigError(folder.string() + ": no rendering of " + r.name);
    r.grabber = simulatedGrabber(cfg, folder, r.name + ".grabber");
    r.simulated = true;
  }
}

/// Whether the server holds a complete upload of every peer (one status call; an unreachable
/// server is waited for like any other server call).
bool peersDone(net::GrpcTransport& transport, const std::map<int, std::string>& peers,
               double unreachable_wait_s = -1.0) {
  const auto done = transport.robotsDone(unreachable_wait_s);
  return std::all_of(peers.begin(), peers.end(), [&](const auto& p) {
    return std::find(done.begin(), done.end(), p.first) != done.end();
  });
}

/// Asks the server every second, in the background, until it holds a complete upload of every
/// peer. For a robot that runs again only to answer its peers: a server started with
/// --exit-after-fuse may be gone by the end of that run, and then nobody could tell it that its
/// peers are done.
class PeersDoneWatch {
 public:
  PeersDoneWatch(net::GrpcTransport& transport, const std::map<int, std::string>& peers)
      : thread_([this, &transport, &peers] { watch(transport, peers); }) {}
  ~PeersDoneWatch() {
    stop_ = true;
    thread_.join();
  }
  PeersDoneWatch(const PeersDoneWatch&) = delete;
  PeersDoneWatch& operator=(const PeersDoneWatch&) = delete;
  bool done() const { return done_; }

 private:
  void watch(net::GrpcTransport& transport, const std::map<int, std::string>& peers) {
    while (!stop_ && !done_) {
      try {
        done_ = peersDone(transport, peers, 0.0);  // one attempt a second, no retry log
      } catch (const Error& e) {
        logger().debug("status: {}", e.what());
      }
      for (int i = 0; i < 10 && !stop_ && !done_; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  std::atomic<bool> stop_{false}, done_{false};
  std::thread thread_;  // last: starts after the flags exist
};

net::GrpcTransportOptions transportOptions(const AgentArgs& a, const PipelineSpec& spec) {
  net::GrpcTransportOptions o;
  o.robot = a.robot;
  o.server_address = a.server;
  o.listen_address = a.listen;
  o.peers = net::parsePeers(a.peers);
  o.tls = a.tls;
  o.server_retry.unreachable_wait_s = a.server_wait_s;
  o.peer_retry.unreachable_wait_s = a.peer_wait_s;
  o.state_dir = a.state.empty() ? std::filesystem::path() : std::filesystem::path(a.state);
  o.live = spec.fusion.mode == FusionMode::kLive;
  o.live_upload = a.live;
  o.live_upload.shared_pose_file = !a.shared_pose.empty() ? std::filesystem::path(a.shared_pose)
                                   : a.state.empty()
                                       ? std::filesystem::path()
                                       : std::filesystem::path(a.state) / "shared_pose.tum";
  if (const std::string why = o.live_upload.validate(); !why.empty()) throw ConfigError(why);
  return o;
}

/// The upload of a previous run of this agent that the server holds complete ("live log", an
/// upload id), or "" when there is none. A previous run may have finished the robot's upload
/// (then been killed while sending it, or while waiting for its peers).
std::string previousUpload(net::GrpcTransport& transport, bool live) {
  // Live: the log streams while the robot runs. A server that holds this robot's whole log (a
  // previous run of this agent finished it) is handled like a complete upload.
  const bool log_complete = live && transport.startLive();
  return log_complete            ? std::string("live log")
         : transport.streaming() ? std::string()
                                 : transport.resumePreviousUpload();
}

/// Runs the robot; with `watch` (running only to answer its peers) it stops as soon as they are
/// done, instead of at the end of a run nobody needs any more (issue 22: leave within seconds
/// of the final fusion). Returns false when it left early, without an upload.
bool runRobot(RobotRunner& runner, const PeersDoneWatch* watch, const AgentArgs& a) {
  if (!watch) {
    runner.run(a.progress);  // ends with the upload (finish())
    return true;
  }
  while (!watch->done() && runner.step()) {
  }
  if (watch->done()) {
    logger().info("robot {}: its peers finished during this run; leaving", a.robot);
    return false;
  }
  runner.finish();
  return true;
}

/// agent_report.json: the runner's report with what this robot sent.
nlohmann::json agentReport(const RobotRunner& runner, net::GrpcTransport& transport, int robot) {
  const auto& up = transport.lastUpload();
  nlohmann::json report = runner.report();
  nlohmann::json bytes = nlohmann::json::object();
  const auto traffic = transport.traffic();
  if (auto it = traffic.by_robot.find(robot); it != traffic.by_robot.end())
    for (const auto& [kind, c] : it->second)
      bytes[kind] = {{"messages", c.messages}, {"bytes", c.bytes}};
  report["bytes_sent"] = bytes;
  if (const auto live = transport.liveReport()) {
    report["live_upload"] = liveUploadJson(*live);
    if (live->frame)
      std::cout << "robot " << robot << ": shared frame: group of robot "
                << live->frame->reference_robot << " (" << live->frame->members.size() << " robots)"
                << std::endl;
  }
  report["upload"] = {{"upload_id", up.upload_id},
                      {"chunks", up.chunks},
                      {"chunks_sent", up.chunks_sent},
                      {"streams", up.attempts}};
  std::vector<double> lat = up.ack_latency_ms;
  std::sort(lat.begin(), lat.end());
  if (!lat.empty())
    report["upload"]["ack_latency_ms"] = {
        {"median", lat[lat.size() / 2]}, {"p95", lat[static_cast<std::size_t>(0.95 * lat.size())]}};
  return report;
}

void runAgent(const AgentArgs& a, Context& ctx) {
  checkTls(a.tls);
  const Config cfg = Config::load(a.pipeline, a.overrides);
  PipelineSpec spec = parsePipeline(cfg, ctx.registry);
  if (!spec.fusion.enabled())
    throw ConfigError(a.pipeline + ": not a multi-robot pipeline (no fusion:)");
  if (spec.simulate.enabled()) useSimulation(cfg, spec, a.sim_dir);

  const net::GrpcTransportOptions o = transportOptions(a, spec);
  net::GrpcTransport transport(o);
  transport.checkServerTls();  // a refused certificate is reported now, not after the run
  // Peers reach this robot from now on (their calls wait for the robot), also while the server
  // is asked what it holds, which waits for a server that is down.
  transport.startPeerService();
  // After a complete upload of a previous run: finish the upload, and run the robot again only
  // when a peer may still ask it for keyframes. That run answers from its own frames, asks its
  // peers nothing, and its upload does not replace the one the server holds.
  std::unique_ptr<PeersDoneWatch> watch;
  const std::string done = previousUpload(transport, o.live);
  if (!done.empty()) {
    if (peersDone(transport, o.peers)) {
      logger().info(
          "robot {}: upload {} is complete on the server and so are its peers'; "
          "nothing left to do",
          a.robot, done);
      std::cout << "robot " << a.robot << ": upload " << done
                << " already complete on the server (previous run); not running again" << std::endl;
      return;
    }
    logger().info(
        "robot {}: upload {} is complete on the server; running again only to answer "
        "peers that have not finished",
        a.robot, done);
    transport.keepUpload(done);
    watch = std::make_unique<PeersDoneWatch>(transport, o.peers);
  }

  RobotRunner runner(cfg, ctx.registry, spec, a.robot, transport);
  logger().info("robot {}: running (peers on {})", a.robot, transport.peerPort());
  if (!runRobot(runner, watch.get(), a)) return;
  const auto& up = transport.lastUpload();
  const nlohmann::json report = agentReport(runner, transport, a.robot);
  if (!a.state.empty())
    eval::writeJsonAtomically((std::filesystem::path(a.state) / "agent_report.json").string(),
                              report);
  std::cout << "robot " << a.robot << ": uploaded " << up.upload_id << " (" << up.chunks
            << " chunks, " << up.chunks_sent << " sent now)" << std::endl;
  if (watch && watch->done()) {
    logger().info("robot {}: its peers finished during this run; leaving", a.robot);
    return;
  }
  std::vector<int> peer_ids;
  for (const auto& p : o.peers) peer_ids.push_back(p.first);
  transport.waitForPeers(peer_ids, a.linger_s);
}

}  // namespace

void add_agent_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<AgentArgs>();
  auto* cmd = app.add_subcommand("agent", "One robot of a pipeline as its own process (gRPC)");
  cmd->add_option("pipeline", a->pipeline, "Pipeline YAML file")->required();
  cmd->add_option("--set", a->overrides, "Override a value: key.path=value (repeatable)");
  cmd->add_option("--robot", a->robot, "This robot's id")->required();
  cmd->add_option("--server", a->server, "Server address HOST:PORT")->required();
  cmd->add_option("--listen", a->listen, "Address of this robot's peer service")
      ->capture_default_str();
  cmd->add_option("--peers", a->peers, "Other robots: ID=HOST:PORT,...")->delimiter(',');
  cmd->add_option("--state", a->state, "Folder for unsent data (resume after a restart)");
  cmd->add_option("--sim-dir", a->sim_dir, "Rendering of the pipeline's simulate: scene");
  addTlsOptions(cmd, a->tls);
  cmd->add_option("--linger", a->linger_s, "After the upload, answer peers at most this long (s)")
      ->capture_default_str();
  cmd->add_option("--server-wait-s", a->server_wait_s,
                  "Keep retrying an unreachable server this long before giving up (s)")
      ->capture_default_str();
  cmd->add_option("--peer-wait-s", a->peer_wait_s,
                  "Keep retrying an unreachable peer this long, then take it as gone (s)")
      ->capture_default_str();
  cmd->add_flag("--progress", a->progress, "Progress bar");
  cmd->add_option("--max-upload-kbps", a->live.max_upload_kbps,
                  "Live: bandwidth budget of the upload (kbit/s; 0: none). Graph changes always "
                  "go; keyframes wait, and go at a lower colour quality when they would wait long")
      ->capture_default_str();
  cmd->add_option("--max-outbox-mb", a->live.max_outbox_mb,
                  "Live: bound of the on-disk outbox (MB; 0: none). Beyond it keyframes are kept "
                  "in memory only until sent")
      ->capture_default_str();
  cmd->add_option("--shared-pose", a->shared_pose,
                  "Live: TUM file of this robot's pose in the shared frame, growing as it runs "
                  "(default: STATE/shared_pose.tum)");
  cmd->callback([a, &ctx] { runAgent(*a, ctx); });
}

}  // namespace mapfuse::cli
