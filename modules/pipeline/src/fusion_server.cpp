#include "mapfuse/pipeline/fusion_server.hpp"

#include <filesystem>
#include <fstream>
#include <map>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/params.hpp"
#include "mapfuse/pipeline/fusion_session.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse {
namespace {

/// report.json's `network` section: what each robot's upload weighed. The keyframe codec's
/// decode time on this machine is added from the fusion, which decodes them (addDecodeTimes).
nlohmann::json networkReport(const net::UploadStore& store,
                             const std::vector<fusion::RobotUpload>& uploads) {
  nlohmann::json robots = nlohmann::json::array();
  std::size_t total = 0;
  for (const auto& u : store.latestCompleteUploads()) {
    std::size_t keyframe_bytes = 0, n = 0;
    std::string depth_codec, color_codec;
    for (const auto& up : uploads) {
      if (up.map.robot_id != u.robot) continue;
      for (const auto& k : up.keyframes) {
        keyframe_bytes += k.bytes();
        depth_codec = k.depth_codec;
        color_codec = k.color_codec;
        ++n;
      }
    }
    total += u.bytes;
    robots.push_back({{"robot", u.robot},
                      {"upload_id", u.upload_id},
                      {"upload_bytes", u.bytes},
                      {"chunks", u.chunks},
                      {"keyframes", u.keyframes},
                      {"bytes_per_keyframe", n ? static_cast<double>(keyframe_bytes) / n : 0.0},
                      {"depth_codec", depth_codec},
                      {"color_codec", color_codec},
                      {"decode_cpu_ms_per_keyframe", 0.0}});
  }
  return {{"robots", robots}, {"upload_bytes_total", total}};
}

void addDecodeTimes(nlohmann::json& network, const std::map<int, double>& ms_per_keyframe) {
  for (auto& r : network["robots"]) {
    const auto it = ms_per_keyframe.find(r["robot"].get<int>());
    if (it != ms_per_keyframe.end()) r["decode_cpu_ms_per_keyframe"] = it->second;
  }
}

/// report.json's `network` section of a live run: what each robot's log weighed.
nlohmann::json liveNetworkReport(const net::UploadStore& store) {
  nlohmann::json robots = nlohmann::json::array();
  std::size_t total = 0;
  for (const auto& l : store.logs()) {
    total += l.bytes;
    robots.push_back({{"robot", l.robot},
                      {"log_entries", l.entries},
                      {"keyframes", l.keyframes},
                      {"log_bytes", l.bytes},
                      {"ended", l.ended}});
  }
  return {{"robots", robots}, {"log_bytes_total", total}};
}

/// Robot `robot`'s shared frame as of the last live publication: what an acknowledgement tells
/// a robot is what the server has published.
std::optional<net::SharedFrame> publishedFrame(const LiveFusion& live, int robot) {
  const LiveFusion::PublishedGroups published = live.groups();
  for (const fusion::RobotGroup& g : published.groups) {
    const auto T = g.T_reference_robot.find(robot);
    if (g.robots.empty() || T == g.T_reference_robot.end()) continue;
    net::SharedFrame f;
    f.reference_robot = g.robots.front();
    f.members = g.robots;
    f.T_group_robot = T->second;
    f.version = published.version;
    return f;
  }
  return std::nullopt;
}

}  // namespace

/// What the pipeline's outputs need, checked at start-up instead of after the uploads (issue
/// 27): a writable output folder (else nothing could be written: refused), and a display for
/// snapshots (else they fail when the fusion writes them: said now).
void checkOutputsCanBeWritten(const PipelineSpec& spec, const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  const auto probe = std::filesystem::path(out) / ".mapfuse-write-check";
  const bool writable = std::ofstream(probe).good();
  std::filesystem::remove(probe, ec);
  if (!writable)
    throw IoError("--out " + out + ": cannot write there; the fusion's outputs would be lost");
  if (spec.outputs.snapshots.empty()) return;
  const std::string why = render::offscreenUnavailableReason();
  if (!why.empty())
    logger().warn(
        "serve: the pipeline's snapshots cannot be rendered by this process ({}): they will "
        "fail. Run the server under `xvfb-run -a`, or skip them with --set outputs.snapshots=[]",
        why);
}

/// One final round's state: its session and the live fusion that feeds it.
struct LiveFusionServer::State {
  State(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
        const LiveFusionParams& params, const std::string& out)
      : session(cfg, registry, spec), live(session, params, out) {}
  FusionSession session;
  LiveFusion live;
  std::mutex mutex;  ///< the final fusion
  bool done = false;
  net::FuseResult result;
};

LiveFusionServer::LiveFusionServer(const Config& cfg, PluginRegistry& registry,
                                   const PipelineSpec& spec, const std::string& out)
    : cfg_(cfg),
      registry_(registry),
      spec_(spec),
      out_(out),
      params_(parseParams<LiveFusionParams>(cfg, spec.fusion.live, "fusion.live")),
      state_(std::make_shared<State>(cfg, registry, spec, params_, out)) {}

LiveFusionServer::~LiveFusionServer() = default;

net::LiveHooks LiveFusionServer::hooks() {
  net::LiveHooks h;
  h.entry = [this](fusion::StreamEntry e) { state()->live.onEntry(e); };
  h.frame = [this](int robot) { return publishedFrame(state()->live, robot); };
  h.finish = [this](const net::UploadStore& store, const net::LiveHooks::FinalRound& round) {
    return finish(store, round);
  };
  h.restart = [this] { restart(); };
  return h;
}

std::shared_ptr<LiveFusionServer::State> LiveFusionServer::state() {
  std::lock_guard<std::mutex> lock(state_mutex_);
  return state_;
}

void LiveFusionServer::restart() {
  auto fresh = std::make_shared<State>(cfg_, registry_, spec_, params_, out_);
  std::shared_ptr<State> old;
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    old = std::move(state_);
    state_ = std::move(fresh);
  }
  logger().info("serve: a new live fusion for the next final round");
}

net::FuseResult LiveFusionServer::finish(const net::UploadStore& store,
                                         const net::LiveHooks::FinalRound& round) {
  const std::shared_ptr<State> s = state();
  std::lock_guard<std::mutex> lock(s->mutex);
  if (s->done) return s->result;  // a Fuse call after the final fusion: the same result
  s->live.finish();
  OutputWriter out(out_);
  FusionOutputs f = finishFusion(s->session, out);
  s->live.publishFinal();
  nlohmann::json report = f.report;
  report["fusion"]["mode"] = "live";
  report["fusion"]["final_round"] = round.round;
  report["fusion"]["robots_gone"] = round.gone;
  report["fusion"]["robots_never_streamed"] = round.unseen_gone;
  report["live"] = s->live.report();
  report["network"] = liveNetworkReport(store);
  out.writeReport(report);
  s->result = net::FuseResult(out.files());
  for (const auto& [name, reason] : out.failures()) s->result.failed.push_back({name, reason});
  s->done = true;
  return s->result;
}

/// The batch fusion of the uploads, with the same outputs as `mapfuse run` and report.json's
/// `network` section from `store` (set once the server has opened it).
net::FuseFunction batchFusion(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                              const std::string& out_dir, const net::UploadStore* const& store) {
  return [&cfg, &registry, &spec, out_dir, &store](std::vector<fusion::RobotUpload> uploads) {
    nlohmann::json network = networkReport(*store, uploads);
    OutputWriter out(out_dir);
    FusionOutputs f = fuseAndWrite(cfg, registry, spec, std::move(uploads), out);
    addDecodeTimes(network, f.decode_cpu_ms_per_keyframe);
    nlohmann::json report = f.report;
    report["fusion"]["mode"] = "batch";
    report["network"] = network;
    out.writeReport(report);
    // The outputs that failed one at a time travel with the result (Status, download).
    net::FuseResult result(out.files());
    for (const auto& [name, reason] : out.failures()) result.failed.push_back({name, reason});
    return result;
  };
}

}  // namespace mapfuse
