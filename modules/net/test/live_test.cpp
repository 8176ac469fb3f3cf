// Live logs (issue 22, docs/distributed.md "Live"): the wire form of a robot's entries, the
// server's lane order, the store, and a real stream over gRPC with mutual TLS on loopback that
// survives a restart of the server, a restart of the agent and an outage of the link.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/log_entry.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/net/store.hpp"
#include "mapfuse/test/fault_proxy.hpp"
#include "mapfuse/test/support.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

using testing::quickRetries;
using testing::tlsFor;

/// The first `n` keyframes of a synthetic robot's map (nodes, edges, frames; its link once the
/// observer node exists).
fusion::RobotMap prefixMap(const fusion::RobotMap& full, int n) {
  fusion::RobotMap m;
  m.robot_id = full.robot_id;
  m.name = full.name;
  for (const auto& [id, node] : full.graph.nodes())
    if (id.index < n) m.graph.addNode(node);
  for (const auto& e : full.graph.edges())
    if (e.from.index < n && e.to.index < n) m.graph.addEdge(e);
  for (const auto& f : full.frames)
    if (f.keyframe < n) m.frames.push_back(f);
  if (n >= 2) m.links = full.links;
  return m;
}

/// A robot's log as the robot runner makes it: per keyframe, the keyframe, then the graph change;
/// halfway, its own optimization moves every node a little; then the end.
std::vector<fusion::StreamEntry> syntheticLog(int robot, int keyframes) {
  const fusion::RobotUpload full = testing::syntheticUpload(robot, keyframes);
  std::vector<fusion::StreamEntry> log;
  fusion::RobotMap before;
  before.robot_id = robot;
  for (int i = 0; i < keyframes; ++i) {
    fusion::StreamEntry k;
    k.robot = robot;
    k.seq = log.size();
    k.kind = fusion::StreamEntry::Kind::kKeyframe;
    k.keyframe = full.keyframes[static_cast<std::size_t>(i)];
    log.push_back(k);
    fusion::RobotMap after = prefixMap(full.map, i + 1);
    if (i >= keyframes / 2)
      for (auto& [id, node] : after.graph.nodes())
        after.graph.node(id).T_world_node.translation().z() += 1e-3 * (i - id.index);
    fusion::StreamEntry g;
    g.robot = robot;
    g.seq = log.size();
    g.kind = fusion::StreamEntry::Kind::kGraph;
    g.delta = fusion::diffMaps(before, after);
    log.push_back(g);
    before = after;
  }
  fusion::StreamEntry end;
  end.robot = robot;
  end.seq = log.size();
  end.kind = fusion::StreamEntry::Kind::kEnd;
  log.push_back(end);
  return log;
}

/// The keyframes of a log, in its order.
std::vector<codec::EncodedKeyframe> keyframesOf(const std::vector<fusion::StreamEntry>& log) {
  std::vector<codec::EncodedKeyframe> keyframes;
  for (const auto& e : log)
    if (e.kind == fusion::StreamEntry::Kind::kKeyframe) keyframes.push_back(e.keyframe);
  return keyframes;
}

std::vector<WireEntry> wire(const std::vector<fusion::StreamEntry>& log) {
  LaneCounter lanes;
  std::vector<WireEntry> out;
  for (const auto& e : log) out.push_back(lanes.encode(e));
  return out;
}

/// What a sequence of delivered entries rebuilds: the map (deltas applied in order) and the
/// keyframe indices in delivery order; checks the end comes last.
struct Replica {
  fusion::RobotMap map;
  std::vector<std::int64_t> keyframes;
  std::size_t entries = 0;
  bool ended = false;
  void add(const fusion::StreamEntry& e) {
    ASSERT_FALSE(ended) << "an entry after the end";
    ASSERT_EQ(e.seq, entries) << "renumbered without gaps";
    ++entries;
    switch (e.kind) {
      case fusion::StreamEntry::Kind::kKeyframe:
        keyframes.push_back(e.keyframe.index);
        break;
      case fusion::StreamEntry::Kind::kGraph:
        fusion::applyDelta(map, e.delta);
        break;
      case fusion::StreamEntry::Kind::kEnd:
        ended = true;
        break;
    }
  }
};

void expectSameMap(const fusion::RobotMap& a, const fusion::RobotMap& b) {
  ASSERT_EQ(a.graph.nodes().size(), b.graph.nodes().size());
  for (const auto& [id, node] : a.graph.nodes()) {
    ASSERT_TRUE(b.graph.hasNode(id)) << id.str();
    EXPECT_TRUE(node.T_world_node.matrix() == b.graph.node(id).T_world_node.matrix())
        << id.str() << ": not bit for bit";
  }
  EXPECT_EQ(a.graph.edges().size(), b.graph.edges().size());
  EXPECT_EQ(a.links.size(), b.links.size());
  EXPECT_EQ(a.frames.size(), b.frames.size());
}

TEST(LiveLog, GraphChangesCrossTheWireBitForBit) {
  const auto log = syntheticLog(2, 6);
  fusion::RobotMap sent, received;
  sent.robot_id = received.robot_id = 2;
  for (const auto& w : wire(log)) {
    const fusion::StreamEntry e = decodeEntry(w);
    if (e.kind != fusion::StreamEntry::Kind::kGraph) continue;
    fusion::applyDelta(received, e.delta);
  }
  for (const auto& e : log)
    if (e.kind == fusion::StreamEntry::Kind::kGraph) fusion::applyDelta(sent, e.delta);
  expectSameMap(sent, received);
  EXPECT_EQ(received.links.size(), 1u);
}

TEST(LiveLog, TheLostFrameCountCrossesTheWire) {
  std::vector<fusion::StreamEntry> log(2);
  for (std::size_t i = 0; i < 2; ++i) {
    log[i].robot = 1;
    log[i].seq = i;
    log[i].kind = fusion::StreamEntry::Kind::kGraph;
  }
  log[0].delta.frames_lost = 7;
  log[1].delta.name = "robot1";  // a change that does not tell the count
  const auto w = wire(log);
  EXPECT_EQ(decodeEntry(w[0]).delta.frames_lost, 7);
  EXPECT_EQ(decodeEntry(w[1]).delta.frames_lost, -1);  // not told, not 0
}

TEST(LiveLog, AnEntryOfAnotherRobotOrACorruptOneIsRefusedWithAReason) {
  auto w = wire(syntheticLog(1, 2));
  w[0].robot = 3;  // robot 1's keyframe sent as robot 3's
  EXPECT_NE(checkEntry(w[0]).find("keyframe of robot 1"), std::string::npos) << checkEntry(w[0]);
  w[1].payload = "garbage";
  EXPECT_NE(checkEntry(w[1]), "");
  w[2].lane_seq = 7;  // keyframe 1 numbered 7 in its lane
  EXPECT_NE(checkEntry(w[2]).find("numbered as keyframe 7"), std::string::npos) << checkEntry(w[2]);
}

TEST(LiveLog, TheSequencerRebuildsTheSameLogWhateverTheArrivalOrder) {
  const auto log = syntheticLog(1, 8);
  const auto entries = wire(log);
  Replica in_order;
  {
    LogSequencer seq([&](fusion::StreamEntry e) { in_order.add(e); });
    for (const auto& w : entries) seq.add(w);
  }
  ASSERT_TRUE(in_order.ended);
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::vector<WireEntry> shuffled = entries;
    std::mt19937 rng(seed);
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    // ... and some sent twice (a resend after a cut stream).
    shuffled.push_back(shuffled[seed % shuffled.size()]);
    Replica r;
    LogSequencer seq([&](fusion::StreamEntry e) { r.add(e); });
    for (const auto& w : shuffled) seq.add(w);
    ASSERT_TRUE(r.ended) << "seed " << seed;
    EXPECT_EQ(r.entries, log.size()) << "each entry once";
    std::vector<std::int64_t> expected(8);
    for (int i = 0; i < 8; ++i) expected[static_cast<std::size_t>(i)] = i;
    EXPECT_EQ(r.keyframes, expected) << "keyframes in index order, seed " << seed;
    expectSameMap(in_order.map, r.map);
  }
}

TEST(LiveLog, GraphChangesGoAheadOfKeyframesThatAreLate) {
  const auto entries = wire(syntheticLog(1, 4));
  Replica r;
  LogSequencer seq([&](fusion::StreamEntry e) { r.add(e); });
  // Every graph entry arrives, no keyframe yet (an agent catching up after an outage).
  for (const auto& w : entries)
    if (w.kind == EntryKind::kGraph) seq.add(w);
  EXPECT_EQ(r.map.graph.nodes().size(), 4u) << "the whole graph is fused before the images";
  EXPECT_TRUE(r.keyframes.empty());
  for (const auto& w : entries)
    if (w.kind == EntryKind::kEnd) seq.add(w);
  EXPECT_FALSE(r.ended) << "the end waits for its keyframes";
  for (const auto& w : entries)
    if (w.kind == EntryKind::kKeyframe) seq.add(w);
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.keyframes.size(), 4u);
  EXPECT_EQ(seq.state().at(1).frames, 4u);
  EXPECT_EQ(seq.state().at(1).links, 1u);
}

TEST(LiveLog, TheStoreHoldsEachEntryOnceAndKnowsWhatIsMissing) {
  test::TempDir dir;
  UploadStore store(dir.path());
  const auto entries = wire(syntheticLog(1, 3));  // 7 entries, the end last
  for (std::size_t i = 0; i < entries.size(); ++i)
    if (i != 2) {
      EXPECT_FALSE(store.putEntry(entries[i]).duplicate);
    }
  EXPECT_TRUE(store.putEntry(entries[0]).duplicate);
  UploadStore::LogInfo l = store.logOf(1);
  EXPECT_EQ(l.held_below, 2u);
  EXPECT_EQ(l.held_above, (std::vector<std::uint64_t>{3, 4, 5, 6}));
  EXPECT_FALSE(l.ended) << "the end is there, entry 2 is not";
  store.putEntry(entries[2]);
  l = store.logOf(1);
  EXPECT_TRUE(l.ended);
  EXPECT_EQ(l.keyframes, 3u);
  EXPECT_EQ(store.duplicateEntryRows(), 0u);
  EXPECT_EQ(store.entries(1).size(), entries.size());
}

/// A live server whose fusion records what it is handed.
class LiveStream : public ::testing::Test {
 protected:
  void SetUp() override {
    createDeploymentCertificates(certs_.path(), {1, 2});
    startServer("127.0.0.1:0");
  }
  void startServer(const std::string& address) {
    MapServerOptions o;
    o.listen_address = address;
    o.store_dir = store_.path();
    o.tls = tlsFor(certs_.path(), "server");
    o.expected_robots = 1;
    LiveHooks h;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      replica_ = Replica{};
      replica_.map.robot_id = 1;
    }
    h.entry = [this](fusion::StreamEntry e) {
      std::lock_guard<std::mutex> lock(mutex_);
      replica_.add(e);
    };
    h.finish = [this](const UploadStore&, const LiveHooks::FinalRound&) {
      ++finished_;
      return FuseResult{};
    };
    h.frame = [this](int robot) -> std::optional<SharedFrame> {
      if (robot != 1 || !give_frame_) return std::nullopt;
      return frame_;
    };
    h.restart = [this] {
      std::lock_guard<std::mutex> lock(mutex_);
      replica_ = Replica{};
      replica_.map.robot_id = 1;
      ++restarts_;
    };
    server_ = std::make_unique<MapServer>(o, FuseFunction{}, h);
    port_ = server_->port();
  }
  GrpcTransportOptions robot(int id) {
    GrpcTransportOptions o;
    o.robot = id;
    o.server_address = "127.0.0.1:" + std::to_string(port_);
    o.tls = tlsFor(certs_.path(), robotName(id));
    o.server_retry = quickRetries();
    o.server_retry.unreachable_wait_s = 30;
    o.live = true;
    o.state_dir = state_.path();
    return o;
  }
  Replica replica() {
    std::lock_guard<std::mutex> lock(mutex_);
    return replica_;
  }

  test::TempDir certs_, store_, state_;
  std::unique_ptr<MapServer> server_;
  int port_ = 0;
  std::mutex mutex_;
  Replica replica_;
  std::atomic<int> finished_{0};
  int restarts_ = 0;
  std::atomic<bool> give_frame_{false};
  SharedFrame frame_;
};

TEST_F(LiveStream, TheServerHoldsTheWholeLogOnceAfterItsRestartMidStream) {
  const auto log = syntheticLog(1, 10);
  GrpcTransport agent(robot(1));
  ASSERT_FALSE(agent.startLive());
  ASSERT_TRUE(agent.streaming());
  for (std::size_t i = 0; i < 8; ++i) agent.stream(log[i]);
  for (int i = 0; i < 100 && server_->store().logOf(1).entries < 8; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(server_->store().logOf(1).entries, 8u);
  server_.reset();  // the server dies mid-stream; the robot goes on
  for (std::size_t i = 8; i < 15; ++i) agent.stream(log[i]);
  startServer("127.0.0.1:" + std::to_string(port_));  // same store, same port
  for (std::size_t i = 15; i < log.size(); ++i) agent.stream(log[i]);
  agent.upload({});  // live: waits for the last acknowledgement
  ASSERT_TRUE(server_->waitFused(10));
  EXPECT_EQ(finished_, 1);
  EXPECT_EQ(server_->store().duplicateEntryRows(), 0u);
  EXPECT_TRUE(server_->store().logOf(1).ended);
  const Replica r = replica();  // replayed from the store, then streamed
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.entries, log.size());
  EXPECT_EQ(r.keyframes.size(), 10u);
  Replica expected;
  for (const auto& e : log) expected.add(e);
  expectSameMap(expected.map, r.map);
  const auto rep = agent.liveReport();
  ASSERT_TRUE(rep);
  EXPECT_GE(rep->streams, 2u) << "reconnected";
  EXPECT_EQ(rep->entries, log.size());
  EXPECT_FALSE(rep->catch_up_s.empty());
}

TEST_F(LiveStream, ARestartedAgentSendsOnlyWhatTheServerLacks) {
  const auto log = syntheticLog(1, 10);
  {
    GrpcTransport agent(robot(1));
    ASSERT_FALSE(agent.startLive());
    for (std::size_t i = 0; i < 12; ++i) agent.stream(log[i]);
    for (int i = 0; i < 100 && server_->store().logOf(1).entries < 6; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    // Killed here: what it did not send stays in its outbox.
  }
  const std::uint64_t held = server_->store().logOf(1).entries;
  ASSERT_GE(held, 6u);
  GrpcTransport again(robot(1));  // the same state folder; it runs its robot again
  ASSERT_FALSE(again.startLive());
  for (const auto& e : log) again.stream(e);
  again.upload({});
  ASSERT_TRUE(server_->waitFused(10));
  EXPECT_EQ(server_->store().duplicateEntryRows(), 0u);
  const auto rep = again.liveReport();
  ASSERT_TRUE(rep);
  EXPECT_GE(rep->skipped_held, held) << "what the server held is not sent again";
  EXPECT_LE(rep->acknowledged, log.size() - held);
  const Replica r = replica();
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.entries, log.size());
  // A third start: the whole log is on the server, the robot has nothing to send.
  GrpcTransport third(robot(1));
  EXPECT_TRUE(third.startLive());
}

TEST_F(LiveStream, TheRobotLearnsItsSharedFrameAndWritesItsPoseInIt) {
  frame_.reference_robot = 2;
  frame_.members = {2, 1};
  frame_.T_group_robot.translation() = Eigen::Vector3d(10, 0, 0);
  frame_.version = 4;
  const auto log = syntheticLog(1, 4);
  auto o = robot(1);
  o.live_upload.shared_pose_file = state_.path() / "pose.tum";
  GrpcTransport agent(o);
  ASSERT_FALSE(agent.startLive());
  // Keyframe 0 and its graph are acknowledged without a frame (the first pose line is in the
  // robot's own frame); the server gives the frame from the next acknowledgement on. (Giving it
  // from the start raced: an acknowledgement that came back between the two stream() calls made
  // the first line shifted too.)
  for (std::size_t i = 0; i < 2; ++i) agent.stream(log[i]);
  for (int i = 0; i < 500 && !(agent.liveReport() && agent.liveReport()->acknowledged >= 2); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  give_frame_ = true;
  agent.stream(log[2]);  // keyframe 1: its acknowledgement carries the frame
  for (int i = 0; i < 500 && !(agent.liveReport() && agent.liveReport()->frame); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  for (std::size_t i = 3; i < log.size(); ++i) agent.stream(log[i]);
  agent.upload({});
  const auto rep = agent.liveReport();
  ASSERT_TRUE(rep && rep->frame);
  EXPECT_EQ(rep->frame->reference_robot, 2);
  EXPECT_EQ(rep->frame->members, (std::vector<int>{2, 1}));
  EXPECT_EQ(rep->frame_changes, 1u);
  // The pose file grows one line per frame; frames after the frame was learnt are shifted by it.
  std::ifstream in(o.live_upload.shared_pose_file);
  std::string line;
  std::vector<double> xs;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    double t, x;
    std::istringstream(line) >> t >> x;
    xs.push_back(x);
  }
  ASSERT_EQ(xs.size(), 4u);
  EXPECT_LT(xs.front(), 1.0) << "before the frame was known: its own frame";
  EXPECT_GT(xs.back(), 10.0) << "in the group's frame";
}

TEST_F(LiveStream, GraphChangesGoFirstWhenTheLinkComesBack) {
  test::FaultProxyOptions p;
  p.target_port = port_;
  p.bytes_per_s = 100000;  // 11 keyframes of 20 kB: two seconds behind the graph
  test::FaultProxy proxy(p);
  auto o = robot(1);
  o.server_address = "127.0.0.1:" + std::to_string(proxy.port());
  GrpcTransport agent(o);
  ASSERT_FALSE(agent.startLive());
  const auto log = syntheticLog(1, 12);
  agent.stream(log[0]);
  agent.stream(log[1]);
  for (int i = 0; i < 100 && server_->store().logOf(1).entries < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  proxy.setDown(true);  // an outage: the robot keeps mapping
  for (std::size_t i = 2; i < log.size() - 1; ++i) agent.stream(log[i]);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::size_t stored_during = server_->store().logOf(1).entries;
  proxy.setDown(false);
  // Right after the link returns the server holds the robot's graph before all its images.
  bool graph_first = false;
  for (int i = 0; i < 400; ++i) {
    const Replica r = replica();
    // 12 keyframes and 12 graph changes in all; all 12 nodes there before the 12th keyframe.
    if (r.map.graph.nodes().size() == 12 && r.keyframes.size() < 12) graph_first = true;
    if (r.keyframes.size() == 12) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  agent.stream(log.back());
  agent.upload({});
  EXPECT_EQ(stored_during, 2u) << "nothing got through the outage";
  EXPECT_TRUE(graph_first) << "the graph changes went ahead of the keyframes";
  EXPECT_TRUE(replica().ended);
  const auto rep = agent.liveReport();
  ASSERT_TRUE(rep);
  ASSERT_FALSE(rep->catch_up_s.empty());
  EXPECT_LT(rep->catch_up_s.back(), 10.0);
}

/// A live server expecting robots 1 and 2 that takes robots silent for 1 s as gone (once one
/// has ended); its fusion records what each final round was handed, per robot.
class LiveGone : public ::testing::Test {
 protected:
  void SetUp() override {
    createDeploymentCertificates(certs_.path(), {1, 2});
    MapServerOptions o;
    o.listen_address = "127.0.0.1:0";
    o.store_dir = store_.path();
    o.tls = tlsFor(certs_.path(), "server");
    o.expected_robots = 2;
    o.gone_after_s = 1.0;
    LiveHooks h;
    h.entry = [this](fusion::StreamEntry e) {
      std::lock_guard<std::mutex> lock(mutex_);
      Replica& r = replicas_[e.robot];
      r.map.robot_id = e.robot;
      r.add(e);
    };
    h.finish = [this](const UploadStore&, const LiveHooks::FinalRound& round) {
      std::lock_guard<std::mutex> lock(mutex_);
      rounds_.push_back(replicas_);
      round_info_.push_back(round);
      return FuseResult{};
    };
    h.restart = [this] {
      std::lock_guard<std::mutex> lock(mutex_);
      replicas_.clear();
      ++restarts_;
    };
    server_ = std::make_unique<MapServer>(o, FuseFunction{}, h);
  }
  GrpcTransportOptions robot(int id) {
    GrpcTransportOptions o;
    o.robot = id;
    o.server_address = "127.0.0.1:" + std::to_string(server_->port());
    o.tls = tlsFor(certs_.path(), robotName(id));
    o.server_retry = quickRetries();
    o.server_retry.unreachable_wait_s = 30;
    o.live = true;
    o.state_dir = id == 1 ? state1_.path() : state2_.path();
    return o;
  }
  /// Robot `id` streams its whole log and waits for the last acknowledgement.
  void streamWholeLog(int id, const std::vector<fusion::StreamEntry>& log) {
    GrpcTransport agent(robot(id));
    ASSERT_FALSE(agent.startLive());
    for (const auto& e : log) agent.stream(e);
    agent.upload({});
  }
  std::vector<std::map<int, Replica>> rounds() {
    std::lock_guard<std::mutex> lock(mutex_);
    return rounds_;
  }
  /// Each entry of `log` exactly once in the replica (Replica::add refuses a gap or a repeat),
  /// the end last.
  static void expectWholeLogOnce(const std::map<int, Replica>& round, int robot,
                                 const std::vector<fusion::StreamEntry>& log, int keyframes) {
    const auto it = round.find(robot);
    ASSERT_NE(it, round.end()) << "robot " << robot << " is not in the round";
    EXPECT_TRUE(it->second.ended) << "robot " << robot;
    EXPECT_EQ(it->second.entries, log.size()) << "robot " << robot;
    EXPECT_EQ(it->second.keyframes.size(), static_cast<std::size_t>(keyframes))
        << "robot " << robot;
  }

  test::TempDir certs_, store_, state1_, state2_;
  std::unique_ptr<MapServer> server_;
  std::mutex mutex_;
  std::map<int, Replica> replicas_;
  std::vector<std::map<int, Replica>> rounds_;
  std::vector<LiveHooks::FinalRound> round_info_;
  int restarts_ = 0;
};

TEST_F(LiveGone, ARobotThatNeverStreamedIsTakenAsGone) {
  // Robot 2 was killed before its first entry: the server must not wait for it for ever.
  const auto log1 = syntheticLog(1, 6);
  streamWholeLog(1, log1);
  ASSERT_TRUE(server_->waitFused(20)) << "the server waited for robot 2, which never streamed";
  const auto r = rounds();
  ASSERT_EQ(r.size(), 1u);
  expectWholeLogOnce(r[0], 1, log1, 6);
  EXPECT_EQ(r[0].count(2), 0u);
  EXPECT_EQ(round_info_[0].unseen_gone, 1);
  EXPECT_EQ(server_->fusionRound(), 1);
  EXPECT_FALSE(server_->fusionOutdated());
}

TEST_F(LiveGone, ARobotThatArrivesAfterItWasTakenAsGoneIsFusedOnceInANewRound) {
  const auto log1 = syntheticLog(1, 6), log2 = syntheticLog(2, 5);
  streamWholeLog(1, log1);
  ASSERT_TRUE(server_->waitFused(20));
  ASSERT_EQ(rounds().size(), 1u);
  // Robot 2 starts late: its entries are stored and acknowledged as always, and the server
  // fuses again with every robot's entries once.
  streamWholeLog(2, log2);
  ASSERT_TRUE(server_->waitFused(20, 2)) << "no final round with the robot that came late";
  const auto r = rounds();
  ASSERT_EQ(r.size(), 2u);
  expectWholeLogOnce(r[1], 1, log1, 6);
  expectWholeLogOnce(r[1], 2, log2, 5);
  EXPECT_EQ(round_info_[1].round, 2);
  EXPECT_EQ(round_info_[1].unseen_gone, 0);
  EXPECT_EQ(restarts_, 1);
  EXPECT_EQ(server_->store().duplicateEntryRows(), 0u);
  EXPECT_FALSE(server_->fusionOutdated());
}

TEST_F(LiveGone, ARobotGoneMidRunThatComesBackIsFusedOnceInANewRound) {
  // Robot 2 streams half its log and falls silent (an outage longer than --gone-after-s): the
  // first final round has that half; when it streams the rest, a second round has all of it.
  const auto log1 = syntheticLog(1, 6), log2 = syntheticLog(2, 6);
  GrpcTransport agent2(robot(2));
  ASSERT_FALSE(agent2.startLive());
  const std::size_t half = 6;  // three keyframes and their graph changes
  for (std::size_t i = 0; i < half; ++i) agent2.stream(log2[i]);
  for (int i = 0; i < 200 && server_->store().logOf(2).entries < half; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  streamWholeLog(1, log1);
  ASSERT_TRUE(server_->waitFused(20));
  {
    const auto r = rounds();
    ASSERT_EQ(r.size(), 1u);
    expectWholeLogOnce(r[0], 1, log1, 6);
    ASSERT_EQ(r[0].count(2), 1u);
    EXPECT_EQ(r[0].at(2).entries, half);
    EXPECT_FALSE(r[0].at(2).ended);
    EXPECT_EQ(round_info_[0].gone, std::vector<int>{2});
  }
  for (std::size_t i = half; i < log2.size(); ++i) agent2.stream(log2[i]);
  agent2.upload({});
  ASSERT_TRUE(server_->waitFused(20, 2)) << "no final round with the rest of robot 2's log";
  const auto r = rounds();
  ASSERT_EQ(r.size(), 2u);
  expectWholeLogOnce(r[1], 1, log1, 6);
  expectWholeLogOnce(r[1], 2, log2, 6);
  EXPECT_TRUE(round_info_[1].gone.empty());
  EXPECT_EQ(server_->store().duplicateEntryRows(), 0u);
}

/// A robot's answers as the robot runner gives them (unpaced): its keyframes made before the
/// requester's time, the listed indices or the `latest` newest first.
class LogProvider : public fusion::KeyframeProvider {
 public:
  explicit LogProvider(std::vector<codec::EncodedKeyframe> keyframes)
      : keyframes_(std::move(keyframes)) {}
  std::vector<codec::EncodedKeyframe> provideKeyframes(const fusion::KeyframeRequest& r) override {
    std::vector<codec::EncodedKeyframe> out;
    for (auto it = keyframes_.rbegin();
         it != keyframes_.rend() && static_cast<int>(out.size()) < r.latest; ++it)
      if (it->timestamp_s < r.up_to_time_s) out.push_back(*it);
    return out;
  }
  std::vector<fusion::KeyframeSummary> provideSummaries(const fusion::SummaryRequest&) override {
    return {};
  }

 private:
  std::vector<codec::EncodedKeyframe> keyframes_;
};

TEST_F(LiveGone, AKeyframeRequestDuringAPeerOutageIsAnsweredByTheServerOrWhenTheLinkReturns) {
  // Robot 2 answers its peers through a fault proxy and streams its log to the server, which
  // holds its first 5 keyframes (t = 0 ... 2 s) when robot 1's link to robot 2 goes down.
  const auto log2 = syntheticLog(2, 8);  // keyframe i at t = 0.5 i
  LogProvider provider(keyframesOf(log2));
  auto o2 = robot(2);
  o2.listen_address = "127.0.0.1:0";
  GrpcTransport agent2(o2);
  agent2.registerRobot(2, &provider);
  ASSERT_FALSE(agent2.startLive());
  for (std::size_t i = 0; i < 10; ++i) agent2.stream(log2[i]);
  for (int i = 0; i < 200 && server_->store().logOf(2).entries < 10; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(server_->store().logOf(2).entries, 10u);
  test::FaultProxyOptions p;
  p.target_port = agent2.peerPort();
  test::FaultProxy proxy(p);
  auto o1 = robot(1);
  o1.peers = {{2, "127.0.0.1:" + std::to_string(proxy.port())}};
  o1.peer_retry = quickRetries();
  o1.peer_retry.unreachable_wait_s = 20;
  GrpcTransport agent1(o1);

  fusion::KeyframeRequest r;
  r.requester = 1;
  r.target = 2;
  r.up_to_time_s = 1.6;  // keyframes 3, 2, 1
  r.latest = 3;
  const auto direct = agent1.requestKeyframes(r);
  ASSERT_EQ(direct.size(), 3u);
  EXPECT_EQ(direct[0].index, 3);

  proxy.setDown(true);  // the link to robot 2 is down; the server is reachable
  for (int i = 0; i < 100 && proxy.cut() == 0; ++i)  // the proxy cuts within its 20 ms poll
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(proxy.cut(), 1u);
  const auto served = agent1.requestKeyframes(r);
  ASSERT_EQ(served.size(), direct.size()) << "answered from the server's copy";
  for (std::size_t i = 0; i < served.size(); ++i) {
    EXPECT_EQ(served[i].index, direct[i].index);
    EXPECT_EQ(served[i].timestamp_s, direct[i].timestamp_s);
    EXPECT_TRUE(served[i].depth == direct[i].depth && served[i].color == direct[i].color)
        << "keyframe " << served[i].index << ": not the peer's bytes";
  }
  auto traffic = agent1.traffic();
  EXPECT_EQ(traffic.by_robot[2]["keyframes_from_server"].messages, 1u);

  // Past what the server holds (t = 3.2 s): the request is kept and retried, and answered by
  // robot 2 once the link is back.
  fusion::KeyframeRequest later = r;
  later.up_to_time_s = 3.2;  // keyframes 6, 5, 4
  const auto start = std::chrono::steady_clock::now();
  std::thread back([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    proxy.setDown(false);
  });
  std::vector<codec::EncodedKeyframe> after;
  try {
    after = agent1.requestKeyframes(later);
  } catch (const Error& e) {
    ADD_FAILURE() << e.what();
  }
  back.join();
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(after.size(), 3u);
  EXPECT_EQ(after[0].index, 6);
  EXPECT_EQ(after[2].index, 4);
  EXPECT_GE(waited_s, 1.4) << "answered before the link came back";
  traffic = agent1.traffic();
  EXPECT_EQ(traffic.by_robot[2]["keyframes"].messages, 2u) << "the peer answered twice";
  EXPECT_EQ(traffic.by_robot[2]["keyframes_from_server"].messages, 1u);
}

/// A keyframe of real images (a textured 160 x 120 colour image, a depth ramp), encoded as the
/// robot encodes it: JPEG colour, so that the budget can re-encode it at a lower quality.
codec::EncodedKeyframe imageKeyframe(int robot, std::int64_t index) {
  Keyframe kf;
  kf.robot_id = robot;
  kf.index = index;
  kf.frame.robot_id = robot;
  kf.frame.sequence = 10 * index;
  kf.frame.timestamp_s = 0.5 * static_cast<double>(index);
  kf.frame.intrinsics = Intrinsics{130, 130, 79.5, 59.5, 160, 120};
  kf.frame.color = ColorImage(160, 120);
  kf.frame.depth = DepthImage(160, 120);
  std::mt19937 rng(static_cast<unsigned>(index) + 1);
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u) {
      for (int c = 0; c < 3; ++c)
        kf.frame.color.at(u, v, c) =
            static_cast<std::uint8_t>((u * (c + 1) + v * 3) % 256 ^ (rng() & 63));
      kf.frame.depth.at(u, v) = 1.0f + 0.002f * static_cast<float>(u + v);
    }
  return codec::encodeKeyframe(kf);
}

TEST_F(LiveStream, KeyframesDegradedUnderTheBudgetAreRefinedAtFullQualityBeforeTheEnd) {
  auto log = syntheticLog(1, 8);
  std::map<std::uint64_t, std::vector<std::uint8_t>> full_colour;  // by seq
  for (auto& e : log)
    if (e.kind == fusion::StreamEntry::Kind::kKeyframe) {
      e.keyframe = imageKeyframe(1, e.keyframe.index);
      full_colour[e.seq] = e.keyframe.color;
    }
  auto o = robot(1);
  o.live_upload.max_upload_kbps = 1200;  // 150 kB/s: the 8 keyframes are seconds of backlog
  o.live_upload.degrade_backlog_s = 0.3;
  GrpcTransport agent(o);
  ASSERT_FALSE(agent.startLive());
  for (const auto& e : log) agent.stream(e);
  agent.upload({});  // waits for the end, which waits for the refinements
  ASSERT_TRUE(server_->waitFused(30));
  const auto rep = agent.liveReport();
  ASSERT_TRUE(rep);
  std::cout << "[refine] keyframes degraded " << rep->keyframes_degraded << " (saved "
            << rep->degraded_bytes_saved << " B), refined " << rep->keyframes_refined << " ("
            << rep->refined_bytes << " B)\n";
  EXPECT_GT(rep->keyframes_degraded, 0u) << "nothing was degraded: the test proves nothing";
  EXPECT_EQ(rep->keyframes_refined, rep->keyframes_degraded);
  // The server holds every keyframe at full quality (the robot's own bytes) ...
  std::size_t checked = 0;
  for (const WireEntry& w : server_->store().entries(1)) {
    if (w.kind != EntryKind::kKeyframe) continue;
    const fusion::StreamEntry e = decodeEntry(w);
    EXPECT_EQ(e.keyframe.color, full_colour.at(w.seq)) << "keyframe entry " << w.seq;
    ++checked;
  }
  EXPECT_EQ(checked, 8u);
  // ... and its final fusion was made from them: the live state was rebuilt from the store.
  EXPECT_EQ(restarts_, 1);
  EXPECT_EQ(replica().entries, log.size());
  EXPECT_EQ(server_->store().duplicateEntryRows(), 0u);
}

TEST_F(LiveGone, APeerServiceStartedBeforeItsRobotHoldsCallsUntilTheRobotRuns) {
  // An agent starts its peer service before it asks the server what it holds (which waits for
  // a server that is down): a peer asking meanwhile is held, not refused as unreachable, which
  // after the peer wait would take this robot as gone.
  const auto log2 = syntheticLog(2, 4);
  LogProvider provider(keyframesOf(log2));
  auto o2 = robot(2);
  o2.listen_address = "127.0.0.1:0";
  GrpcTransport agent2(o2);
  agent2.startPeerService();
  ASSERT_GT(agent2.peerPort(), 0);
  auto o1 = robot(1);
  o1.peers = {{2, "127.0.0.1:" + std::to_string(agent2.peerPort())}};
  o1.peer_retry = quickRetries();
  o1.peer_retry.unreachable_wait_s = 1.0;  // unreachable for 1 s: gone
  GrpcTransport agent1(o1);
  std::thread robot_starts([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    agent2.registerRobot(2, &provider);
  });
  fusion::KeyframeRequest r;
  r.requester = 1;
  r.target = 2;
  r.up_to_time_s = 10.0;
  r.latest = 3;
  std::vector<codec::EncodedKeyframe> got;
  try {
    got = agent1.requestKeyframes(r);
  } catch (const Error& e) {
    ADD_FAILURE() << e.what();
  }
  robot_starts.join();
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].index, 3);
  agent2.registerRobot(2, nullptr);  // the robot goes away: later calls are refused at once
}

}  // namespace
}  // namespace mapfuse::net
