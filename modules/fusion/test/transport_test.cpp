#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/fusion/transport.hpp"

namespace mapfuse::fusion {
namespace {

Keyframe syntheticKeyframe(int robot, std::int64_t index) {
  Keyframe kf;
  kf.robot_id = robot;
  kf.index = index;
  kf.frame.intrinsics = Intrinsics::kinectV1();
  kf.frame.timestamp_s = static_cast<double>(index);
  kf.frame.depth = DepthImage(640, 480);
  kf.frame.color = ColorImage(640, 480);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      kf.frame.depth.at(u, v) = (u % 7 == 0) ? 0.0f : 1.0f + 0.0002f * static_cast<float>(u + v);
      for (int c = 0; c < 3; ++c) kf.frame.color.at(u, v, c) = static_cast<std::uint8_t>(u + v * c);
    }
  return kf;
}

class FakeProvider : public KeyframeProvider {
 public:
  explicit FakeProvider(int robot) : robot_(robot) {}
  std::vector<codec::EncodedKeyframe> provideKeyframes(const KeyframeRequest& r) override {
    last_ = r;
    std::vector<codec::EncodedKeyframe> out;
    for (int i = 0; i < r.latest; ++i)
      out.push_back(codec::encodeKeyframe(syntheticKeyframe(robot_, i)));
    return out;
  }
  std::vector<KeyframeSummary> provideSummaries(const SummaryRequest&) override {
    KeyframeSummary s;
    s.robot_id = robot_;
    s.descriptor_bytes = 32;
    s.descriptors.assign(32 * 10, 7);
    return {s};
  }
  KeyframeRequest last_;

 private:
  int robot_;
};

/// A robot's map of `n` keyframes on a line, odometry edges, one frame per keyframe.
RobotMap lineMap(int n) {
  RobotMap m;
  m.robot_id = 3;
  m.name = "robot3";
  for (int i = 0; i < n; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.1 * i, 0.0, 0.0);
    m.graph.addNode({{3, i}, T, static_cast<double>(i), i == 0});
    if (i > 0) {
      PoseEdge e;
      e.from = {3, i - 1};
      e.to = {3, i};
      e.T_from_to.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
      m.graph.addEdge(e);
    }
    FramePose f;
    f.timestamp_s = static_cast<double>(i);
    f.keyframe = i;
    m.frames.push_back(f);
  }
  return m;
}

bool sameMap(const RobotMap& a, const RobotMap& b) {
  return diffMaps(a, b).empty() && a.graph.nodeCount() == b.graph.nodeCount();
}

TEST(GraphDelta, CarriesOnlyWhatChangedAndRebuildsTheMapBitForBit) {
  const RobotMap before = lineMap(6);
  RobotMap after = before;
  // The robot's optimization moved node 4, a loop closure 1 -> 4 came and went, two keyframes
  // and a link-node were added, the last frame was re-referenced.
  after.graph.node({3, 4}).T_world_node.translation().y() = 0.02;
  for (int i = 6; i < 8; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.1 * i, 0.0, 0.0);
    after.graph.addNode({{3, i}, T, static_cast<double>(i), false});
    PoseEdge e;
    e.from = {3, i - 1};
    e.to = {3, i};
    after.graph.addEdge(e);
  }
  std::vector<PoseEdge>& edges = after.graph.mutableEdges();
  edges.erase(edges.begin() + 2);  // edge 2 -> 3 gone
  LinkNode l;
  l.observer = {3, 7};
  l.observed = {1, 0};
  after.links.push_back(l);
  after.frames.back().keyframe = 4;
  FramePose f;
  f.timestamp_s = 9.0;
  f.keyframe = 7;
  after.frames.push_back(f);

  const GraphDelta d = diffMaps(before, after);
  EXPECT_TRUE(d.name.empty()) << "the name did not change";
  ASSERT_EQ(d.nodes.size(), 3u) << "node 4 moved, nodes 6 and 7 are new";
  EXPECT_EQ(d.nodes[0].id, (NodeId{3, 4}));
  EXPECT_EQ(d.removed_edges, std::vector<std::uint32_t>{2});
  EXPECT_EQ(d.edges.size(), 2u);
  EXPECT_EQ(d.links.size(), 1u);
  EXPECT_TRUE(d.changesLinks());
  EXPECT_EQ(d.removed_frames, std::vector<std::uint32_t>{5});
  EXPECT_EQ(d.frames.size(), 2u);
  EXPECT_LT(d.bytes(), serializedBytes(after) / 2) << "a delta is smaller than the whole map";

  RobotMap replica = before;
  applyDelta(replica, d);
  EXPECT_TRUE(sameMap(replica, after));
  EXPECT_TRUE(diffMaps(after, after).empty());

  // From nothing: the first delta holds the whole map and the name.
  RobotMap fresh;
  fresh.robot_id = 3;
  const GraphDelta first = diffMaps(RobotMap{}, after);
  EXPECT_EQ(first.name, "robot3");
  applyDelta(fresh, first);
  EXPECT_TRUE(sameMap(fresh, after));
  EXPECT_EQ(fresh.name, "robot3");
}

TEST(GraphDelta, CarriesTheLostFrameCountWhenItChanged) {
  // Frames lost while tracking is lost add no pose: the count alone is a change to send.
  RobotMap before = lineMap(4), after = before;
  EXPECT_EQ(before.frames_lost, -1);  // not told
  after.frames_lost = 3;
  const GraphDelta d = diffMaps(before, after);
  EXPECT_FALSE(d.empty());
  EXPECT_EQ(d.frames_lost, 3);
  RobotMap replica = before;
  applyDelta(replica, d);
  EXPECT_EQ(replica.frames_lost, 3);
  EXPECT_TRUE(diffMaps(after, after).empty());
  EXPECT_EQ(diffMaps(after, after).frames_lost, -1);
  // A delta that does not tell leaves the count as it was.
  applyDelta(replica, diffMaps(before, before));
  EXPECT_EQ(replica.frames_lost, 3);
}

TEST(GraphDelta, ADeltaThatDoesNotFitTheMapIsRefusedAndLeavesItAsItWas) {
  const RobotMap before = lineMap(3);
  GraphDelta d;
  d.removed_edges = {5};
  RobotMap m = before;
  EXPECT_THROW(applyDelta(m, d), InputError);
  EXPECT_TRUE(sameMap(m, before));
  d = GraphDelta{};
  PoseEdge e;
  e.from = {3, 0};
  e.to = {3, 9};
  d.edges.push_back(e);
  try {
    applyDelta(m, d);
    FAIL() << "an edge to a node the map does not hold";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("r3:9"), std::string::npos) << err.what();
  }
  EXPECT_TRUE(sameMap(m, before));
  d = GraphDelta{};
  d.removed_nodes = {{3, 7}};
  EXPECT_THROW(applyDelta(m, d), InputError);
  d.removed_nodes = {{3, 2}};
  d.removed_edges = {1};  // 1 -> 2 goes with its node
  applyDelta(m, d);
  EXPECT_EQ(m.graph.nodeCount(), 2u);
  EXPECT_EQ(m.graph.edgeCount(), 1u);
}

TEST(InProcessTransport, CountsBytesOfRequestsRepliesAndUploads) {
  InProcessTransport t;
  FakeProvider b(2);
  t.registerRobot(2, &b);
  KeyframeRequest r;
  r.requester = 1;
  r.target = 2;
  r.up_to_time_s = 4.5;
  r.latest = 2;
  const auto reply = t.requestKeyframes(r);
  ASSERT_EQ(reply.size(), 2u);
  EXPECT_DOUBLE_EQ(b.last_.up_to_time_s, 4.5);
  const auto stats = t.traffic();
  EXPECT_EQ(stats.by_robot.at(1).at("requests").messages, 1u);
  EXPECT_EQ(stats.by_robot.at(2).at("keyframes").bytes, reply[0].bytes() + reply[1].bytes());
  EXPECT_GT(reply[0].bytes(), 1000u);

  RobotUpload up;
  up.map.robot_id = 1;
  up.keyframes = reply;
  t.upload(up);
  EXPECT_EQ(t.traffic().bytes(1),
            stats.bytes(1) + serializedBytes(up.map) + reply[0].bytes() + reply[1].bytes());
  EXPECT_EQ(t.takeUploads().size(), 1u);
  EXPECT_TRUE(t.takeUploads().empty());
}

TEST(InProcessTransport, WithoutKeepingUploadedKeyframesAnUploadKeepsItsMapAndCountsTheSameBytes) {
  // A live server has every keyframe from the stream: the transport need not hold a copy.
  FakeProvider b(2);
  KeyframeRequest r;
  r.requester = 1;
  r.target = 2;
  r.up_to_time_s = 4.5;
  r.latest = 2;
  RobotUpload up;
  up.map.robot_id = 1;
  up.map.name = "robot1";
  up.keyframes = b.provideKeyframes(r);
  ASSERT_EQ(up.keyframes.size(), 2u);
  std::vector<std::size_t> bytes;
  for (bool keep : {true, false}) {
    InProcessTransport t;
    t.keepUploadedKeyframes(keep);
    t.upload(up);
    bytes.push_back(t.traffic().bytes(1));
    const std::vector<RobotUpload> got = t.takeUploads();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].map.name, "robot1");
    EXPECT_EQ(got[0].keyframes.size(), keep ? 2u : 0u);
  }
  EXPECT_EQ(bytes[0], bytes[1]);
}

/// A provider whose calls block until released, to hold a call in progress.
class BlockingProvider : public FakeProvider {
 public:
  BlockingProvider() : FakeProvider(2) {}
  std::vector<codec::EncodedKeyframe> provideKeyframes(const KeyframeRequest& r) override {
    std::unique_lock<std::mutex> lock(m_);
    entered_ = true;
    cv_.notify_all();
    cv_.wait(lock, [&] { return released_; });
    return FakeProvider::provideKeyframes(r);
  }
  void awaitCall() {
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, [&] { return entered_; });
  }
  void release() {
    std::lock_guard<std::mutex> lock(m_);
    released_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  bool entered_ = false, released_ = false;
};

TEST(InProcessTransport, UnregisteringWaitsForCallsInProgressAndLaterCallsAreRefused) {
  // A robot that ends unregisters and is destroyed: a peer's call still running in it must
  // finish first (it used a pointer taken before the unregistering), and later calls are refused.
  InProcessTransport t;
  auto provider = std::make_unique<BlockingProvider>();
  t.registerRobot(2, provider.get());
  KeyframeRequest r;
  r.requester = 1;
  r.target = 2;
  r.latest = 1;
  std::size_t replied = 0;
  std::thread peer([&] { replied = t.requestKeyframes(r).size(); });
  provider->awaitCall();
  std::atomic<bool> unregistered{false};
  std::thread owner([&] {
    t.registerRobot(2, nullptr);
    unregistered = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_FALSE(unregistered) << "unregistered while a call was still running in the provider";
  provider->release();
  peer.join();
  owner.join();
  EXPECT_TRUE(unregistered);
  EXPECT_EQ(replied, 1u);
  provider.reset();
  EXPECT_THROW(t.requestKeyframes(r), UnavailableError);
  EXPECT_EQ(t.traffic().by_robot.at(1).at("requests").messages, 1u);
}

TEST(InProcessTransport, UnknownRobotIsUnavailable) {
  InProcessTransport t;
  KeyframeRequest r;
  r.requester = 1;
  r.target = 9;
  EXPECT_THROW(t.requestKeyframes(r), UnavailableError);
}

TEST(KeyframeCodec, DepthIsLosslessAtItsUnitsAndColourDecodes) {
  const Keyframe kf = syntheticKeyframe(3, 5);
  const codec::EncodedKeyframe e = codec::encodeKeyframe(kf);
  const Keyframe back = codec::decodeKeyframe(e);
  EXPECT_EQ(back.robot_id, 3);
  EXPECT_EQ(back.index, 5);
  ASSERT_EQ(back.frame.depth.width(), 640);
  double max_err = 0.0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u)
      max_err = std::max(max_err, std::abs(static_cast<double>(back.frame.depth.at(u, v)) -
                                           kf.frame.depth.at(u, v)));
  EXPECT_LE(max_err, 0.5 / 5000.0 + 1e-6);
  EXPECT_EQ(back.frame.color.width(), 640);
}

TEST(KeyframeCodec, CorruptDepthIsAnInputError) {
  codec::EncodedKeyframe e = codec::encodeKeyframe(syntheticKeyframe(1, 0));
  e.depth.resize(e.depth.size() / 3);
  EXPECT_THROW(codec::decodeKeyframe(e), InputError);
  e.depth.clear();
  e.depth_codec = "nope";
  e.depth.assign(10, 0);
  EXPECT_THROW(codec::decodeKeyframe(e), InputError);
}

}  // namespace
}  // namespace mapfuse::fusion
