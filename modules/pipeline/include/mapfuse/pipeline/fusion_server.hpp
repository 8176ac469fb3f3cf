#pragma once
// The fusion of `mapfuse serve` (docs/distributed.md): what the net module's MapServer calls when
// robots have uploaded (batch) or while they stream (live). It writes the same outputs as
// `mapfuse run`, with report.json's `network` section from the server's store.
#include <memory>
#include <mutex>
#include <string>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/pipeline/live_fusion.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

namespace mapfuse {

/// What the pipeline's outputs need, checked at start-up instead of after the uploads (issue
/// 27): a writable output folder (else nothing could be written: refused), and a display for
/// snapshots (else they fail when the fusion writes them: said now).
void checkOutputsCanBeWritten(const PipelineSpec& spec, const std::string& out);

/// The batch fusion of the uploads, with the same outputs as `mapfuse run` and report.json's
/// `network` section from `store` (set once the server has opened it).
net::FuseFunction batchFusion(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                              const std::string& out_dir, const net::UploadStore* const& store);

/// A live server (fusion.mode: live): one FusionSession fed by a LiveFusion from the stored
/// logs while the robots stream, <out>/live/ refreshed as in `mapfuse run`; the final fusion
/// when every robot has ended writes the same outputs as the embedded run. A robot taken as gone
/// that streams again gets a new session and live fusion (restart()), into which the server
/// replays its whole store, and another final round.
class LiveFusionServer {
 public:
  LiveFusionServer(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                   const std::string& out);
  ~LiveFusionServer();
  LiveFusionServer(const LiveFusionServer&) = delete;
  LiveFusionServer& operator=(const LiveFusionServer&) = delete;

  /// The server's calls into it (net::MapServer); they hold a pointer to this object.
  net::LiveHooks hooks();

 private:
  struct State;
  std::shared_ptr<State> state();
  void restart();
  net::FuseResult finish(const net::UploadStore& store, const net::LiveHooks::FinalRound& round);

  const Config& cfg_;
  PluginRegistry& registry_;
  const PipelineSpec& spec_;
  std::string out_;
  LiveFusionParams params_;
  std::mutex state_mutex_;
  std::shared_ptr<State> state_;
};

}  // namespace mapfuse
