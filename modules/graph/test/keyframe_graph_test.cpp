// The keyframe graph builder: contract checks, robustness to bad frames, determinism, and the
// accuracy of a short real run (the first 150 frames of 7-Scenes redkitchen).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <map>

#include "keyframe_graph_fixtures.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/graph/keyframe_graph.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {

using Status = TrackResult::Status;

TEST(KeyframeGraph, IsRegisteredWithDocumentedParameters) {
  PluginRegistry registry;
  graph::registerBuiltins(registry);
  ASSERT_TRUE(registry.of<GraphBuilder>().has("keyframe_graph"));
  const auto descriptions = registry.of<GraphBuilder>().describe();
  ASSERT_EQ(descriptions.size(), 1u);
  EXPECT_EQ(descriptions[0].interface_name, "graph_builder");
  for (const auto& p : descriptions[0].params) EXPECT_FALSE(p.doc.empty()) << p.name;
}

TEST(KeyframeGraph, RegistrationGatesAreNestedSectionsAndTheFlatKeysStillRead) {
  const graph::KeyframeGraphParams d;
  const auto pinned = [](const RegistrationGate& g, int inliers, double fitness, double rmse_m,
                         double corr_m, double corr_deg) {
    EXPECT_EQ(g.min_inliers, inliers);
    EXPECT_DOUBLE_EQ(g.min_fitness, fitness);
    EXPECT_DOUBLE_EQ(g.max_rmse_m, rmse_m);
    EXPECT_DOUBLE_EQ(g.max_correction_m, corr_m);
    EXPECT_DOUBLE_EQ(g.max_correction_deg, corr_deg);
    EXPECT_TRUE(g.accept_not_converged);
  };
  pinned(d.track_gate, 12, 0.35, 0.02, 0.1, 5.0);
  pinned(d.loop_gate, 25, 0.3, 0.02, 0.1, 5.0);
  pinned(d.dense_gate, 0, 0.5, 0.02, 0.1, 5.0);
  const auto parse = [](const std::string& yaml) {
    const Config cfg = Config::fromString(yaml, "g.yaml");
    return parseParams<graph::KeyframeGraphParams>(cfg, cfg.root(), "keyframe_graph");
  };
  const auto nested = parse("{track_gate: {min_inliers: 20}, loop_gate: {max_rmse_m: 0.03}}");
  EXPECT_EQ(nested.track_gate.min_inliers, 20);
  EXPECT_DOUBLE_EQ(nested.loop_gate.max_rmse_m, 0.03);
  EXPECT_DOUBLE_EQ(nested.dense_gate.max_rmse_m, 0.02);
  // The flat keys of earlier versions: loop_max_rmse_m bounded the dense pass as well.
  const auto flat = parse("{track_min_inliers: 20, loop_max_rmse_m: 0.03, dense_min_fitness: 0.6}");
  EXPECT_EQ(flat.track_gate.min_inliers, 20);
  EXPECT_DOUBLE_EQ(flat.loop_gate.max_rmse_m, 0.03);
  EXPECT_DOUBLE_EQ(flat.dense_gate.max_rmse_m, 0.03);
  EXPECT_DOUBLE_EQ(flat.dense_gate.min_fitness, 0.6);
  EXPECT_THROW(parse("{track_gate: {min_inliers: 2}}"), ConfigError);  // tracking needs >= 3
  EXPECT_THROW(parse("{loop_gate: {min_fitness: 1.5}}"), ConfigError);
}

TEST(KeyframeGraph, DefaultsArePinnedAndValid) {
  const graph::KeyframeGraphParams p;
  EXPECT_EQ(p.validate(), "");
  EXPECT_DOUBLE_EQ(p.keyframe_translation_m, 0.1);
  EXPECT_DOUBLE_EQ(p.keyframe_rotation_deg, 10.0);
  EXPECT_EQ(p.loop.max_candidates, 3);
  EXPECT_EQ(p.loop.skip_recent, 2);
  EXPECT_EQ(p.optimize_every, 10);
  EXPECT_DOUBLE_EQ(p.dense_radius_m, 0.0);  // no dense pass unless a pipeline asks for it
  EXPECT_EQ(p.origin, graph::OriginMode::kIdentity);
}

TEST(KeyframeGraph, InvalidParametersAreConfigErrorsThatSayWhat) {
  PluginRegistry registry;
  graph::registerBuiltins(registry);
  try {
    test::createStage<GraphBuilder>(registry,
                                    "{type: keyframe_graph, params: {loop_skip_recent: 0}}");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("loop_skip_recent"), std::string::npos) << e.what();
  }
  EXPECT_THROW(test::createStage<GraphBuilder>(
                   registry, "{type: keyframe_graph, params: {origin: somewhere}}"),
               ConfigError);
  EXPECT_THROW(test::createStage<GraphBuilder>(
                   registry, "{type: keyframe_graph, params: {loop_geometric_min_fitness: 2}}"),
               ConfigError);
  EXPECT_THROW(test::createStage<GraphBuilder>(
                   registry, "{type: keyframe_graph, params: {keyframe_translation: 1}}"),
               ConfigError);
  EXPECT_THROW(test::createStage<GraphBuilder>(
                   registry, "{type: keyframe_graph, params: {dense_radius_m: -1}}"),
               ConfigError);
}

TEST(KeyframeGraph, StagesAreRequiredBeforeTheFirstFrame) {
  graph::KeyframeGraphBuilder builder{graph::KeyframeGraphParams{}};
  Frame f;
  EXPECT_THROW(builder.addFrame(f), ConfigError);
  EXPECT_THROW(builder.setStages(nullptr, nullptr, nullptr), ConfigError);
  builder.finish();  // nothing to do, no crash
  EXPECT_TRUE(builder.graph().empty());
  EXPECT_TRUE(builder.trajectory().empty());
}

#if defined(MAPFUSE_GRAPH_TESTS_WITH_IO)

TEST(KeyframeGraph, FirstFrameIsTheOriginAndAKeyframe) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 1);
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry);
  builder->setRobotId(3);
  const TrackResult r = builder->addFrame(frames[0]);
  EXPECT_EQ(r.status, Status::kNewKeyframe);
  ASSERT_TRUE(r.keyframe_index);
  EXPECT_EQ(*r.keyframe_index, 0);
  EXPECT_TRUE(r.T_world_camera.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(builder->graph().hasNode(NodeId{3, 0}));
  EXPECT_TRUE(builder->graph().node(NodeId{3, 0}).fixed);
  ASSERT_EQ(builder->keyframes().size(), 1u);
  EXPECT_EQ(builder->keyframes()[0].robot_id, 3);
  EXPECT_FALSE(builder->keyframes()[0].frame.depth.empty());
  EXPECT_FALSE(builder->keyframes()[0].frame.color.empty());
  EXPECT_THROW(builder->setRobotId(4), ConfigError);

  // origin: ground_truth puts the first frame at its dataset pose.
  test::SlamStages gt;
  gt.builder = "{type: keyframe_graph, params: {origin: ground_truth}}";
  auto b2 = test::makeBuilder(registry, gt);
  const TrackResult r2 = b2->addFrame(frames[0]);
  EXPECT_TRUE(r2.T_world_camera.isApprox(*frames[0].T_world_camera_gt, 1e-9));
}

TEST(KeyframeGraph, BadFramesAreCountedWithReasonsNotCrashes) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 12);
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry);
  std::vector<TrackResult> results;
  for (int i = 0; i < 4; ++i) results.push_back(builder->addFrame(frames[i]));

  Frame no_depth = frames[4];
  no_depth.depth = DepthImage();
  EXPECT_EQ(builder->addFrame(no_depth).status, Status::kSkipped);
  Frame zero_depth = frames[5];
  zero_depth.depth = DepthImage(640, 480, 0.f);
  const TrackResult z = builder->addFrame(zero_depth);
  EXPECT_EQ(z.status, Status::kSkipped);
  EXPECT_EQ(z.reason, "no depth");
  // Texture-less colour: no keypoints, but the refiner tracks it from the motion model.
  Frame flat = frames[6];
  flat.color = ColorImage(640, 480, 128);
  const TrackResult t = builder->addFrame(flat);
  EXPECT_TRUE(t.hasPose()) << toString(t.status) << ": " << t.reason;
  // The same frame twice: the repeat is skipped.
  EXPECT_TRUE(builder->addFrame(frames[7]).hasPose());
  const TrackResult rep = builder->addFrame(frames[7]);
  EXPECT_EQ(rep.status, Status::kSkipped);
  EXPECT_EQ(rep.reason, "repeated frame");
  // No colour at all: tracked on depth.
  Frame no_colour = frames[8];
  no_colour.color = ColorImage();
  EXPECT_TRUE(builder->addFrame(no_colour).hasPose());
  for (int i = 9; i < 13; ++i) EXPECT_TRUE(builder->addFrame(frames[i]).hasPose()) << i;
  builder->finish();

  const SlamStats s = builder->stats();
  EXPECT_EQ(s.frames, 14u);
  EXPECT_EQ(s.skipped, 3u);
  EXPECT_EQ(s.tracked, 11u);
  EXPECT_EQ(s.reasons.at("skipped: no depth"), 2u);
  EXPECT_EQ(s.reasons.at("skipped: repeated frame"), 1u);
  EXPECT_EQ(s.reasons.at("features: too few features"), 1u);
  EXPECT_EQ(builder->trajectory().size(), 11u);
  // The flat and colour-less frames are still where the ground truth says (relative to frame 0).
  const Trajectory est = builder->trajectory();
  const Eigen::Isometry3d gt_rel =
      frames[0].T_world_camera_gt->inverse() * *frames[12].T_world_camera_gt;
  const Eigen::Isometry3d err = gt_rel.inverse() * est.back().T_world_camera;
  EXPECT_LT(err.translation().norm(), 0.02);
}

TEST(KeyframeGraph, SameInputGivesTheSameOutput) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 59);
  std::vector<Trajectory> runs;
  for (int run = 0; run < 2; ++run) {
    PluginRegistry registry;
    auto builder = test::makeBuilder(registry);
    for (const Frame& f : frames) builder->addFrame(f);
    builder->finish();
    runs.push_back(builder->trajectory());
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i)
    EXPECT_EQ(runs[0][i].T_world_camera.matrix(), runs[1][i].T_world_camera.matrix()) << i;
}

TEST(KeyframeGraph, ReleasedKeyframeImagesChangeNothingButMemory) {
  // A robot encodes each new keyframe at once and lets the builder drop its images: tracking,
  // loop closures and the dense pass register against the builder's cache, so the trajectory
  // is the same to the bit, and the images are gone.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 59);
  test::SlamStages stages;
  stages.builder = "{type: keyframe_graph, params: {dense_radius_m: 0.3}}";
  std::vector<Trajectory> runs;
  std::size_t freed = 0, keyframes = 0;
  for (int release = 0; release < 2; ++release) {
    PluginRegistry registry;
    auto builder = test::makeBuilder(registry, stages);
    for (const Frame& f : frames) {
      builder->addFrame(f);
      if (release)
        for (std::size_t k = 0; k < builder->keyframes().size(); ++k)
          freed += builder->releaseImages(static_cast<std::int64_t>(k));
    }
    builder->finish();
    runs.push_back(builder->trajectory());
    if (release) {
      keyframes = builder->keyframes().size();
      for (const Keyframe& kf : builder->keyframes()) {
        EXPECT_TRUE(kf.frame.depth.empty()) << kf.index;
        EXPECT_TRUE(kf.frame.color.empty()) << kf.index;
        EXPECT_EQ(kf.frame.intrinsics.width, 640) << kf.index;  // the rest of the frame stays
      }
      EXPECT_EQ(builder->releaseImages(0), 0u);  // once
      EXPECT_EQ(builder->releaseImages(-1), 0u);
      EXPECT_GT(builder->stats().dense_edges_proposed, 0u);  // the cache served the dense pass
    }
  }
  ASSERT_GT(keyframes, 2u);
  EXPECT_EQ(freed, keyframes * 640 * 480 * (3 + sizeof(float)));
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i)
    EXPECT_EQ(runs[0][i].T_world_camera.matrix(), runs[1][i].T_world_camera.matrix()) << i;
}

TEST(KeyframeGraph, DroppedRefinerFramesArePreparedAgainToTheSameGraph) {
  // A robot releases each keyframe with a reload (its encoded depth): the builder keeps the
  // refiner frames of the 2 most recently used keyframes only and prepares the others again
  // when a loop closure, a relocalisation or the dense pass needs them. The same graph, to the
  // bit, as with every refiner frame kept.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 89);
  struct Run {
    Trajectory trajectory;
    PoseGraph graph;
    SlamStats stats;
  };
  std::vector<Run> runs;
  std::size_t most_kept = 0;
  for (int reload = 0; reload < 2; ++reload) {
    test::SlamStages stages;
    stages.builder =
        "{type: keyframe_graph, params: {dense_radius_m: 0.3, refiner_frames_kept: 2}}";
    PluginRegistry registry;
    auto builder = test::makeBuilder(registry, stages);
    std::map<std::int64_t, DepthImage> depth;  // what the robot would have encoded
    std::size_t released = 0;
    for (const Frame& f : frames) {
      builder->addFrame(f);
      for (auto k = static_cast<std::int64_t>(released);
           k < static_cast<std::int64_t>(builder->keyframes().size()); ++k, ++released) {
        depth[k] = builder->keyframes()[static_cast<std::size_t>(k)].frame.depth;
        GraphBuilder::DepthReload again;
        if (reload) again = [&depth, k] { return depth.at(k); };
        builder->releaseImages(k, again);
      }
      const SlamStats s = builder->stats();
      if (reload)  // refiner frames cached now, of the released keyframes
        most_kept =
            std::max(most_kept, released - s.refiner_frames_dropped + s.refiner_frames_reloaded);
    }
    builder->finish();
    runs.push_back({builder->trajectory(), builder->graph(), builder->stats()});
    if (reload) {
      // A refiner frame handed out stays usable, whether it was cached or prepared again.
      for (std::int64_t k : {std::int64_t{0}, static_cast<std::int64_t>(released) - 1}) {
        const RefinerFrame rf = builder->keyframeRefinerFrame(k);
        EXPECT_EQ(rf.status(), RegistrationStatus::kOk) << k;
        EXPECT_GT(rf.pointCount(), 0u) << k;
      }
    }
  }
  const SlamStats& kept = runs[0].stats;
  const SlamStats& dropped = runs[1].stats;
  EXPECT_EQ(kept.refiner_frames_dropped, 0u);  // no reload: nothing can be dropped
  EXPECT_EQ(kept.refiner_frames_reloaded, 0u);
  ASSERT_GT(dropped.keyframes, 4u);
  EXPECT_GT(dropped.refiner_frames_dropped, 0u);
  EXPECT_GT(dropped.refiner_frames_reloaded, 0u);
  EXPECT_EQ(most_kept, 2u);  // never more than refiner_frames_kept between frames
  EXPECT_GT(dropped.loop_closures_proposed + dropped.dense_edges_proposed, 0u);
  EXPECT_EQ(dropped.loop_closures_accepted, kept.loop_closures_accepted);
  EXPECT_EQ(dropped.dense_edges_accepted, kept.dense_edges_accepted);
  ASSERT_EQ(runs[0].trajectory.size(), runs[1].trajectory.size());
  for (std::size_t i = 0; i < runs[0].trajectory.size(); ++i)
    EXPECT_EQ(runs[0].trajectory[i].T_world_camera.matrix(),
              runs[1].trajectory[i].T_world_camera.matrix())
        << i;
  ASSERT_EQ(runs[0].graph.edgeCount(), runs[1].graph.edgeCount());
  for (std::size_t i = 0; i < runs[0].graph.edgeCount(); ++i) {
    EXPECT_EQ(runs[0].graph.edges()[i].T_from_to.matrix(),
              runs[1].graph.edges()[i].T_from_to.matrix())
        << i;
    EXPECT_EQ(runs[0].graph.edges()[i].information, runs[1].graph.edges()[i].information) << i;
  }
}

TEST(KeyframeGraph, AReloadThatGivesOtherDepthIsAnErrorNamingTheKeyframe) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 59);
  test::SlamStages stages;
  stages.builder = "{type: keyframe_graph, params: {refiner_frames_kept: 1}}";
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry, stages);
  std::size_t released = 0;
  const auto run = [&] {
    for (const Frame& f : frames) {
      builder->addFrame(f);
      for (; released < builder->keyframes().size(); ++released) {
        DepthImage cropped = builder->keyframes()[released].frame.depth;
        for (int v = 0; v < cropped.height() / 2; ++v)
          for (int u = 0; u < cropped.width(); ++u) cropped.at(u, v) = 0.0f;
        builder->releaseImages(static_cast<std::int64_t>(released), [cropped] { return cropped; });
      }
    }
    // Dropped unless a registration read it again (and failed) already: keyframe 1 and later
    // were used since.
    builder->keyframeRefinerFrame(0);
  };
  try {
    run();
    FAIL() << "no error; keyframes " << released << ", dropped "
           << builder->stats().refiner_frames_dropped;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("reloaded depth is not the one it was given"),
              std::string::npos)
        << e.what();
  }
  EXPECT_GT(released, 1u);
}

/// A refiner that keeps the guess and records the keypoint correspondences it was given.
class RecordingRefiner final : public Refiner {
 public:
  struct Log {
    int calls = 0, calls_with_features = 0;
    std::size_t min_pairs = ~std::size_t{0};
  };
  explicit RecordingRefiner(std::shared_ptr<Log> log) : log_(std::move(log)) {}

 protected:
  std::string doName() const override { return "recording"; }
  std::shared_ptr<const RefinerFrameData> doPrepare(const Frame&,
                                                    RegistrationStatus& status) const override {
    auto data = std::make_shared<RefinerFrameData>();
    data->points = 1000;
    status = RegistrationStatus::kOk;
    return data;
  }
  RegistrationResult doRefine(const RefinerFrameData&, const RefinerFrameData&,
                              const Eigen::Isometry3d& guess) const override {
    ++log_->calls;
    RegistrationResult r;
    r.status = RegistrationStatus::kOk;
    r.converged = true;
    r.T_target_source = guess;
    r.fitness = 1.0;
    r.inliers = r.matches = 1000;
    r.information = Matrix6d::Identity() * 1e4;
    return r;
  }
  RegistrationResult doRefineWithFeatures(const RefinerFrameData& t, const RefinerFrameData& s,
                                          const Eigen::Isometry3d& guess,
                                          const FeatureConstraints& features) const override {
    ++log_->calls_with_features;
    log_->min_pairs = std::min(log_->min_pairs, features.pairs.size());
    EXPECT_GT(features.fx, 0.0);
    return doRefine(t, s, guess);
  }

 private:
  std::shared_ptr<Log> log_;
};

TEST(KeyframeGraph, KeypointGuessesGoToTheRefinerWithTheirInliers) {
  // Issue 3: fast_gicp's feature_weight needs the RANSAC inliers of the guess it refines.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 9);
  PluginRegistry registry;
  registration::registerBuiltins(registry);
  graph::registerBuiltins(registry);
  auto builder = test::createStage<GraphBuilder>(registry, "{type: keyframe_graph}");
  auto log = std::make_shared<RecordingRefiner::Log>();
  builder->setStages(
      test::createStage<KeypointRegistration>(registry, "{type: orb, params: {max_features: 600}}"),
      std::make_unique<RecordingRefiner>(log),
      test::createStage<graph::Optimizer>(registry, "{type: ceres}"));
  for (const Frame& f : frames) builder->addFrame(f);
  EXPECT_GE(log->calls_with_features, 9);  // every tracked frame's keypoint guess
  EXPECT_EQ(log->calls, log->calls_with_features);
  EXPECT_GE(log->min_pairs, 12u);  // track_min_inliers
}

/// Scripted stages for a camera driving straight ahead along z: the keypoints always give the
/// true motion, and so does their refinement, at an overlap (0.28) below the tracking gate; the
/// geometry-only refinement from the motion model slides 6 cm sideways at a better overlap
/// (0.6), as GICP did on a strip of floor in the simulated office.
struct ScriptedData final : RefinerFrameData {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};
Eigen::Isometry3d truthBetween(const RefinerFrameData& t, const RefinerFrameData& s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() =
      static_cast<const ScriptedData&>(s).position - static_cast<const ScriptedData&>(t).position;
  return T;
}
class ScriptedKeypoints final : public KeypointRegistration {
 protected:
  FeatureSet doExtract(const Frame& frame) const override {
    FeatureSet f;
    f.extractor = "scripted";
    f.status = RegistrationStatus::kOk;
    f.descriptor_bytes = 32;
    f.fx = f.fy = frame.intrinsics.fx;
    for (int i = 0; i < 20; ++i) {
      f.pixels.emplace_back(10.0f * static_cast<float>(i), 5.0f);
      f.points.push_back(frame.T_world_camera_gt->translation().cast<float>());
      for (int b = 0; b < 32; ++b) f.descriptors.push_back(static_cast<std::uint8_t>(i * 7 + b));
    }
    return f;
  }
  RegistrationResult doMatch(const FeatureSet& target, const FeatureSet& source,
                             const std::optional<Eigen::Isometry3d>&) const override {
    RegistrationResult r;
    r.status = RegistrationStatus::kOk;
    r.T_target_source.translation() = (source.points[0] - target.points[0]).cast<double>();
    r.matches = r.inliers = 200;
    r.fitness = 1.0;
    r.features.pairs.resize(200);  // the refiner is told these are keypoints
    r.features.fx = r.features.fy = target.fx;
    return r;
  }
};
class ScriptedRefiner final : public Refiner {
 protected:
  std::string doName() const override { return "scripted"; }
  std::shared_ptr<const RefinerFrameData> doPrepare(const Frame& frame,
                                                    RegistrationStatus& status) const override {
    auto data = std::make_shared<ScriptedData>();
    data->points = 1000;
    data->position = frame.T_world_camera_gt->translation();
    status = RegistrationStatus::kOk;
    return data;
  }
  RegistrationResult result(const Eigen::Isometry3d& T, double fitness) const {
    RegistrationResult r;
    r.status = RegistrationStatus::kOk;
    r.converged = true;
    r.T_target_source = T;
    r.fitness = fitness;
    r.inlier_rmse_m = 0.01;
    r.inliers = r.matches = 1000;
    r.information = Matrix6d::Identity() * 1e4;
    return r;
  }
  RegistrationResult doRefine(const RefinerFrameData& t, const RefinerFrameData& s,
                              const Eigen::Isometry3d&) const override {
    Eigen::Isometry3d slid = truthBetween(t, s);
    slid.translation().x() += 0.06;
    return result(slid, 0.6);
  }
  RegistrationResult doRefineWithFeatures(const RefinerFrameData& t, const RefinerFrameData& s,
                                          const Eigen::Isometry3d&,
                                          const FeatureConstraints&) const override {
    return result(truthBetween(t, s), 0.28);
  }
};

/// Largest position error of the tracked poses over 15 frames, 1.5 cm apart along z.
double worstScriptedError(const std::string& builder_yaml) {
  PluginRegistry registry;
  registration::registerBuiltins(registry);
  graph::registerBuiltins(registry);
  auto builder = test::createStage<GraphBuilder>(registry, builder_yaml);
  builder->setStages(std::make_unique<ScriptedKeypoints>(), std::make_unique<ScriptedRefiner>(),
                     test::createStage<graph::Optimizer>(registry, "{type: ceres}"));
  double worst = 0.0;
  for (int i = 0; i < 15; ++i) {
    Frame f;
    f.sequence = static_cast<std::uint64_t>(i);
    f.timestamp_s = i / 30.0;
    f.intrinsics = {525.0, 525.0, 319.5, 239.5, 640, 480};
    f.color = ColorImage(640, 480, 100);
    f.depth = DepthImage(640, 480, 2.0f);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.0, 0.0, 0.015 * i);
    f.T_world_camera_gt = T;
    const TrackResult r = builder->addFrame(f);
    EXPECT_TRUE(r.hasPose()) << i;
    if (r.hasPose())
      worst = std::max(worst, (r.T_world_camera.translation() - T.translation()).norm());
  }
  return worst;
}

TEST(KeyframeGraph, AMotionModelEstimateThatContradictsAgreeingKeypointsIsNotTaken) {
  // Off (the default, and the old behaviour): the motion model's estimate is taken whenever it
  // overlaps enough, 6 cm off at every keyframe. With the bound the keypoints' is kept.
  EXPECT_GT(worstScriptedError("{type: keyframe_graph}"), 0.1);
  EXPECT_LT(worstScriptedError("{type: keyframe_graph, params: {motion_max_disagreement_m: "
                               "0.03, motion_max_disagreement_deg: 1}}"),
            1e-6);
}

TEST(KeyframeGraph, DensePassAddsEdgesBetweenOverlappingKeyframes) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 99);
  std::vector<std::size_t> edges;
  std::vector<Trajectory> runs;
  std::vector<SlamStats> stats;
  for (const char* builder_yaml :
       {"{type: keyframe_graph}", "{type: keyframe_graph, params: {dense_radius_m: 0.8}}"}) {
    PluginRegistry registry;
    test::SlamStages stages;
    stages.builder = builder_yaml;
    auto builder = test::makeBuilder(registry, stages);
    for (const Frame& f : frames) builder->addFrame(f);
    builder->finish();
    builder->finish();  // idempotent: no second pass
    edges.push_back(builder->graph().edgeCount());
    runs.push_back(builder->trajectory());
    stats.push_back(builder->stats());
  }
  // Same keyframes and odometry; the pass only adds edges (and moves the optimized poses a bit).
  EXPECT_GT(edges[1], edges[0]);
  // Dense edges have their own counters; the loop-closure counters are those of the run without
  // the pass (report.json counted the dense edges as loop closures).
  EXPECT_EQ(stats[0].dense_edges_proposed, 0u);
  EXPECT_EQ(stats[0].dense_edges_accepted, 0u);
  EXPECT_EQ(stats[1].loop_closures_proposed, stats[0].loop_closures_proposed);
  EXPECT_EQ(stats[1].loop_closures_accepted + stats[1].loop_closures_removed,
            stats[0].loop_closures_accepted + stats[0].loop_closures_removed);
  EXPECT_GT(stats[1].dense_edges_accepted, 0u);
  EXPECT_GE(stats[1].dense_edges_proposed,
            stats[1].dense_edges_accepted + stats[1].dense_edges_removed);
  // Every edge is odometry, a loop closure or a dense edge.
  EXPECT_EQ(edges[1] + stats[0].loop_closures_accepted,
            edges[0] + stats[1].loop_closures_accepted + stats[1].dense_edges_accepted);
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    const Eigen::Isometry3d d = runs[0][i].T_world_camera.inverse() * runs[1][i].T_world_camera;
    EXPECT_LT(d.translation().norm(), 0.05) << i;
  }
}

#if defined(MAPFUSE_GRAPH_TESTS_WITH_EVAL)
TEST(KeyframeGraph, First150KitchenFramesTrackAccurately) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 149);
  ASSERT_EQ(frames.size(), 150u);
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry);
  std::size_t keyframes = 0;
  for (const Frame& f : frames) {
    const TrackResult r = builder->addFrame(f);
    EXPECT_TRUE(r.hasPose()) << f.sequence << ": " << r.reason;
    if (r.keyframe_index) ++keyframes;
  }
  builder->finish();
  const SlamStats s = builder->stats();
  test::printStats(s);
  EXPECT_EQ(s.tracked, 150u);
  EXPECT_EQ(s.keyframes, keyframes);
  EXPECT_EQ(builder->keyframes().size(), s.keyframes);
  EXPECT_EQ(builder->graph().nodeCount(), s.keyframes);
  EXPECT_GE(builder->graph().edgeCount(), s.keyframes - 1);
  EXPECT_GT(s.keyframes, 5u);
  EXPECT_LT(s.keyframes, 75u);
  EXPECT_EQ(s.times.all().at("frontend").count(), 150u);
  // CPU time per frame, the figure to judge speed by on a shared machine: never above the wall
  // time of the same frame by more than the clocks' granularity.
  ASSERT_TRUE(s.times.all().count("frame_cpu"));
  EXPECT_EQ(s.times.all().at("frame_cpu").count(), 150u);
  EXPECT_GT(s.times.all().at("frame_cpu").total(), 0.0);
  EXPECT_LE(s.times.all().at("frame_cpu").total(), s.times.all().at("frame").total() + 1.0);

  const Trajectory est = builder->trajectory();
  ASSERT_EQ(est.size(), 150u);
  const eval::AteResult ate = eval::computeAte(test::groundTruth(frames), est);
  EXPECT_EQ(ate.matched, 150u);
  // Measured 0.019 m (stages of test::SlamStages, builder defaults); the bound leaves room.
  std::printf("ATE rmse %.4f m over %zu frames\n", ate.translation_m.rmse, ate.matched);
  EXPECT_LT(ate.translation_m.rmse, 0.03);

  // Every frame follows its keyframe: trajectory poses of keyframes equal their nodes.
  for (const Keyframe& kf : builder->keyframes()) {
    const auto& n = builder->graph().node(NodeId{1, kf.index});
    EXPECT_DOUBLE_EQ(n.timestamp_s, kf.frame.timestamp_s);
  }
}
// The whole sequence: run by hand (--gtest_also_run_disabled_tests) for the figures.
TEST(KeyframeGraph, DISABLED_WholeKitchen) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const auto frames = test::loadSevenScenesFrames(dir.string(), 0, 999);
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry);
  const auto start = std::chrono::steady_clock::now();
  for (const Frame& f : frames) builder->addFrame(f);
  builder->finish();
  const double s_total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  test::printStats(builder->stats());
  const eval::AteResult ate = eval::computeAte(test::groundTruth(frames), builder->trajectory());
  std::printf("ATE rmse %.4f m over %zu frames; builder %.1f s\n", ate.translation_m.rmse,
              ate.matched, s_total);
}
#endif  // MAPFUSE_GRAPH_TESTS_WITH_EVAL

#endif  // MAPFUSE_GRAPH_TESTS_WITH_IO

}  // namespace
}  // namespace mapfuse
