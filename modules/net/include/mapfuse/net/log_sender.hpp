#pragma once
// The agent's side of a live log (docs/distributed.md "Live"): every entry the robot makes is
// written to the on-disk outbox (`<state>/log/<seq>.entry`) before it is sent, sent on one
// long-lived StreamLog call by a thread of its own, and removed from the outbox when the server
// has acknowledged it (after its commit). The robot never waits for the link.
//
// Order on the wire: graph entries before keyframes whenever both wait (after an outage the
// server learns the graph first, the images follow). Under a bandwidth budget
// (max_upload_kbps) graph entries always go, keyframes wait for the budget, and keyframes that
// would wait longer than `degrade_backlog_s` are re-encoded at a lower JPEG quality first.
//
// Outbox bound (max_outbox_mb): graph entries are always written; a keyframe that would take the
// outbox past its bound is kept in memory only (still sent; lost from disk if the agent is
// killed before it is acknowledged, in which case the restarted agent, which runs its robot
// again, makes it again).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/log_entry.hpp"

namespace mapfuse::net {

struct LiveUploadOptions {
  double max_outbox_mb = 512.0;  ///< on disk (0: no bound)
  double max_upload_kbps = 0.0;  ///< bandwidth budget of the upload (0: none)
  /// Under the budget: a keyframe that would wait longer than this is re-encoded at
  /// `degraded_jpeg_quality` (its colour; depth stays lossless).
  double degrade_backlog_s = 4.0;
  int degraded_jpeg_quality = 30;
  /// A degraded keyframe is sent again at full quality once the backlog has cleared, before the
  /// log's end (the final fusion then has every keyframe at full quality).
  bool refine_degraded = true;
  std::filesystem::path shared_pose_file;  ///< live pose in the shared frame (TUM, "" = none)
  std::string validate() const;
};

/// What the live upload did (agent_report.json `live_upload`).
struct LiveUploadReport {
  std::size_t entries = 0;               ///< made by the robot
  std::size_t skipped_held = 0;          ///< the server held them already (a restarted agent)
  std::size_t sent = 0;                  ///< writes (resends included)
  std::size_t acknowledged = 0;          ///< acknowledged in this process
  std::size_t streams = 0;               ///< StreamLog calls opened
  std::size_t bytes_sent = 0;            ///< payload bytes written
  std::size_t outbox_peak_bytes = 0;     ///< largest outbox on disk
  std::size_t memory_only = 0;           ///< keyframes not written to the full outbox
  std::size_t keyframes_degraded = 0;    ///< re-encoded under the budget
  std::size_t degraded_bytes_saved = 0;  ///< by that
  /// Degraded keyframes sent again at full quality once the backlog had cleared (before the
  /// log's end), and their payload bytes.
  std::size_t keyframes_refined = 0;
  std::size_t refined_bytes = 0;
  std::vector<double> ack_latency_ms;  ///< per acknowledged entry: made → acknowledged
  /// Per reconnection after a failed stream: seconds from the reconnection to an empty backlog.
  std::vector<double> catch_up_s;
  std::size_t frame_changes = 0;  ///< times the shared frame changed
  std::optional<SharedFrame> frame;
};

namespace detail {
struct LogSenderLink;  ///< the gRPC side (grpc_transport.cpp)
}

class LogSender {
 public:
  LogSender(int robot, const std::filesystem::path& state_dir, LiveUploadOptions options,
            std::unique_ptr<detail::LogSenderLink> link);
  ~LogSender();  ///< stops the thread (unsent entries stay in the outbox)
  LogSender(const LogSender&) = delete;
  LogSender& operator=(const LogSender&) = delete;

  /// Asks the server what it holds (entries a restarted agent makes again are not sent twice),
  /// queues what a previous process left in the outbox and starts the sending thread. Returns
  /// whether the server holds this robot's whole log (then the robot has nothing to send).
  /// Throws ConfigError when the server refuses us, UnavailableError when it stays unreachable.
  bool start();
  /// Queues one entry (robot thread; never waits for the link).
  void add(const fusion::StreamEntry& entry);
  /// Waits until every entry is acknowledged. Throws UnavailableError when the server stays
  /// unreachable for `unreachable_wait_s` without progress, InputError when it refused an entry.
  void drain(double unreachable_wait_s);
  /// False when the server does not fuse live (then the robot uploads at the end).
  bool serverIsLive() const;
  LiveUploadReport report() const;
  std::optional<SharedFrame> frame() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::net
