// Loop closure of the keyframe graph: bag-of-words similarity, candidate selection, and a real
// revisit of 7-Scenes redkitchen (frames 950.. see the place of frames 240..270).
#include <gtest/gtest.h>

#include <random>

#include "keyframe_graph_fixtures.hpp"
#include "mapfuse/graph/keyframe_graph.hpp"
#include "mapfuse/graph/loop_closure.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {

using graph::AppearanceIndex;
using graph::findLoopCandidates;
using graph::LoopSearchParams;

/// A binary feature set of `n` random 32-byte descriptors (seeded).
FeatureSet randomBinaryFeatures(std::size_t n, unsigned seed) {
  FeatureSet f;
  f.extractor = "test";
  f.status = RegistrationStatus::kOk;
  f.kind = DescriptorKind::kBinary;
  f.descriptor_bytes = 32;
  std::mt19937 rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    f.points.emplace_back(0.f, 0.f, 1.f);
    f.pixels.emplace_back(0.f, 0.f);
    for (int b = 0; b < 32; ++b) f.descriptors.push_back(static_cast<std::uint8_t>(rng()));
  }
  return f;
}

/// The first `keep` descriptors of `f`, each with one bit flipped (a noisy re-observation).
FeatureSet reobserve(const FeatureSet& f, std::size_t keep) {
  FeatureSet g = f;
  g.points.resize(keep);
  g.pixels.resize(keep);
  g.descriptors.resize(keep * 32);
  for (std::size_t i = 0; i < keep; ++i) g.descriptors[i * 32 + i % 32] ^= 1u;
  return g;
}

TEST(Appearance, ReobservedPlaceScoresHigherThanANewOne) {
  AppearanceIndex index(64, 3, 1);
  const FeatureSet a = randomBinaryFeatures(400, 1), b = randomBinaryFeatures(400, 2);
  index.add(0, a);
  index.add(1, b);
  index.add(2, randomBinaryFeatures(400, 3));
  const graph::BowHistogram query = index.histogram(reobserve(a, 300));
  EXPECT_GT(index.similarity(query, 0), index.similarity(query, 1));
  EXPECT_GT(index.similarity(query, 0), 0.5);
  EXPECT_NEAR(index.similarity(0, 0), 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(index.similarity(0, 1), index.similarity(1, 0));
  EXPECT_EQ(index.similarity(query, 42), 0.0);  // unknown keyframe
  // Another descriptor kind gives an empty histogram, not a crash.
  FeatureSet floats = a;
  floats.kind = DescriptorKind::kFloat32;
  EXPECT_TRUE(index.histogram(floats).empty());
}

TEST(Appearance, VocabularyIsDeterministic) {
  const FeatureSet a = randomBinaryFeatures(300, 5);
  graph::BowVocabulary v1, v2;
  v1.train(a, 50, 3, 9);
  v2.train(a, 50, 3, 9);
  EXPECT_EQ(v1.quantize(a), v2.quantize(a));
  EXPECT_EQ(v1.size(), 50u);
  graph::BowVocabulary small;
  small.train(randomBinaryFeatures(10, 1), 50, 2, 1);
  EXPECT_EQ(small.size(), 10u);  // no more words than descriptors
}

TEST(LoopCandidates, NearOlderKeyframesBestAppearanceFirstAtMostK) {
  // Keyframes 0..9 along x, 0.2 m apart; the query (10) is back at x = 0.1.
  AppearanceIndex index(64, 2, 1);
  std::map<std::int64_t, Eigen::Isometry3d> poses;
  std::vector<FeatureSet> sets;
  for (int k = 0; k < 10; ++k) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation().x() = 0.2 * k;
    poses[k] = T;
    sets.push_back(randomBinaryFeatures(200, 100 + static_cast<unsigned>(k)));
    index.add(k, sets.back());
  }
  Eigen::Isometry3d Tq = Eigen::Isometry3d::Identity();
  Tq.translation().x() = 0.1;
  poses[10] = Tq;
  const FeatureSet query = reobserve(sets[1], 150);
  index.add(10, query);
  LoopSearchParams p;
  p.radius_m = 0.5;
  p.max_candidates = 2;
  p.skip_recent = 2;
  p.appearance_candidates = 0;
  auto c = findLoopCandidates(10, Tq, poses, index, *index.find(10), p);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].keyframe, 1);  // looks alike
  EXPECT_TRUE(c[0].near);
  EXPECT_LE(c[1].distance_m, 0.5);
  // Excluded keyframes and the N most recent ones are never candidates.
  c = findLoopCandidates(10, Tq, poses, index, *index.find(10), p, {1});
  for (const auto& x : c) EXPECT_NE(x.keyframe, 1);
  p.radius_m = 100.0;
  p.max_candidates = 20;
  c = findLoopCandidates(10, Tq, poses, index, *index.find(10), p);
  EXPECT_EQ(c.size(), 8u);  // 0..7: 8 and 9 are the two most recent
  // Far keyframes come in by appearance alone.
  p.radius_m = 0.01;
  p.max_candidates = 3;
  p.appearance_candidates = 1;
  p.min_appearance_similarity = 0.3;
  c = findLoopCandidates(10, Tq, poses, index, *index.find(10), p);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].keyframe, 1);
  EXPECT_FALSE(c[0].near);
}

TEST(LoopCandidates, ViewingDirectionMatters) {
  AppearanceIndex index(8, 1, 1);
  std::map<std::int64_t, Eigen::Isometry3d> poses;
  for (int k = 0; k < 4; ++k) poses[k] = Eigen::Isometry3d::Identity();
  poses[0].linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  LoopSearchParams p;
  p.skip_recent = 1;
  p.appearance_candidates = 0;
  p.max_angle_deg = 30.0;
  const auto c = findLoopCandidates(3, poses[3], poses, index, {}, p);
  ASSERT_EQ(c.size(), 1u);  // 0 looks the other way, 2 is the most recent
  EXPECT_EQ(c[0].keyframe, 1);
}

#if defined(MAPFUSE_GRAPH_TESTS_WITH_IO)
TEST(KeyframeGraphLoop, LostTrackingStartsASegmentAndARevisitIsRelocalised) {
  // Frames 100..160, then a jump to 840..860 (about 80 deg away: no overlap), then back to
  // 150..165. The jump is lost; after 3 lost frames a new segment starts (weak edge); the return
  // fails against the segment's keyframes and is relocalised against the old ones.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  auto frames = test::loadSevenScenesFrames(dir.string(), 100, 160);
  const std::size_t away = frames.size();
  for (const auto& range : {std::pair{840, 860}, std::pair{150, 165}}) {
    auto more = test::loadSevenScenesFrames(dir.string(), range.first, range.second);
    for (Frame& f : more) {  // keep the clock running forward
      f.sequence = 2000 + static_cast<std::int64_t>(frames.size());
      f.timestamp_s = f.sequence / 30.0;
      frames.push_back(std::move(f));
    }
  }
  const std::size_t back = away + 21;
  test::SlamStages stages;
  stages.builder = "{type: keyframe_graph, params: {new_segment_after_lost: 3}}";
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry, stages);
  std::vector<TrackResult> results;
  for (const Frame& f : frames) results.push_back(builder->addFrame(f));
  builder->finish();
  const SlamStats s = builder->stats();
  test::printStats(s);
  EXPECT_EQ(results[away].status, TrackResult::Status::kLost) << results[away].reason;
  EXPECT_EQ(s.lost, 2u);  // the third lost frame starts the segment
  EXPECT_GE(s.reasons.count("new segment after lost tracking"), 1u);
  EXPECT_EQ(s.tracked + s.lost, frames.size());
  ASSERT_EQ(results[back].status, TrackResult::Status::kRelocalised) << results[back].reason;
  EXPECT_GE(s.relocalisations, 1u);
  EXPECT_GE(s.tracking_failures, s.relocalisations + s.lost);

  // After the return, poses agree with the ground truth relative to frame 100 again, up to the
  // odometry drift over frames 100..160 (measured 5 cm / 2.5 deg: the refiners see about
  // 1 deg less rotation per 2 s than KinectFusion's ground truth on this sequence).
  const Trajectory est = builder->trajectory();
  const auto pose_of = [&](double t) {
    for (const auto& p : est)
      if (p.timestamp_s == t) return p.T_world_camera;
    ADD_FAILURE() << "no pose at " << t;
    return Eigen::Isometry3d::Identity();
  };
  const Eigen::Isometry3d T0_est = pose_of(frames[0].timestamp_s);
  for (std::size_t i = back; i < frames.size(); ++i) {
    const Eigen::Isometry3d gt =
        frames[0].T_world_camera_gt->inverse() * *frames[i].T_world_camera_gt;
    const Eigen::Isometry3d err =
        gt.inverse() * (T0_est.inverse() * pose_of(frames[i].timestamp_s));
    EXPECT_LT(err.translation().norm(), 0.08) << i;
    EXPECT_LT(rotationAngle(err) * 180.0 / M_PI, 3.5) << i;
  }
}

TEST(KeyframeGraphLoop, LoopsAreFoundAndVerifiedOnARealRevisit) {
  // A short back-and-forth: frames 0..60 then 60..0 backwards: new keyframes on the way back
  // see the old ones again and close loops.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  auto frames = test::loadSevenScenesFrames(dir.string(), 0, 90);
  for (int i = 89; i >= 0; --i) {
    Frame f = frames[static_cast<std::size_t>(i)];
    f.sequence = 1000 + (89 - i);
    f.timestamp_s = f.sequence / 30.0;
    frames.push_back(std::move(f));
  }
  PluginRegistry registry;
  auto builder = test::makeBuilder(registry);
  for (const Frame& f : frames) builder->addFrame(f);
  builder->finish();
  const SlamStats s = builder->stats();
  EXPECT_GE(s.loop_closures_proposed, s.loop_closures_accepted);
  EXPECT_GE(s.loop_closures_accepted, 3u);
  EXPECT_GE(s.optimizations, 1u);
  std::size_t loops = 0;
  for (const auto& e : builder->graph().edges()) loops += e.kind == EdgeKind::kLoopClosure;
  EXPECT_EQ(loops, s.loop_closures_accepted);
  // The way back ends where it started.
  const Trajectory est = builder->trajectory();
  const Eigen::Isometry3d err = est.front().T_world_camera.inverse() * est.back().T_world_camera;
  EXPECT_LT(err.translation().norm(), 0.02);
}
#endif

}  // namespace
}  // namespace mapfuse
