#pragma once
// Transport (DESIGN §6): every robot↔robot and robot↔server message goes through this interface,
// so the robot code is the same whether robots are threads of one `mapfuse run`
// (InProcessTransport) or processes talking gRPC (net module). Implementations count the bytes they
// carry.
//
// Requests are deterministic: "B's latest keyframes at A's time t" means the keyframes B had made
// from frames with timestamp <= t. A provider that has not reached t yet must wait until it has
// (or has finished), so the answer does not depend on how fast each process runs.
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <vector>

#include "mapfuse/codec/encoded_keyframe.hpp"
#include "mapfuse/fusion/robot_map.hpp"

namespace mapfuse::fusion {

/// A compact description of one keyframe for appearance matching between robots: its strongest
/// feature descriptors (no images).
struct KeyframeSummary {
  int robot_id = 1;
  std::int64_t index = 0;
  double timestamp_s = 0.0;
  std::string extractor;     ///< keypoint registration type that made the descriptors ("orb")
  int descriptor_kind = 0;   ///< DescriptorKind as int (0 binary, 1 float32)
  int descriptor_bytes = 0;  ///< bytes per descriptor row
  std::vector<std::uint8_t> descriptors;  ///< rows of descriptor_bytes
  std::size_t bytes() const { return 48 + extractor.size() + descriptors.size(); }
};

/// "Give me your keyframes": either the latest `latest` ones made up to `up_to_time_s`, or the
/// listed `indices` (when not empty).
struct KeyframeRequest {
  int requester = 0;          ///< robot asking
  int target = 0;             ///< robot asked
  double up_to_time_s = 0.0;  ///< the requester's time
  int latest = 3;             ///< N latest keyframes (paper §III.C: "its latest keyframes")
  std::vector<std::int64_t> indices;
};

/// "Which keyframes do you have": summaries of keyframes made up to `up_to_time_s`, from index
/// `first_index` on (so a requester only fetches what it has not seen).
struct SummaryRequest {
  int requester = 0;
  int target = 0;
  double up_to_time_s = 0.0;
  std::int64_t first_index = 0;
};

/// What a robot answers to its peers (implemented by the robot runner).
class KeyframeProvider {
 public:
  virtual ~KeyframeProvider() = default;
  virtual std::vector<codec::EncodedKeyframe> provideKeyframes(const KeyframeRequest& request) = 0;
  virtual std::vector<KeyframeSummary> provideSummaries(const SummaryRequest& request) = 0;
};

/// A robot's upload to the server, keyframes encoded.
struct RobotUpload {
  RobotMap map;  ///< map.keyframes is empty; the images travel in `keyframes`
  std::vector<codec::EncodedKeyframe> keyframes;
};

/// What changed in a robot's map (its pose graph, link-nodes and frame poses; no images) since its
/// previous graph entry. Applied in log order to an empty map, a robot's deltas rebuild its map
/// exactly (applyDelta(diffMaps(a, b)) on a gives b, bit for bit), so the server's replica of a
/// robot is a function of the log prefix it holds.
///
/// Lists change by removals and appends: `removed_*` are positions in the list as it was before
/// this delta (ascending), removed first; then the new items are appended in order. A robot's
/// edges change that way (loop closures are appended, a loop closure its optimization rejects is
/// removed), its link-nodes and frames mostly by appends.
struct GraphDelta {
  std::string name;  ///< the robot's name when it changed (its first delta), else empty
  /// Nodes added, and nodes whose pose (or stamp, or fixed flag) changed: new keyframes and the
  /// poses the robot's own optimizations moved.
  std::vector<PoseNode> nodes;
  std::vector<NodeId> removed_nodes;  ///< nodes gone (before `nodes` is applied)
  std::vector<std::uint32_t> removed_edges;
  std::vector<PoseEdge> edges;  ///< edges appended (odometry, loop closures, dense edges)
  std::vector<std::uint32_t> removed_links;
  std::vector<LinkNode> links;  ///< link-nodes appended (this robot is the observer)
  std::vector<std::uint32_t> removed_frames;
  std::vector<FramePose> frames;  ///< frame poses appended (time order)
  std::int64_t frames_lost = -1;  ///< the robot's lost-frame count when it changed, else -1

  bool empty() const;
  /// Whether the link-nodes changed (the server groups robots again only then).
  bool changesLinks() const { return !links.empty() || !removed_links.empty(); }
  std::size_t bytes() const;  ///< as the wire carries it
};

/// The delta that turns `before` into `after` (same robot; keyframes are ignored).
GraphDelta diffMaps(const RobotMap& before, const RobotMap& after);
/// Applies `delta` to `map` (its graph, links and frames). Throws InputError, naming what is
/// wrong, when a removed position or node does not exist or an edge names a missing node; `map`
/// is unchanged then.
void applyDelta(RobotMap& map, const GraphDelta& delta);

/// One entry of a robot's append-only log (DESIGN §6.1): what the robot made, as it made it. The
/// server's live fusion is a function of the log prefixes it holds, so a snapshot "as of" given
/// sequence numbers is deterministic.
struct StreamEntry {
  enum class Kind {
    kKeyframe,  ///< a new keyframe (encoded images)
    kGraph,     ///< what changed in the robot's graph, link-nodes and frame poses (a delta)
    kEnd,       ///< the robot has finished: nothing follows
  };
  int robot = 0;
  std::uint64_t seq = 0;  ///< per robot, 0, 1, 2, ... in the order the robot made them
  Kind kind = Kind::kKeyframe;
  codec::EncodedKeyframe keyframe;  ///< kKeyframe
  GraphDelta delta;                 ///< kGraph: relative to the robot's previous kGraph entries
  /// Wall time the robot made it (steady clock, ns since its epoch): latency figures only.
  std::int64_t made_ns = 0;
  std::size_t bytes() const;
};

const char* toString(StreamEntry::Kind kind);

/// Receives the robots' stream entries (the server side of a live run). Called from the robots'
/// threads; implementations synchronise.
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  virtual void onEntry(const StreamEntry& entry) = 0;
};

/// Bytes carried, per robot (the sender) and message kind.
struct TrafficStats {
  struct Counter {
    std::size_t messages = 0;
    std::size_t bytes = 0;
  };
  /// robot id → kind ("keyframes", "summaries", "requests", "upload") → counter. Replies are
  /// counted against the robot that sends them.
  std::map<int, std::map<std::string, Counter>> by_robot;
  std::size_t totalBytes() const;
  std::size_t bytes(int robot) const;
};

class Transport {
 public:
  virtual ~Transport() = default;
  /// Makes `robot` reachable by its peers.
  virtual void registerRobot(int robot, KeyframeProvider* provider) = 0;
  /// Robot↔robot. Throws UnavailableError when the target cannot be reached.
  virtual std::vector<codec::EncodedKeyframe> requestKeyframes(const KeyframeRequest& request) = 0;
  virtual std::vector<KeyframeSummary> requestSummaries(const SummaryRequest& request) = 0;
  /// Robot→server: the robot's final graph, links and keyframes.
  virtual void upload(const RobotUpload& upload) = 0;
  /// Robot→server, while it runs: one entry of its log (keyframe, graph change, end). Transports
  /// without a live server ignore it (the default).
  virtual void stream(const StreamEntry& /*entry*/) {}
  virtual TrafficStats traffic() const = 0;
};

/// The embedded default: direct calls, with bytes counted as the network would carry them.
/// Uploads are kept for the server side (takeUploads()).
class InProcessTransport : public Transport {
 public:
  /// registerRobot(robot, nullptr) waits for the calls to that robot in progress; later calls
  /// throw UnavailableError, so a provider may be destroyed once it has unregistered.
  void registerRobot(int robot, KeyframeProvider* provider) override;
  std::vector<codec::EncodedKeyframe> requestKeyframes(const KeyframeRequest& request) override;
  std::vector<KeyframeSummary> requestSummaries(const SummaryRequest& request) override;
  void upload(const RobotUpload& upload) override;
  /// Handed to the sink and counted as "stream"; without a sink nothing is carried.
  void stream(const StreamEntry& entry) override;
  TrafficStats traffic() const override;
  /// Where stream entries go (null: nowhere). Set before the robots start.
  void setStreamSink(StreamSink* sink);
  /// Whether upload() keeps the uploads' keyframes for takeUploads() (the default). A live
  /// server has them from the stream already: without, an upload keeps its map only (its bytes
  /// are counted as sent all the same).
  void keepUploadedKeyframes(bool keep);
  /// The uploads received so far, in arrival order; clears them.
  std::vector<RobotUpload> takeUploads();

 private:
  /// A robot's provider and the lock its calls hold (shared) and unregistering takes (unique).
  /// Slots are never removed, so a call may hold one after mutex_ is released.
  struct Slot {
    KeyframeProvider* provider = nullptr;
    std::shared_mutex calls;
  };
  Slot& slot(int robot) const;
  /// c(provider) under the slot's shared lock; UnavailableError when nobody is registered.
  template <class Call>
  auto call(int target, Call&& c) const;
  void count(int robot, const std::string& kind, std::size_t bytes);

  mutable std::mutex mutex_;
  mutable std::map<int, std::unique_ptr<Slot>> providers_;
  std::vector<RobotUpload> uploads_;
  TrafficStats traffic_;
  StreamSink* sink_ = nullptr;
  bool keep_keyframes_ = true;
};

/// Size of a serialized robot map without images (graph, links, frame poses), as the wire carries
/// it.
std::size_t serializedBytes(const RobotMap& map);

}  // namespace mapfuse::fusion
