// The multi-robot runner on a short real split of the 7-Scenes kitchen: robot1 frames 0–140,
// robot2 frames 100–240, linked by appearance in the overlap; the server fuses them.
#include "mapfuse/pipeline/multi_robot.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <optional>
#include <thread>

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "../src/robot_bodies.hpp"  // the carve step is internal to the pipeline
#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/mapping/mapper.hpp"
#include "mapfuse/pipeline/builtins.hpp"
#include "mapfuse/pipeline/live_fusion.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "mapfuse/registration/reprojection.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {

/// The inode of `p` (0 if it does not exist): a file linked into a new folder keeps it.
ino_t fileInode(const std::filesystem::path& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 ? st.st_ino : 0;
}
namespace fs = std::filesystem;

std::string splitPipeline(const std::string& kitchen, const std::string& extra = "") {
  return R"(
name: split_test
robots:
  - id: 1
    grabber: {type: seven_scenes, params: {path: ")" +
         kitchen + R"(", first: 0, last: 140, stride: 2}}
  - id: 2
    grabber: {type: seven_scenes, params: {path: ")" +
         kitchen + R"(", first: 100, last: 240, stride: 2}}
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
links: {detection: false, appearance: true}
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
mapper: {type: voxel, params: {leaf_size_m: 0.02}}
outputs: {map: {type: ply}, snapshots: []}
)" + extra;
}

/// Keeps every stream entry, in arrival order per robot.
struct RecordingSink final : fusion::StreamSink {
  std::mutex mutex;
  std::map<int, std::vector<fusion::StreamEntry>> entries;
  void onEntry(const fusion::StreamEntry& e) override {
    std::lock_guard<std::mutex> lock(mutex);
    entries[e.robot].push_back(e);
  }
};

/// Runs both robots as threads and returns their uploads (and their streams into `sink`).
std::vector<fusion::RobotUpload> runRobots(const Config& cfg, PluginRegistry& registry,
                                           fusion::StreamSink* sink = nullptr) {
  const PipelineSpec spec = parsePipeline(cfg, registry);
  fusion::InProcessTransport transport;
  transport.setStreamSink(sink);
  std::vector<std::unique_ptr<RobotRunner>> robots;
  for (const auto& r : spec.robots)
    robots.push_back(std::make_unique<RobotRunner>(cfg, registry, spec, r.id, transport));
  std::vector<std::thread> threads;
  for (auto& r : robots) threads.emplace_back([&r] { r->run(false); });
  for (auto& t : threads) t.join();
  return transport.takeUploads();
}

double maxDifference(const Trajectory& a, const Trajectory& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0.0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    d = std::max(d, (a[i].T_world_camera.translation() - b[i].T_world_camera.translation()).norm());
  return d;
}

/// Refiner `recording`: keeps the guess and counts the registrations between two robots'
/// frames (link-node verification) with and without keypoint correspondences.
struct RecordingRefinerParams {
  template <class V>
  void visit(V&) {}
  std::string validate() const { return ""; }
};
struct RecordingLog {
  std::atomic<int> cross_robot{0}, cross_robot_with_features{0};
};
RecordingLog& recordingLog() {
  static RecordingLog log;
  return log;
}
class RecordingRefiner final : public Refiner {
 public:
  using Params = RecordingRefinerParams;
  explicit RecordingRefiner(Params) {}

 protected:
  struct Data : RefinerFrameData {
    int robot = 0;
  };
  std::string doName() const override { return "recording"; }
  std::shared_ptr<const RefinerFrameData> doPrepare(const Frame& frame,
                                                    RegistrationStatus& status) const override {
    auto data = std::make_shared<Data>();
    data->points = 1000;
    data->robot = frame.robot_id;
    status = RegistrationStatus::kOk;
    return data;
  }
  RegistrationResult doRefine(const RefinerFrameData& t, const RefinerFrameData& s,
                              const Eigen::Isometry3d& guess) const override {
    if (static_cast<const Data&>(t).robot != static_cast<const Data&>(s).robot)
      ++recordingLog().cross_robot;
    RegistrationResult r;
    r.status = RegistrationStatus::kOk;
    r.converged = true;
    r.T_target_source = guess;
    r.fitness = 1.0;
    r.inliers = r.matches = 1000;
    r.inlier_rmse_m = 0.005;
    r.information = Matrix6d::Identity() * 1e4;
    return r;
  }
  RegistrationResult doRefineWithFeatures(const RefinerFrameData& t, const RefinerFrameData& s,
                                          const Eigen::Isometry3d& guess,
                                          const FeatureConstraints& features) const override {
    if (static_cast<const Data&>(t).robot != static_cast<const Data&>(s).robot && !features.empty())
      ++recordingLog().cross_robot_with_features;
    return doRefine(t, s, guess);
  }
};

/// Hands a robot's frames out one at a time, as the test releases them (robot id → frames it may
/// read), so a robot played at a speed can be held still and stepped without dropping a frame.
struct FrameGate {
  std::mutex mutex;
  std::condition_variable released;
  std::map<int, int> permits;
  bool open = false;
  void release(int robot) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++permits[robot];
    }
    released.notify_all();
  }
  void openAll() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      open = true;
    }
    released.notify_all();
  }
  void take(int robot) {
    std::unique_lock<std::mutex> lock(mutex);
    released.wait(lock, [&] { return open || permits[robot] > 0; });
    if (!open) --permits[robot];
  }
  void giveBack(int robot) { release(robot); }
};
FrameGate& frameGate() {
  static FrameGate gate;
  return gate;
}
/// Grabber `gated_seven_scenes`: seven_scenes, each frame read only once frameGate() releases it.
class GatedSevenScenes final : public Grabber {
 public:
  using Params = io::SevenScenesParams;
  explicit GatedSevenScenes(Params p) : inner_(std::move(p)) {}

 protected:
  GrabResult doGrab() override {
    frameGate().take(robotId());
    GrabResult r = inner_.grab();
    if (r.status != GrabResult::Status::kOk) frameGate().giveBack(robotId());
    return r;
  }
  std::optional<std::size_t> doSize() const override { return inner_.size(); }
  std::string doDescribe() const override { return "gated " + inner_.describe(); }

 private:
  io::SevenScenesGrabber inner_;
};

class MultiRobot : public ::testing::Test {
 protected:
  void SetUp() override { registerBuiltins(registry_); }
  PluginRegistry registry_;
};

TEST_F(MultiRobot, KitchenSplitLinksByAppearanceFusesAndRejectsAnInjectedWrongLink) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  const Config cfg = Config::fromString(splitPipeline(kitchen.string()), "split.yaml");
  std::vector<fusion::RobotUpload> uploads = runRobots(cfg, registry_);
  ASSERT_EQ(uploads.size(), 2u);
  std::size_t links = 0;
  for (const auto& u : uploads) links += u.map.links.size();
  ASSERT_GE(links, 1u) << "the overlap of frames 100-140 must give a link-node";

  test::TempDir out;
  RunOptions o;
  o.out_dir = (out / "a").string();
  const FusionOutputs a = fuseAndWrite(cfg, registry_, uploads, o);
  ASSERT_EQ(a.fusion.groups.size(), 1u) << a.report.dump(1);
  EXPECT_TRUE(fs::is_regular_file(out / "a" / "map.ply"));
  EXPECT_TRUE(fs::is_regular_file(out / "a" / "map_robot2.ply"));
  EXPECT_TRUE(fs::is_regular_file(out / "a" / "graph_fused.g2o"));
  const auto& acc = a.report["accuracy"]["group1"];
  EXPECT_LT(acc["ate_joint"]["translation_m"]["rmse"].get<double>(), 0.05) << acc.dump(1);
  EXPECT_LT(acc["T_reference_robot"]["robot2"]["error"]["translation_m"].get<double>(), 0.05);
  EXPECT_LT(acc["T_reference_robot"]["robot2"]["error"]["rotation_deg"].get<double>(), 2.0);

  // A wrong link (0.5 m, 10 deg off a real one) is rejected and changes nothing by 1 cm.
  std::vector<fusion::RobotUpload> bad = uploads;
  for (auto& u : bad)
    if (!u.map.links.empty()) {
      fusion::LinkNode wrong = u.map.links.front();
      wrong.T_observer_observed = wrong.T_observer_observed * Eigen::Translation3d(0.5, 0.0, 0.0) *
                                  Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ());
      wrong.cue = "injected";
      u.map.links.push_back(wrong);
      break;
    }
  o.out_dir = (out / "b").string();
  const FusionOutputs b = fuseAndWrite(cfg, registry_, bad, o);
  std::size_t rejected = 0;
  for (const auto& d : b.fusion.links)
    if (d.link.cue == "injected") rejected += d.accepted ? 0 : 1;
  EXPECT_EQ(rejected, 1u);
  for (int r : {1, 2}) EXPECT_LT(maxDifference(a.trajectories.at(r), b.trajectories.at(r)), 0.01);

  // Without links the robots stay apart, never merged wrongly.
  std::vector<fusion::RobotUpload> none = uploads;
  for (auto& u : none) u.map.links.clear();
  o.out_dir = (out / "c").string();
  const FusionOutputs c = fuseAndWrite(cfg, registry_, none, o);
  EXPECT_EQ(c.fusion.groups.size(), 2u);
  EXPECT_FALSE(c.report["fusion"]["merged"].get<bool>());

  // The robots answer by the requester's time, so a second threaded run is identical.
  const std::vector<fusion::RobotUpload> again = runRobots(cfg, registry_);
  o.out_dir = (out / "d").string();
  const FusionOutputs d = fuseAndWrite(cfg, registry_, again, o);
  for (int r : {1, 2}) EXPECT_EQ(maxDifference(a.trajectories.at(r), d.trajectories.at(r)), 0.0);
}

TEST_F(MultiRobot, APacedRobotDoesNotWaitForAStalledPeerAndLinksOnceThePeerHasProgressed) {
  // Played in real time a robot cannot wait for a peer to reach its time (the kitchen split's
  // robot 2 starts 16 s into the sequence: waiting, it dropped all but 5 frames). Robot 1 here has
  // not read a frame when robot 2's first keyframe asks it for summaries.
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  registry_.of<Grabber>().add<GatedSevenScenes>("gated_seven_scenes", "test: frames as released");
  std::string yaml = splitPipeline(kitchen.string(), "playback: {speed: 1.0}\n");
  for (std::size_t at; (at = yaml.find("type: seven_scenes")) != std::string::npos;)
    yaml.replace(at, 18, "type: gated_seven_scenes");
  const Config cfg = Config::fromString(yaml, "split.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  FrameGate& gate = frameGate();
  fusion::InProcessTransport transport;
  auto robot1 = std::make_unique<RobotRunner>(cfg, registry_, spec, 1, transport);
  auto robot2 = std::make_unique<RobotRunner>(cfg, registry_, spec, 2, transport);
  struct OpenAtExit {  // the grabbers' threads must not wait for a release when the robots go
    ~OpenAtExit() { frameGate().openAll(); }
  } open_at_exit;

  auto first = std::async(std::launch::async, [&] {
    gate.release(2);
    return robot2->step();
  });
  const bool returned = first.wait_for(std::chrono::seconds(60)) == std::future_status::ready;
  if (!returned) robot1->finish();  // the old runner waits for robot 1: let it go
  EXPECT_TRUE(first.get());
  ASSERT_TRUE(returned) << "robot 2's step waited for robot 1, which had not started";
  for (int i = 0; i < 600 && transport.traffic().by_robot[2]["requests"].messages == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_GE(transport.traffic().by_robot[2]["requests"].messages, 1u)
      << "robot 2's first keyframe asks robot 1 for its summaries";

  // Robot 1 runs (robot 2 holds still: its frames are not released), then robot 2 goes on.
  do gate.release(1);
  while (robot1->step());
  robot1->finish();
  do gate.release(2);
  while (robot2->step());
  robot2->finish();
  const auto& links = robot2->upload().map.links;
  ASSERT_GE(links.size(), 1u) << robot2->report()["links"].dump(1);
  for (const auto& l : links) EXPECT_EQ(l.observed.robot, 1);
}

TEST_F(MultiRobot, RobotsKeepAFewRefinerFramesAndTheirKeyframesOnceAndMakeTheSameMaps) {
  // When the keyframe codec gives back a robot's depth to the bit (7-Scenes' millimetres coded
  // in millimetres), its graph builder may drop the refiner frames of old keyframes and prepare
  // them again from the encoded depth: the same graphs and links, to the bit, as with every
  // refiner frame kept. In 5000ths of a metre the depth comes back off by rounding, and every
  // refiner frame is kept. Geometric loop candidates make the final pass read old keyframes.
  // The keyframes go to the transport; the robot keeps its map and its encoded keyframes (for
  // its peers), no third copy in its upload.
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  struct Run {
    std::vector<fusion::RobotUpload> uploads;
    std::vector<nlohmann::json> slam;
  };
  const auto run = [&](int kept, int units) {
    std::string yaml = splitPipeline(
        kitchen.string(), "codec: {depth_units_per_metre: " + std::to_string(units) + "}\n");
    const std::string graph = "graph: {type: keyframe_graph}";
    yaml.replace(yaml.find(graph), graph.size(),
                 "graph: {type: keyframe_graph, params: {loop_geometric_min_fitness: 0.5, "
                 "refiner_frames_kept: " +
                     std::to_string(kept) + "}}");
    const Config cfg = Config::fromString(yaml, "split.yaml");
    const PipelineSpec spec = parsePipeline(cfg, registry_);
    fusion::InProcessTransport transport;
    std::vector<std::unique_ptr<RobotRunner>> robots;
    for (const auto& r : spec.robots)
      robots.push_back(std::make_unique<RobotRunner>(cfg, registry_, spec, r.id, transport));
    std::vector<std::thread> threads;
    for (auto& r : robots) threads.emplace_back([&r] { r->run(false); });
    for (auto& t : threads) t.join();
    Run out;
    out.uploads = transport.takeUploads();
    std::sort(out.uploads.begin(), out.uploads.end(),
              [](const auto& a, const auto& b) { return a.map.robot_id < b.map.robot_id; });
    EXPECT_EQ(out.uploads.size(), robots.size());
    for (std::size_t i = 0; i < robots.size(); ++i) {
      EXPECT_TRUE(robots[i]->upload().keyframes.empty());
      EXPECT_GT(robots[i]->keyframesUploaded(), 0u);
      EXPECT_EQ(robots[i]->keyframesUploaded(), out.uploads[i].keyframes.size());
      out.slam.push_back(robots[i]->report()["slam"]);
    }
    return out;
  };
  const Run all = run(0, 1000), few = run(2, 1000), rounded = run(2, 5000);
  ASSERT_EQ(all.uploads.size(), 2u);
  ASSERT_EQ(few.uploads.size(), 2u);
  std::size_t links = 0, reloaded = 0;
  for (std::size_t i = 0; i < 2; ++i) {
    const fusion::RobotMap& a = all.uploads[i].map;
    EXPECT_TRUE(fusion::diffMaps(a, few.uploads[i].map).empty()) << "robot " << a.robot_id;
    EXPECT_EQ(a.graph.edgeCount(), few.uploads[i].map.graph.edgeCount());
    links += a.links.size();
    EXPECT_EQ(all.slam[i]["refiner_frames_dropped"].get<std::size_t>(), 0u);
    EXPECT_GT(few.slam[i]["refiner_frames_dropped"].get<std::size_t>(), 0u) << few.slam[i].dump(1);
    reloaded += few.slam[i]["refiner_frames_reloaded"].get<std::size_t>();
    EXPECT_EQ(rounded.slam[i]["refiner_frames_dropped"].get<std::size_t>(), 0u);
  }
  EXPECT_GE(links, 1u);
  EXPECT_GT(reloaded, 0u);
}

TEST_F(MultiRobot, LinkVerificationHandsTheKeypointInliersToTheRefiner) {
  // fast_gicp's feature_weight weighs the RANSAC inliers beside the geometry; a link-node's
  // registration must give them to the refiner as tracking does (it once did not).
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  registry_.of<Refiner>().add<RecordingRefiner>("recording", "test: counts feature calls");
  std::string yaml = splitPipeline(kitchen.string());
  const std::string gicp = "{type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}";
  yaml.replace(yaml.find(gicp), gicp.size(), "{type: recording}");
  const Config cfg = Config::fromString(yaml, "split.yaml");
  recordingLog().cross_robot = 0;
  recordingLog().cross_robot_with_features = 0;
  const std::vector<fusion::RobotUpload> uploads = runRobots(cfg, registry_);
  std::size_t links = 0;
  for (const auto& u : uploads) links += u.map.links.size();
  EXPECT_GE(links, 1u);
  EXPECT_GE(recordingLog().cross_robot.load(), 1);
  EXPECT_EQ(recordingLog().cross_robot_with_features.load(), recordingLog().cross_robot.load());
}

TEST_F(MultiRobot, BadLinkParamsAndMissingFusionStagesAreConfigErrors) {
  const std::string base = splitPipeline("/nonexistent");
  const Config codec = Config::fromString(base + "codec: {depth: nope}\n", "x.yaml");
  EXPECT_THROW(validateMultiRobot(codec, registry_, parsePipeline(codec, registry_)), ConfigError);
  const Config threads = Config::fromString(base + "codec: {threads: 3}\n", "x.yaml");
  try {
    validateMultiRobot(threads, registry_, parsePipeline(threads, registry_));
    FAIL() << "codec threads 3 must be refused";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("threads must be 1 or 2"), std::string::npos) << e.what();
  }
  const Config two = Config::fromString(base + "codec: {threads: 2, jpeg_quality: 85}\n", "x.yaml");
  const codec::KeyframeCodecOptions o = parseCodecOptions(two, parsePipeline(two, registry_).codec);
  EXPECT_EQ(o.threads, 2);
  EXPECT_EQ(o.jpeg_quality, 85);
  try {
    const Config cfg = Config::fromString(
        "name: t\nrobots: [{grabber: {type: tum, params: {path: x}}}]\nmapper: {type: voxel}\n"
        "links: {appearance: true}\n",
        "t.yaml");
    parsePipeline(cfg, registry_);
    FAIL() << "links without fusion must be refused";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fusion"), std::string::npos) << e.what();
  }
  const Config bad = Config::fromString(
      splitPipeline("/nonexistent").replace(base.find("appearance: true"), 16, "min_inliers: 1"),
      "y.yaml");
  EXPECT_THROW(validateMultiRobot(bad, registry_, parsePipeline(bad, registry_)), ConfigError);
}

TEST_F(MultiRobot, StreamsFuseLikeUploadsAndAMidRunSnapshotHoldsExactlyTheStreamedKeyframes) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  const Config cfg = Config::fromString(splitPipeline(kitchen.string()), "split.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  RecordingSink sink;
  const std::vector<fusion::RobotUpload> uploads = runRobots(cfg, registry_, &sink);
  ASSERT_EQ(sink.entries.size(), 2u);
  for (const auto& [robot, entries] : sink.entries) {
    for (std::size_t i = 0; i < entries.size(); ++i) EXPECT_EQ(entries[i].seq, i);
    EXPECT_EQ(entries.back().kind, fusion::StreamEntry::Kind::kEnd);
  }

  // The whole streams give the batch result, file for file.
  test::TempDir out;
  OutputWriter batch_out((out / "batch").string());
  fuseAndWrite(cfg, registry_, spec, uploads, batch_out);
  {
    FusionSession session(cfg, registry_, spec);
    for (const auto& [robot, entries] : sink.entries)
      for (const auto& e : entries) session.add(e);
    EXPECT_TRUE(session.allEnded());
    OutputWriter live_out((out / "stream").string());
    finishFusion(session, live_out);
    for (const char* f : {"trajectory_robot1.txt", "trajectory_robot2.txt", "graph_fused.g2o",
                          "map.ply", "map_robot2.ply", "keyframes_robot1.txt"})
      EXPECT_EQ(readFile((out / "batch" / f).string()), readFile((out / "stream" / f).string()))
          << f;
  }

  // As of the logs cut where the first link-node and the node it observes have been streamed:
  // the live map holds exactly the keyframes streamed up to there, each integrated once.
  std::map<int, std::size_t> cut;
  std::optional<fusion::LinkNode> first_link;
  for (const auto& [robot, entries] : sink.entries)
    for (std::size_t i = 0; i < entries.size() && cut.empty(); ++i)
      if (entries[i].kind == fusion::StreamEntry::Kind::kGraph && !entries[i].delta.links.empty()) {
        cut[robot] = i + 1;
        first_link = entries[i].delta.links.front();
      }
  ASSERT_TRUE(first_link);
  const int observed = first_link->observed.robot;
  for (std::size_t i = 0; i < sink.entries[observed].size() && !cut.count(observed); ++i) {
    const auto& e = sink.entries[observed][i];
    if (e.kind == fusion::StreamEntry::Kind::kGraph &&
        std::any_of(e.delta.nodes.begin(), e.delta.nodes.end(),
                    [&](const PoseNode& n) { return n.id == first_link->observed; }))
      cut[observed] = i + 1;
  }
  ASSERT_EQ(cut.size(), 2u);
  FusionSession session(cfg, registry_, spec);
  std::map<int, std::size_t> streamed;
  for (const auto& [robot, entries] : sink.entries)
    for (std::size_t i = 0; i < cut[robot]; ++i) {
      session.add(entries[i]);
      streamed[robot] += entries[i].kind == fusion::StreamEntry::Kind::kKeyframe;
    }
  EXPECT_FALSE(session.add(sink.entries[1].front())) << "a resent entry is ignored";
  fusion::StreamEntry gap = sink.entries[1][cut[1] + 1];
  EXPECT_THROW(session.add(gap), InputError);
  session.decode();
  ASSERT_TRUE(session.fuse(false));
  EXPECT_FALSE(session.fuse(false)) << "nothing changed: no second fusion";
  LiveFusionParams live;
  session.updateLiveMap(live);
  OutputWriter snap((out / "live").string());
  session.writeLiveOutputs(snap, 7);
  const nlohmann::json report =
      nlohmann::json::parse(readFile((out / "live" / "report.json").string()));
  EXPECT_EQ(report["version"], 7);
  ASSERT_EQ(report["robots"].size(), 2u);
  ASSERT_EQ(session.result().groups.size(), 1u) << "both cuts hold the link";
  std::size_t in_map = 0;
  for (const auto& r : report["robots"]) {
    const int id = r["id"];
    EXPECT_EQ(r["keyframes"].get<std::size_t>(), streamed[id]);
    EXPECT_EQ(r["keyframes_in_map"].get<std::size_t>(), streamed[id]) << r.dump();
    in_map += streamed[id];
  }
  EXPECT_EQ(report["map"]["keyframes"].get<std::size_t>(), in_map);
  EXPECT_LT(in_map, uploads[0].keyframes.size() + uploads[1].keyframes.size());
  EXPECT_TRUE(fs::is_regular_file(out / "live" / "map.ply"));

  // The rest of the streams, then the final fusion: the batch result, file for file, whatever
  // live rounds came before (it used to start from the last live round, so a distributed run,
  // whose rounds fall elsewhere, ended millimetres away from the embedded one).
  for (const auto& [robot, entries] : sink.entries)
    for (std::size_t i = cut[robot]; i < entries.size(); ++i) session.add(entries[i]);
  OutputWriter after_live((out / "after_live").string());
  finishFusion(session, after_live);
  for (const char* f : {"trajectory_robot1.txt", "trajectory_robot2.txt", "graph_fused.g2o"})
    EXPECT_EQ(readFile((out / "batch" / f).string()), readFile((out / "after_live" / f).string()))
        << f;
}

/// A keyframe of `robot` looking at a textured wall 1.5 m ahead (80x60).
fusion::StreamEntry wallKeyframe(int robot, std::uint64_t seq, std::int64_t index) {
  Keyframe kf;
  kf.robot_id = robot;
  kf.index = index;
  kf.frame.robot_id = robot;
  kf.frame.timestamp_s = static_cast<double>(index);
  kf.frame.intrinsics = Intrinsics{80.0, 80.0, 39.5, 29.5, 80, 60};
  kf.frame.depth = DepthImage(80, 60, 1.5f);
  kf.frame.color = ColorImage(80, 60);
  for (int v = 0; v < 60; ++v)
    for (int u = 0; u < 80; ++u)
      for (int c = 0; c < 3; ++c)
        kf.frame.color.at(u, v, c) = static_cast<std::uint8_t>(3 * u + v * c);
  fusion::StreamEntry e;
  e.robot = robot;
  e.seq = seq;
  e.keyframe = codec::encodeKeyframe(kf);
  return e;
}

Eigen::Isometry3d along(double x, double y = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, 0.0);
  return T;
}

/// Robot `robot`'s graph of keyframes 0..n-1 on a line 5 cm apart (node k at along(0.05 k)).
fusion::RobotMap lineGraph(int robot, int n) {
  fusion::RobotMap m;
  m.robot_id = robot;
  m.name = "robot" + std::to_string(robot);
  for (int i = 0; i < n; ++i) {
    m.graph.addNode({{robot, i}, along(0.05 * i), static_cast<double>(i), i == 0});
    if (i > 0) {
      PoseEdge e;
      e.from = {robot, i - 1};
      e.to = {robot, i};
      e.T_from_to = along(0.05);
      e.information = Matrix6d::Identity() * 1e4;
      m.graph.addEdge(e);
    }
    fusion::FramePose f;
    f.timestamp_s = static_cast<double>(i);
    f.keyframe = i;
    m.frames.push_back(f);
  }
  return m;
}

/// Two robots' logs built by hand: keyframes and the graph deltas of their maps as they change.
struct HandLogs {
  std::map<int, std::vector<fusion::StreamEntry>> log;  // what the robots streamed
  std::map<int, fusion::RobotMap> sent;                 // their maps as streamed
  void keyframe(int robot, std::int64_t index) {
    log[robot].push_back(wallKeyframe(robot, log[robot].size(), index));
  }
  void graph(int robot, const fusion::RobotMap& now) {
    fusion::StreamEntry e;
    e.robot = robot;
    e.seq = log[robot].size();
    e.kind = fusion::StreamEntry::Kind::kGraph;
    e.delta = fusion::diffMaps(sent[robot], now);
    sent[robot] = now;
    log[robot].push_back(e);
  }
  /// Round 1: three keyframes each; robot 1's keyframe 1 saw robot 2's keyframe 0.
  void firstRound() {
    fusion::RobotMap r1 = lineGraph(1, 3), r2 = lineGraph(2, 3);
    fusion::LinkNode link;
    link.observer = {1, 1};
    link.observed = {2, 0};
    link.T_observer_observed = along(0.0, 0.5);
    link.information = Matrix6d::Identity() * 1e4;
    r1.links.push_back(link);
    for (int r : {1, 2})
      for (int i = 0; i < 3; ++i) keyframe(r, i);
    graph(1, r1);
    graph(2, r2);
  }
};

TEST_F(MultiRobot, LiveSessionIntegratesEachKeyframeOnceAndReintegratesOnlyMovedOnes) {
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "s.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  HandLogs logs;
  auto& log = logs.log;
  FusionSession session(cfg, registry_, spec);
  std::map<int, std::size_t> fed;
  const auto feed = [&] {
    for (auto& [robot, entries] : log)
      for (; fed[robot] < entries.size(); ++fed[robot]) session.add(entries[fed[robot]]);
    session.decode();
    const bool fused = session.fuse(false);
    LiveFusionParams p;  // re-integration above 5 cm or 2 deg
    if (fused) session.updateLiveMap(p);
    return fused;
  };

  logs.firstRound();
  ASSERT_TRUE(feed());
  ASSERT_EQ(session.result().groups.size(), 1u);
  EXPECT_EQ(session.liveIntegrations(), 6u);
  EXPECT_EQ(session.regroupings(), 1u);
  EXPECT_EQ(session.warmFusions(), 0u);
  EXPECT_FALSE(feed()) << "nothing new: no fusion";

  // Round 2: a new keyframe of robot 2; only the new one is integrated, the fusion is warm and
  // the links are not decided again.
  logs.keyframe(2, 3);
  fusion::RobotMap r2 = lineGraph(2, 4);
  logs.graph(2, r2);
  ASSERT_TRUE(feed());
  EXPECT_EQ(session.liveIntegrations(), 7u) << "each keyframe integrated once";
  EXPECT_EQ(session.liveReintegrations(), 0u);
  EXPECT_EQ(session.regroupings(), 1u);
  EXPECT_EQ(session.warmFusions(), 1u);
  EXPECT_EQ(session.mapRebuilds(), 0u);
  for (const RobotLogStatus& st : session.status()) {
    EXPECT_EQ(st.keyframes_in_map, st.robot == 1 ? 3u : 4u);
    EXPECT_EQ(st.keyframes_behind, 0u);
  }

  // Round 3: robot 2's own optimization moves its keyframe 3 by 10 cm (its last edge changed):
  // that keyframe alone is taken out and integrated again.
  r2.graph.node({2, 3}).T_world_node = along(0.15, 0.1);
  r2.graph.mutableEdges().back().T_from_to = along(0.05, 0.1);
  logs.graph(2, r2);
  EXPECT_EQ(log[2].back().delta.nodes.size(), 1u);
  EXPECT_EQ(log[2].back().delta.removed_edges.size(), 1u);
  ASSERT_TRUE(feed());
  EXPECT_EQ(session.liveReintegrations(), 1u);
  EXPECT_EQ(session.liveIntegrations(), 8u);
  EXPECT_EQ(session.mapRebuilds(), 0u);

  // The live map equals the one a session fed everything at once builds from scratch.
  FusionSession scratch(cfg, registry_, spec);
  for (const auto& [robot, entries] : log)
    for (const auto& e : entries) scratch.add(e);
  scratch.decode();
  ASSERT_TRUE(scratch.fuse(false));
  scratch.updateLiveMap(LiveFusionParams{});
  for (const auto& [id, n] : scratch.result().graph.nodes())
    EXPECT_LT(
        (session.result().graph.node(id).T_world_node.translation() - n.T_world_node.translation())
            .norm(),
        1e-4)
        << id.str();
  const PointCloudRGB a = session.liveMap()->extractPointCloud();
  const PointCloudRGB b = scratch.liveMap()->extractPointCloud();
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 100u);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_LT((a.points[i] - b.points[i]).norm(), 1e-4f);
}

TEST_F(MultiRobot, ALiveRoundMapsItsNewKeyframesBeforeItMovesTheOldOnes) {
  // A live round takes a keyframe's latency once it is in the map: new keyframes are integrated
  // first (addToLiveMap), the ones the fusion moved are integrated again after (updateLiveMap).
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "s.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  HandLogs logs;
  FusionSession session(cfg, registry_, spec);
  std::map<int, std::size_t> fed;
  const auto add = [&] {
    for (auto& [robot, entries] : logs.log)
      for (; fed[robot] < entries.size(); ++fed[robot]) session.add(entries[fed[robot]]);
    session.decode();
    return session.fuse(false);
  };
  const LiveFusionParams p;
  logs.firstRound();
  logs.keyframe(2, 3);
  fusion::RobotMap r2 = lineGraph(2, 4);
  logs.graph(2, r2);
  ASSERT_TRUE(add());
  session.updateLiveMap(p);
  ASSERT_EQ(session.liveIntegrations(), 7u);

  // Robot 2's new keyframe 4, and its optimization moved keyframe 3 by 10 cm.
  logs.keyframe(2, 4);
  r2 = lineGraph(2, 5);
  r2.graph.node({2, 3}).T_world_node = along(0.15, 0.1);
  r2.graph.node({2, 4}).T_world_node = along(0.20, 0.1);
  r2.graph.mutableEdges()[2].T_from_to = along(0.05, 0.1);
  logs.graph(2, r2);
  ASSERT_TRUE(add());
  const std::uint64_t revision = session.mapRevision();
  session.addToLiveMap(p);
  EXPECT_TRUE(session.inMap({2, 4}));
  EXPECT_EQ(session.liveIntegrations(), 8u) << "the new keyframe alone";
  EXPECT_EQ(session.liveReintegrations(), 0u) << "keyframe 3 waits";
  EXPECT_GT(session.mapRevision(), revision);
  session.updateLiveMap(p);
  EXPECT_EQ(session.liveReintegrations(), 1u);
  EXPECT_EQ(session.liveIntegrations(), 9u);
  session.updateLiveMap(p);
  EXPECT_EQ(session.liveIntegrations(), 9u) << "nothing left to do";
}

TEST_F(MultiRobot, ALiveRoundReintegratesAtMostItsShareOfMovedKeyframes) {
  // A regrouping can move every keyframe of a robot; integrating them all again in one round held
  // up the next rounds' new keyframes (8-10 s of wall time in the kitchen at real time). A round
  // re-integrates at most max_moves of them; the next rounds do the rest, and the map ends the
  // same as when all are done at once.
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "s.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  HandLogs logs;
  FusionSession capped(cfg, registry_, spec), all(cfg, registry_, spec);
  std::map<int, std::size_t> fed;
  const auto add = [&] {
    bool fused = true;
    for (FusionSession* s : {&capped, &all}) {
      for (auto& [robot, entries] : logs.log)
        for (std::size_t i = fed[robot]; i < entries.size(); ++i) s->add(entries[i]);
      s->decode();
      fused = s->fuse(false) && fused;
    }
    for (auto& [robot, entries] : logs.log) fed[robot] = entries.size();
    return fused;
  };
  const LiveFusionParams p;
  logs.firstRound();
  logs.keyframe(2, 3);
  logs.graph(2, lineGraph(2, 4));
  ASSERT_TRUE(add());
  capped.updateLiveMap(p, 2);
  all.updateLiveMap(p);
  ASSERT_EQ(capped.liveIntegrations(), 7u) << "new keyframes are not capped";
  EXPECT_FALSE(capped.liveMovesPending());

  // Robot 2's optimization moves its keyframes 1, 2, 3 by 10, 20 and 30 cm.
  fusion::RobotMap r2 = lineGraph(2, 4);
  for (int i = 1; i < 4; ++i) {
    r2.graph.node({2, i}).T_world_node = along(0.05 * i, 0.1 * i);
    r2.graph.mutableEdges()[static_cast<std::size_t>(i - 1)].T_from_to = along(0.05, 0.1);
  }
  logs.graph(2, r2);
  ASSERT_TRUE(add());
  capped.updateLiveMap(p, 2);
  EXPECT_EQ(capped.liveReintegrations(), 2u);
  EXPECT_TRUE(capped.liveMovesPending());
  capped.updateLiveMap(p, 2);
  EXPECT_EQ(capped.liveReintegrations(), 3u);
  EXPECT_FALSE(capped.liveMovesPending());
  all.updateLiveMap(p);
  ASSERT_EQ(all.liveReintegrations(), 3u);
  const PointCloudRGB a = capped.liveMapCloud(), b = all.liveMapCloud();
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 0u);
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_LT((a.points[i] - b.points[i]).norm(), 1e-4f) << "point " << i;
}

TEST_F(MultiRobot, LiveRoundsGoOnWhileAVersionIsWrittenInTheBackground) {
  // Publishing (the map's points, the files, the folder swap) took 0.5-1 s of the server
  // thread's wall time per version at real time, and every keyframe queued meanwhile waited.
  // The server thread now takes a snapshot and a publisher thread writes it: held at its start,
  // the publisher must not hold up the rounds.
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "s.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  test::TempDir out;
  FusionSession session(cfg, registry_, spec);
  LiveFusionParams p;
  p.period_s = 0.0;
  p.publish_period_s = 0.0;      // every round publishes
  p.map_publish_period_s = 0.0;  // and its map file is always due
  LiveFusion live(session, p, out.path().string());
  HandLogs logs;
  std::map<int, std::size_t> fed;
  const auto feed = [&] {
    for (auto& [robot, entries] : logs.log)
      for (; fed[robot] < entries.size(); ++fed[robot]) live.onEntry(entries[fed[robot]]);
  };
  const auto report = [&] {
    return nlohmann::json::parse(readFile((out / "live" / "report.json").string()));
  };
  const auto inMap = [&](int robot) {
    for (const RobotLogStatus& s : live.status())
      if (s.robot == robot) return s.keyframes_in_map;
    return std::size_t{0};
  };
  logs.firstRound();
  feed();
  live.publishNow();  // written on the server thread (a request)
  ASSERT_EQ(report()["map"]["keyframes"], 6);

  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<int> held{0};
  live.setPublishGate([&] {
    ++held;
    released.wait();
  });
  logs.keyframe(2, 3);
  logs.graph(2, lineGraph(2, 4));
  feed();
  for (int i = 0; i < 6000 && held == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(held, 1) << "no version started in the background";
  // The publisher is held: the next keyframes still get into the map.
  logs.keyframe(2, 4);
  logs.graph(2, lineGraph(2, 5));
  feed();
  for (int i = 0; i < 6000 && inMap(2) < 5; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(inMap(2), 5u) << "a round waited for the publisher";
  EXPECT_EQ(held, 1) << "a second version started before the first was written";
  EXPECT_EQ(report()["map"]["keyframes"], 6) << "the held version is not in the folder yet";
  live.setPublishGate({});
  release.set_value();

  // Once the publisher is free, the version that waited for it is published by the rounds (no
  // new entry, no request), its changed map file written in the background.
  nlohmann::json r;
  for (int i = 0; i < 6000; ++i) {
    r = report();
    if (r["map"]["keyframes"] == 8) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(r["map"]["keyframes"], 8);
  EXPECT_EQ(r["map"]["file_version"], r["version"]);
  // The publisher counts the version once it is in place (version() then says it).
  for (int i = 0; i < 6000 && live.version() < r["version"].get<std::uint64_t>(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_GE(live.report()["map_writes_in_background"].get<int>(), 1);

  // A request after it: the folder holds all 8 keyframes, each version a whole folder.
  const std::uint64_t v = live.publishNow();
  r = report();
  EXPECT_EQ(r["version"], v);
  EXPECT_EQ(r["map"]["keyframes"], 8);
  EXPECT_EQ(live.report()["publish_latency_ms"]["count"], 8);
  for (const auto& e : fs::directory_iterator(out.path()))
    EXPECT_EQ(e.path().filename().string().find("live."), std::string::npos)
        << "staging folder left: " << e.path();
}

TEST_F(MultiRobot, ALiveSnapshotHoldsExactlyTheKeyframesStreamedSoFar) {
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "s.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  test::TempDir out;
  FusionSession session(cfg, registry_, spec);
  LiveFusionParams p;
  p.period_s = 0.0;
  p.publish_period_s = 1e6;  // only on request (and the first version)
  LiveFusion live(session, p, out.path().string());
  HandLogs logs;
  std::map<int, std::size_t> fed;
  const auto stream = [&] {
    for (auto& [robot, entries] : logs.log)
      for (; fed[robot] < entries.size(); ++fed[robot]) live.onEntry(entries[fed[robot]]);
    const std::uint64_t v = live.publishNow();
    const nlohmann::json r =
        nlohmann::json::parse(readFile((out / "live" / "report.json").string()));
    EXPECT_EQ(r["version"].get<std::uint64_t>(), v);
    std::map<int, nlohmann::json> robots;
    for (const auto& j : r["robots"]) robots[j["id"].get<int>()] = j;
    return std::make_pair(r, robots);
  };
  logs.firstRound();
  nlohmann::json r;
  std::map<int, nlohmann::json> robots;
  std::tie(r, robots) = stream();
  EXPECT_EQ(robots[1]["keyframes"], 3);
  EXPECT_EQ(robots[2]["keyframes_in_map"], 3);
  EXPECT_EQ(r["map"]["keyframes"], 6);
  EXPECT_TRUE(fs::is_regular_file(out / "live" / "map.ply"));

  // The live thread publishes its first version by itself, so the version asked for may hold
  // that version's map file (when its map already had all six keyframes) or write its own: the
  // counts below are taken from here (CI once saw the request return version 2 holding
  // version 1's file).
  const std::uint64_t first = r["map"]["file_version"];
  EXPECT_LE(first, r["version"].get<std::uint64_t>());
  const int writes = live.report()["map_writes"];
  EXPECT_GE(writes, 1);
  const auto inode = [&] { return fileInode(out / "live" / "map.ply"); };
  const ino_t first_inode = inode();

  // A keyframe without its graph yet: received, not in the map (behind by one). The map did not
  // change: the new version holds the same map file (linked, not written again).
  logs.keyframe(2, 3);
  std::tie(r, robots) = stream();
  EXPECT_EQ(robots[2]["keyframes"], 4);
  EXPECT_EQ(robots[2]["keyframes_in_map"], 3);
  EXPECT_EQ(robots[2]["keyframes_behind"], 1);
  EXPECT_EQ(r["map"]["keyframes"], 6);
  const std::uint64_t before = r["version"];
  EXPECT_GT(before, first);
  EXPECT_EQ(inode(), first_inode) << "unchanged map written again";
  EXPECT_EQ(r["map"]["file_version"], first);
  EXPECT_TRUE(r["map"]["file_reused"].get<bool>());
  EXPECT_EQ(live.report()["map_writes"], writes);

  // Its graph: the map changed, and a request writes it (map_publish_period_s not waited).
  logs.graph(2, lineGraph(2, 4));
  std::tie(r, robots) = stream();
  EXPECT_GT(r["version"].get<std::uint64_t>(), before);
  EXPECT_EQ(robots[2]["keyframes_in_map"], 4);
  EXPECT_EQ(robots[2]["keyframes_behind"], 0);
  EXPECT_EQ(r["map"]["keyframes"], 7);
  EXPECT_EQ(r["live"]["keyframes"], 7);
  EXPECT_NE(inode(), first_inode) << "changed map not written";
  EXPECT_EQ(r["map"]["file_version"], r["version"]);
  EXPECT_FALSE(r["map"]["file_reused"].get<bool>());
  EXPECT_EQ(live.report()["map_writes"], writes + 1);
  EXPECT_EQ(live.status().size(), 2u);
  live.finish();
  EXPECT_EQ(live.report()["keyframes_measured"], 7) << "every keyframe's latency measured";
}

TEST_F(MultiRobot, TheLiveMapFileIsWrittenOnItsOwnPeriod) {
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "s.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  test::TempDir out;
  FusionSession session(cfg, registry_, spec);
  LiveFusionParams p;
  p.period_s = 0.0;
  p.publish_period_s = 0.0;      // every round publishes
  p.map_publish_period_s = 1e6;  // the map only in the first version and on request
  LiveFusion live(session, p, out.path().string());
  HandLogs logs;
  std::map<int, std::size_t> fed;
  const auto feed = [&] {
    for (auto& [robot, entries] : logs.log)
      for (; fed[robot] < entries.size(); ++fed[robot]) live.onEntry(entries[fed[robot]]);
  };
  const auto report = [&] {
    return nlohmann::json::parse(readFile((out / "live" / "report.json").string()));
  };
  // Waits for a version made after everything fed so far was added to the map.
  const auto waitForKeyframesInMap = [&](int n) {
    for (int i = 0; i < 2000; ++i) {
      if (fs::exists(out / "live" / "report.json")) {
        const nlohmann::json j = report();
        if (j["map"]["keyframes"] == n) return j;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ADD_FAILURE() << "no version with " << n << " keyframes in the map";
    return report();
  };
  logs.firstRound();
  feed();
  nlohmann::json r = waitForKeyframesInMap(6);
  const std::uint64_t first = r["map"]["file_version"];
  EXPECT_GT(first, 0u);
  const ino_t first_inode = fileInode(out / "live" / "map.ply");

  // A changed map, published by the period: trajectories and report new, the map file not yet.
  logs.keyframe(2, 3);
  logs.graph(2, lineGraph(2, 4));
  feed();
  r = waitForKeyframesInMap(7);
  EXPECT_EQ(r["map"]["file_version"], first) << "map written before its period";
  EXPECT_EQ(fileInode(out / "live" / "map.ply"), first_inode);
  EXPECT_EQ(r["live"]["map_writes"], 1);

  // A request writes it.
  const std::uint64_t v = live.publishNow();
  r = report();
  EXPECT_EQ(r["map"]["file_version"], v);
  EXPECT_NE(fileInode(out / "live" / "map.ply"), first_inode);
  live.finish();
}

TEST_F(MultiRobot, FusionSessionRefusesGapsForeignEntriesAndEntriesAfterTheEnd) {
  const Config cfg = Config::fromString(splitPipeline("/nonexistent"), "x.yaml");
  FusionSession session(cfg, registry_, parsePipeline(cfg, registry_));
  fusion::StreamEntry e;
  e.robot = 1;
  e.kind = fusion::StreamEntry::Kind::kGraph;
  e.delta.nodes.push_back({{1, 0}, Eigen::Isometry3d::Identity(), 0.0, false});
  EXPECT_TRUE(session.add(e));
  EXPECT_FALSE(session.add(e)) << "resent";
  e.seq = 3;
  EXPECT_THROW(session.add(e), InputError) << "a gap";
  e.seq = 1;
  e.delta.nodes[0].id.robot = 2;
  EXPECT_THROW(session.add(e), InputError) << "robot 2's node in robot 1's log";
  e.delta.nodes.clear();
  e.delta.removed_edges = {0};
  EXPECT_THROW(session.add(e), InputError) << "removes an edge the graph does not hold";
  e.delta.removed_edges.clear();
  e.robot = 9;
  EXPECT_THROW(session.add(e), InputError) << "not a robot of the pipeline";
  fusion::StreamEntry end;
  end.robot = 2;
  end.kind = fusion::StreamEntry::Kind::kEnd;
  EXPECT_TRUE(session.add(end));
  end.seq = 1;
  end.kind = fusion::StreamEntry::Kind::kGraph;
  EXPECT_THROW(session.add(end), InputError) << "after the end";
  EXPECT_FALSE(session.allEnded());
}

/// A robot's whole log without running it: `n` keyframes 5 cm apart along x (every robot on the
/// same path), facing a wall 2 m ahead with bumps on it, its odometry exact.
fusion::RobotUpload syntheticUpload(int robot, int n) {
  fusion::RobotUpload u;
  u.map.robot_id = robot;
  u.map.name = "robot" + std::to_string(robot);
  for (int i = 0; i < n; ++i) {
    const double t = robot * 1000.0 + i;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.05 * i, 0.0, 0.0);
    u.map.graph.addNode({{robot, i}, T, t, i == 0});
    if (i > 0) {
      PoseEdge e;
      e.from = {robot, i - 1};
      e.to = {robot, i};
      e.T_from_to.translation() = Eigen::Vector3d(0.05, 0.0, 0.0);
      e.information = Matrix6d::Identity() * 1e4;
      u.map.graph.addEdge(e);
    }
    fusion::FramePose f;
    f.timestamp_s = t;
    f.keyframe = i;
    f.has_ground_truth = true;
    f.T_world_camera_gt = T;
    u.map.frames.push_back(f);
    Keyframe kf;
    kf.robot_id = robot;
    kf.index = i;
    kf.frame.robot_id = robot;
    kf.frame.timestamp_s = t;
    kf.frame.intrinsics = {60.0, 60.0, 39.5, 29.5, 80, 60};
    kf.frame.depth = DepthImage(80, 60);
    kf.frame.color = ColorImage(80, 60, 128);
    for (int v = 0; v < 60; ++v)
      for (int c = 0; c < 80; ++c) {
        const double x = (c - 39.5) / 60.0 * 2.0 + 0.05 * i;  // the wall point's world x
        kf.frame.depth.at(c, v) =
            static_cast<float>(2.0 - 0.1 * std::sin(6.0 * x) * std::cos(0.1 * v));
      }
    u.keyframes.push_back(codec::encodeKeyframe(kf));
  }
  return u;
}

TEST_F(MultiRobot, TheServerHoldsAFewDecodedKeyframesNotEveryRobotsEveryOne) {
  // Keyframes stay encoded on the server: the live map, the dense refinement, the carve and the
  // final maps decode one keyframe at a time (docs/scale.md, "Memory"). A step that kept every
  // keyframe decoded would hold 2 x 40 images here.
  std::string text = splitPipeline("/nonexistent");
  const std::string fusion = "  optimizer: {type: ceres}\n";
  text.replace(text.find(fusion, text.find("\nfusion:")), fusion.size(),
               fusion +
                   "  refiner: {type: fast_gicp, params: {voxel_m: 0.05, pixel_stride: 2}}\n"
                   "  carve: {body_min_m: [-0.2, -0.2, 0.02], body_max_m: [0.2, 0.2, 0.5], "
                   "camera_m: [0.0, 0.0, 0.3]}\n");
  const Config cfg = Config::fromString(text, "memory.yaml");
  const PipelineSpec spec = parsePipeline(cfg, registry_);
  FusionSession session(cfg, registry_, spec);
  constexpr int kKeyframes = 40;
  for (int r = 1; r <= 2; ++r) {
    fusion::RobotUpload u = syntheticUpload(r, kKeyframes);
    if (r == 1) {
      fusion::LinkNode l;
      l.observer = {1, 0};
      l.observed = {2, 0};
      l.information = Matrix6d::Identity() * 1e4;
      l.cue = "injected";
      l.timestamp_s = 1000.0;
      u.map.links.push_back(l);
    }
    session.addUpload(std::move(u));
  }
  // A live round first (its map rebuilt from every keyframe), then the final steps.
  session.decode();
  ASSERT_TRUE(session.fuse(false));
  session.updateLiveMap(LiveFusionParams{});
  ASSERT_NE(session.liveMap(), nullptr);
  EXPECT_EQ(session.liveIntegrations(), 2u * kKeyframes);
  test::TempDir out;
  OutputWriter writer(out.path().string());
  const FusionOutputs o = finishFusion(session, writer);
  ASSERT_TRUE(o.fusion.merged(1, 2));
  EXPECT_GT(o.fusion.refinement.keyframes, 0u);
  EXPECT_GT(o.report["map"]["points"].get<std::size_t>(), 1000u);
  EXPECT_EQ(o.report["map"]["carve"]["keyframes"].get<std::size_t>(), 2u * kKeyframes);
  const fusion::KeyframeStoreStats st = session.keyframeStats();
  EXPECT_EQ(st.keyframes, 2u * kKeyframes);
  EXPECT_GE(st.decodes + st.depth_decodes, 5u * kKeyframes) << "each step decoded them again";
  // The cache and one image per thread of a step (the maps: one per robot and the fused map).
  EXPECT_LE(st.decoded_peak, fusion::KeyframeStore::kDefaultCache + 4) << st.decoded_peak;
  EXPECT_EQ(o.report["server_keyframes"]["decoded_peak"].get<std::size_t>(), st.decoded_peak);
}

TEST_F(MultiRobot, RobotBodiesAreCarvedOnlyWhenThePipelineKnowsThem) {
  // The kitchen split is one camera cut in two, no robots: nothing to carve without a body.
  const std::string base = splitPipeline("/nonexistent");
  const auto withCarve = [&](const std::string& carve) {
    std::string text = base;
    text.replace(text.find("  fuser: {type: link_node}\n"), 27,
                 "  fuser: {type: link_node}\n  carve: " + carve + "\n");
    return Config::fromString(text, "c.yaml");
  };
  const Config none = Config::fromString(base, "n.yaml");
  EXPECT_TRUE(carveSetup(none, parsePipeline(none, registry_)).bodies.empty());
  const Config body = withCarve(
      "{body_min_m: [-0.2, -0.2, 0.02], body_max_m: [0.2, 0.2, 0.5], camera_m: [0.05, 0, 0.45], "
      "margin_m: 0.04}");
  const CarveSetup s = carveSetup(body, parsePipeline(body, registry_));
  ASSERT_EQ(s.bodies.size(), 2u);
  EXPECT_DOUBLE_EQ(s.params.margin_m, 0.04);
  EXPECT_NEAR(s.bodies.at(2).max_m.z(), 0.5, 1e-12);
  const Config off = withCarve(
      "{enabled: false, body_min_m: [-0.2, -0.2, 0.02], body_max_m: [0.2, 0.2, 0.5], "
      "camera_m: [0.05, 0, 0.45]}");
  EXPECT_TRUE(carveSetup(off, parsePipeline(off, registry_)).bodies.empty());
  for (const std::string& bad : {std::string("{margin: 0.1}"), std::string("{margin_m: -1}"),
                                 std::string("{body_min_m: [0, 0, 0]}")}) {
    const Config cfg = withCarve(bad);
    EXPECT_THROW(validateMultiRobot(cfg, registry_, parsePipeline(cfg, registry_)), ConfigError)
        << bad;
  }
}

TEST(SimulationCache, KeyFollowsTheRendererVersionSceneFramesAndOverrides) {
  // A rendering cached by an older renderer must not be reused (the renderer's images changed
  // between versions 1 and 2; the key used to be a fixed "v1" string).
  test::TempDir dir;
  const fs::path scene = dir / "scene.yaml";
  { std::ofstream(scene) << "seed: 1\n"; }
  SimulateSpec s;
  s.scene = scene.string();
  const std::string key = simulationCacheKey(s);
  EXPECT_EQ(key.size(), 16u);
  EXPECT_EQ(key, simulationCacheKey(s));
  EXPECT_NE(simulationCacheKey(s, 1), simulationCacheKey(s, 2));
#if MAPFUSE_HAVE_SIM
  EXPECT_NE(key, simulationCacheKey(s, 1));
#endif
  SimulateSpec frames = s;
  frames.frames = 10;
  EXPECT_NE(key, simulationCacheKey(frames));
  SimulateSpec sets = s;
  sets.sets = {"seed=2"};
  EXPECT_NE(key, simulationCacheKey(sets));
  { std::ofstream(scene) << "seed: 2\n"; }
  EXPECT_NE(key, simulationCacheKey(s));
}

}  // namespace
}  // namespace mapfuse
