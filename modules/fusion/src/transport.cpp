#include "mapfuse/fusion/transport.hpp"

#include "mapfuse/core/error.hpp"

namespace mapfuse::fusion {
namespace {

std::size_t requestBytes(const KeyframeRequest& r) {
  return 32 + 8 * r.indices.size();
}
constexpr std::size_t kSummaryRequestBytes = 32;

}  // namespace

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
  // Node: id + pose (7 doubles) + stamp; edge: two ids, pose, upper triangle of the information.
  constexpr std::size_t kNode = 12 + 8 * 8, kEdge = 24 + 7 * 8 + 21 * 8 + 1;
  constexpr std::size_t kLink = kEdge + 48, kFrame = 16 + 7 * 8 + 8 * 8;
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
      return kHeader + serializedBytes(graph);
    case Kind::kEnd:
      return kHeader;
  }
  return kHeader;
}

void InProcessTransport::registerRobot(int robot, KeyframeProvider* provider) {
  std::lock_guard<std::mutex> lock(mutex_);
  providers_[robot] = provider;
}

KeyframeProvider* InProcessTransport::provider(int robot) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = providers_.find(robot);
  if (it == providers_.end() || it->second == nullptr)
    throw UnavailableError("robot " + std::to_string(robot) + " is not reachable");
  return it->second;
}

void InProcessTransport::count(int robot, const std::string& kind, std::size_t bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& c = traffic_.by_robot[robot][kind];
  ++c.messages;
  c.bytes += bytes;
}

std::vector<codec::EncodedKeyframe> InProcessTransport::requestKeyframes(
    const KeyframeRequest& request) {
  KeyframeProvider* p = provider(request.target);
  count(request.requester, "requests", requestBytes(request));
  auto reply = p->provideKeyframes(request);
  std::size_t bytes = 0;
  for (const auto& k : reply) bytes += k.bytes();
  count(request.target, "keyframes", bytes);
  return reply;
}

std::vector<KeyframeSummary> InProcessTransport::requestSummaries(const SummaryRequest& request) {
  KeyframeProvider* p = provider(request.target);
  count(request.requester, "requests", kSummaryRequestBytes);
  auto reply = p->provideSummaries(request);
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
  uploads_.push_back(upload);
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
