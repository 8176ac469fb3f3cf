#pragma once
// A robot's live log on the wire (docs/distributed.md "Live"): each fusion::StreamEntry becomes a
// WireEntry (robot, seq, lane, lane_seq, serialized payload). Two lanes: graph entries (graph
// changes, then the end) and keyframe entries. The agent may send the lanes interleaved in any
// way (graph first after an outage); the server's LogSequencer hands each lane to the fusion in
// lane order, and the end only once both lanes are complete, so the fused state is a function of
// the entries held, not of the order they came in.
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/fusion/transport.hpp"

namespace mapfuse::net {

enum class EntryKind { kKeyframe = 0, kGraph = 1, kEnd = 2 };

struct WireEntry {
  int robot = 0;
  std::uint64_t seq = 0;
  EntryKind kind = EntryKind::kKeyframe;
  std::uint64_t lane_seq = 0;  ///< index within its lane (keyframe lane; graph lane with the end)
  std::string payload;         ///< serialized pb::EncodedKeyframe / pb::RobotMap / pb::LogEnd
  std::int64_t made_ns = 0;    ///< robot's steady clock when made
  /// Not stored: the robot's wall clock when made, and how many entries it had made when it sent
  /// this one (for Status: the server's lag behind the robot).
  std::int64_t made_unix_ns = 0;
  std::uint64_t made_total = 0;
  bool isGraphLane() const { return kind != EntryKind::kKeyframe; }
};

/// A robot's group in the server's last live fusion (paper eq. 5): the group's frame is its
/// reference robot's, and T_group_robot maps the robot's own frame into it.
struct SharedFrame {
  int reference_robot = 0;
  std::vector<int> members;  ///< reference first
  Eigen::Isometry3d T_group_robot = Eigen::Isometry3d::Identity();
  std::uint64_t version = 0;  ///< live publication it comes from
};

/// Numbers the robot's entries per lane as it makes them (agent side).
class LaneCounter {
 public:
  /// The wire form of `entry` (its seq and robot as given). Throws InputError when it cannot be
  /// serialized or its payload exceeds kMaxChunkBytes.
  WireEntry encode(const fusion::StreamEntry& entry);
  std::uint64_t keyframes() const { return keyframes_; }
  std::uint64_t graphEntries() const { return graph_; }

 private:
  std::uint64_t keyframes_ = 0, graph_ = 0;
};

/// Parses an entry's payload. Throws InputError naming what is wrong (bad payload, another
/// robot's keyframe or graph).
fusion::StreamEntry decodeEntry(const WireEntry& entry);
/// "" when the entry parses and belongs to its robot, else what is wrong (the server checks this
/// before storing).
std::string checkEntry(const WireEntry& entry);

/// Server side: puts each robot's entries into lane order. add() takes entries in any order (each
/// seq once; resent ones are ignored) and calls `deliver` with every entry that has become next in
/// its lane, renumbered 0, 1, 2, ... per robot in delivery order; the end is delivered after the
/// last keyframe and graph entry it counts.
class LogSequencer {
 public:
  using Deliver = std::function<void(fusion::StreamEntry)>;
  explicit LogSequencer(Deliver deliver) : deliver_(std::move(deliver)) {}
  /// Returns how many entries it delivered. Throws InputError for an entry that does not parse
  /// (nothing is delivered from it).
  std::size_t add(const WireEntry& entry);

  struct RobotState {
    std::uint64_t delivered = 0;        ///< entries handed on
    std::uint64_t keyframes = 0;        ///< keyframe lane delivered
    std::uint64_t graph_entries = 0;    ///< graph lane delivered (the end excluded)
    std::uint64_t waiting = 0;          ///< held, waiting for an earlier entry of their lane
    bool ended = false;                 ///< the end was delivered
    std::size_t frames = 0, links = 0;  ///< of the latest graph delivered
  };
  /// Per robot (robot ascending).
  std::map<int, RobotState> state() const;

 private:
  struct Robot {
    RobotState s;
    std::map<std::uint64_t, WireEntry> keyframes, graph;  ///< waiting, by lane_seq
    std::set<std::uint64_t> seen;                         ///< seqs taken
    bool have_end = false;
    std::uint64_t end_keyframes = 0, end_graph = 0;
  };
  std::size_t drain(Robot& r);
  void hand(Robot& r, const WireEntry& w);

  Deliver deliver_;
  std::map<int, Robot> robots_;
};

}  // namespace mapfuse::net
