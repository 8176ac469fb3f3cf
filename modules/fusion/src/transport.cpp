#include "mapfuse/fusion/transport.hpp"

#include <algorithm>
#include <set>

#include "mapfuse/core/error.hpp"

namespace mapfuse::fusion {
namespace {

std::size_t requestBytes(const KeyframeRequest& r) {
  return 32 + 8 * r.indices.size();
}
constexpr std::size_t kSummaryRequestBytes = 32;

// Wire sizes: node id + pose (7 doubles) + stamp; edge: two ids, pose, upper triangle of the
// information; a frame: stamp, keyframe, pose, ground truth.
constexpr std::size_t kNode = 12 + 8 * 8, kEdge = 24 + 7 * 8 + 21 * 8 + 1;
constexpr std::size_t kLink = kEdge + 48, kFrame = 16 + 7 * 8 + 8 * 8, kNodeId = 12;

bool same(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return a.matrix() == b.matrix();
}
bool same(const PoseNode& a, const PoseNode& b) {
  return a.id == b.id && same(a.T_world_node, b.T_world_node) && a.timestamp_s == b.timestamp_s &&
         a.fixed == b.fixed;
}
bool same(const PoseEdge& a, const PoseEdge& b) {
  return a.from == b.from && a.to == b.to && a.kind == b.kind && same(a.T_from_to, b.T_from_to) &&
         a.information == b.information;
}
bool same(const LinkNode& a, const LinkNode& b) {
  return a.observer == b.observer && a.observed == b.observed &&
         same(a.T_observer_observed, b.T_observer_observed) && a.information == b.information &&
         a.cue == b.cue && a.timestamp_s == b.timestamp_s && a.inliers == b.inliers &&
         a.rmse_m == b.rmse_m;
}
bool same(const FramePose& a, const FramePose& b) {
  return a.timestamp_s == b.timestamp_s && a.keyframe == b.keyframe &&
         same(a.T_keyframe_camera, b.T_keyframe_camera) &&
         a.has_ground_truth == b.has_ground_truth &&
         (!a.has_ground_truth || same(a.T_world_camera_gt, b.T_world_camera_gt));
}

/// Removals then appends that turn `before` into `after`: walking both lists, an item of
/// `before` equal to the next of `after` is kept, any other is removed; what is left of `after`
/// is appended. Exact for any two lists, minimal when `after` is `before` with items removed
/// and appended (how a robot's lists change).
template <class T>
void diffList(const std::vector<T>& before, const std::vector<T>& after,
              std::vector<std::uint32_t>& removed, std::vector<T>& appended) {
  std::size_t j = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (j < after.size() && same(before[i], after[j]))
      ++j;
    else
      removed.push_back(static_cast<std::uint32_t>(i));
  }
  appended.assign(after.begin() + static_cast<std::ptrdiff_t>(j), after.end());
}

template <class T>
std::vector<T> applyList(const std::vector<T>& list, const std::vector<std::uint32_t>& removed,
                         const std::vector<T>& appended, const char* what) {
  std::vector<T> out;
  out.reserve(list.size() + appended.size());
  std::size_t r = 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (r < removed.size() && removed[r] == i) {
      ++r;
      continue;
    }
    out.push_back(list[i]);
  }
  if (r != removed.size())
    throw InputError(std::string("graph delta: removes ") + what + " " +
                     std::to_string(removed[r]) + " of " + std::to_string(list.size()) +
                     " (positions must exist and ascend)");
  out.insert(out.end(), appended.begin(), appended.end());
  return out;
}

}  // namespace

bool GraphDelta::empty() const {
  return name.empty() && nodes.empty() && removed_nodes.empty() && removed_edges.empty() &&
         edges.empty() && removed_links.empty() && links.empty() && removed_frames.empty() &&
         frames.empty() && frames_lost < 0;
}

std::size_t GraphDelta::bytes() const {
  return 16 + name.size() + nodes.size() * kNode + removed_nodes.size() * kNodeId +
         edges.size() * kEdge + links.size() * kLink + frames.size() * kFrame +
         4 * (removed_edges.size() + removed_links.size() + removed_frames.size());
}

GraphDelta diffMaps(const RobotMap& before, const RobotMap& after) {
  GraphDelta d;
  if (after.name != before.name) d.name = after.name;
  for (const auto& [id, node] : before.graph.nodes())
    if (!after.graph.hasNode(id)) d.removed_nodes.push_back(id);
  for (const auto& [id, node] : after.graph.nodes())
    if (!before.graph.hasNode(id) || !same(before.graph.node(id), node)) d.nodes.push_back(node);
  diffList(before.graph.edges(), after.graph.edges(), d.removed_edges, d.edges);
  diffList(before.links, after.links, d.removed_links, d.links);
  diffList(before.frames, after.frames, d.removed_frames, d.frames);
  if (after.frames_lost != before.frames_lost) d.frames_lost = after.frames_lost;
  return d;
}

void applyDelta(RobotMap& map, const GraphDelta& d) {
  const auto holds = [&](const NodeId& id) {
    return map.graph.hasNode(id) || std::any_of(d.nodes.begin(), d.nodes.end(),
                                                [&](const PoseNode& n) { return n.id == id; });
  };
  if (d.removed_nodes.empty() && d.removed_edges.empty()) {
    // Appends only (most deltas): checked first, then applied in place.
    for (const PoseEdge& e : d.edges)
      if (!holds(e.from) || !holds(e.to))
        throw InputError("graph delta: edge " + e.from.str() + " -> " + e.to.str() +
                         " names a node the graph does not hold");
    std::vector<LinkNode> links = applyList(map.links, d.removed_links, d.links, "link-node");
    std::vector<FramePose> frames = applyList(map.frames, d.removed_frames, d.frames, "frame");
    PoseGraph g = map.graph;  // addNode/addEdge validate poses: a bad one leaves `map` as it was
    for (const PoseNode& n : d.nodes) g.addNode(n);
    for (const PoseEdge& e : d.edges) g.addEdge(e);
    map.graph = std::move(g);
    map.links = std::move(links);
    map.frames = std::move(frames);
    if (!d.name.empty()) map.name = d.name;
    if (d.frames_lost >= 0) map.frames_lost = d.frames_lost;
    return;
  }
  // Built aside and swapped in: a bad delta leaves the map as it was.
  const std::vector<PoseEdge> edges =
      applyList(map.graph.edges(), d.removed_edges, d.edges, "edge");
  std::vector<LinkNode> links = applyList(map.links, d.removed_links, d.links, "link-node");
  std::vector<FramePose> frames = applyList(map.frames, d.removed_frames, d.frames, "frame");
  std::set<NodeId> gone;
  for (const NodeId& id : d.removed_nodes) {
    if (!map.graph.hasNode(id))
      throw InputError("graph delta: removes node " + id.str() + ", which the graph does not hold");
    gone.insert(id);
  }
  PoseGraph g;
  for (const auto& [id, node] : map.graph.nodes())
    if (!gone.count(id)) g.addNode(node);
  for (const PoseNode& n : d.nodes) g.addNode(n);
  for (const PoseEdge& e : edges) {
    if (!g.hasNode(e.from) || !g.hasNode(e.to))
      throw InputError("graph delta: edge " + e.from.str() + " -> " + e.to.str() +
                       " names a node the graph does not hold");
    g.addEdge(e);
  }
  map.graph = std::move(g);
  map.links = std::move(links);
  map.frames = std::move(frames);
  if (!d.name.empty()) map.name = d.name;
  if (d.frames_lost >= 0) map.frames_lost = d.frames_lost;
}

std::size_t TrafficStats::totalBytes() const {
  std::size_t total = 0;
  for (const auto& [robot, kinds] : by_robot)
    for (const auto& [kind, c] : kinds) total += c.bytes;
  return total;
}

std::size_t TrafficStats::bytes(int robot) const {
  std::size_t total = 0;
  if (auto it = by_robot.find(robot); it != by_robot.end())
    for (const auto& [kind, c] : it->second) total += c.bytes;
  return total;
}

std::size_t serializedBytes(const RobotMap& map) {
  return 64 + map.name.size() + map.graph.nodeCount() * kNode + map.graph.edgeCount() * kEdge +
         map.links.size() * kLink + map.frames.size() * kFrame;
}

const char* toString(StreamEntry::Kind kind) {
  switch (kind) {
    case StreamEntry::Kind::kKeyframe:
      return "keyframe";
    case StreamEntry::Kind::kGraph:
      return "graph";
    case StreamEntry::Kind::kEnd:
      return "end";
  }
  return "?";
}

std::size_t StreamEntry::bytes() const {
  constexpr std::size_t kHeader = 24;  // robot, seq, kind, time
  switch (kind) {
    case Kind::kKeyframe:
      return kHeader + keyframe.bytes();
    case Kind::kGraph:
      return kHeader + delta.bytes();
    case Kind::kEnd:
      return kHeader;
  }
  return kHeader;
}

void InProcessTransport::registerRobot(int robot, KeyframeProvider* provider) {
  Slot& s = slot(robot);
  const std::unique_lock<std::shared_mutex> wait_for_calls(s.calls);
  s.provider = provider;
}

InProcessTransport::Slot& InProcessTransport::slot(int robot) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& s = providers_[robot];
  if (!s) s = std::make_unique<Slot>();
  return *s;
}

template <class Call>
auto InProcessTransport::call(int target, Call&& c) const {
  Slot& s = slot(target);
  const std::shared_lock<std::shared_mutex> lock(s.calls);
  if (s.provider == nullptr)
    throw UnavailableError("robot " + std::to_string(target) + " is not reachable");
  return c(*s.provider);
}

void InProcessTransport::count(int robot, const std::string& kind, std::size_t bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& c = traffic_.by_robot[robot][kind];
  ++c.messages;
  c.bytes += bytes;
}

std::vector<codec::EncodedKeyframe> InProcessTransport::requestKeyframes(
    const KeyframeRequest& request) {
  auto reply = call(request.target, [&](KeyframeProvider& p) {
    count(request.requester, "requests", requestBytes(request));
    return p.provideKeyframes(request);
  });
  std::size_t bytes = 0;
  for (const auto& k : reply) bytes += k.bytes();
  count(request.target, "keyframes", bytes);
  return reply;
}

std::vector<KeyframeSummary> InProcessTransport::requestSummaries(const SummaryRequest& request) {
  auto reply = call(request.target, [&](KeyframeProvider& p) {
    count(request.requester, "requests", kSummaryRequestBytes);
    return p.provideSummaries(request);
  });
  std::size_t bytes = 0;
  for (const auto& s : reply) bytes += s.bytes();
  count(request.target, "summaries", bytes);
  return reply;
}

void InProcessTransport::upload(const RobotUpload& upload) {
  std::size_t bytes = serializedBytes(upload.map);
  for (const auto& k : upload.keyframes) bytes += k.bytes();
  count(upload.map.robot_id, "upload", bytes);
  std::lock_guard<std::mutex> lock(mutex_);
  if (keep_keyframes_) {
    uploads_.push_back(upload);
  } else {
    RobotUpload map_only;
    map_only.map = upload.map;
    uploads_.push_back(std::move(map_only));
  }
}

void InProcessTransport::keepUploadedKeyframes(bool keep) {
  std::lock_guard<std::mutex> lock(mutex_);
  keep_keyframes_ = keep;
}

void InProcessTransport::stream(const StreamEntry& entry) {
  StreamSink* sink = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sink = sink_;
  }
  if (!sink) return;  // nobody listens: nothing is carried
  count(entry.robot, "stream", entry.bytes());
  sink->onEntry(entry);
}

void InProcessTransport::setStreamSink(StreamSink* sink) {
  std::lock_guard<std::mutex> lock(mutex_);
  sink_ = sink;
}

TrafficStats InProcessTransport::traffic() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return traffic_;
}

std::vector<RobotUpload> InProcessTransport::takeUploads() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<RobotUpload> out;
  out.swap(uploads_);
  return out;
}

}  // namespace mapfuse::fusion
