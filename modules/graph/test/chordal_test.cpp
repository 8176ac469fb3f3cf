// Chordal and spanning-tree initialisation on noise-free graphs recover the poses exactly.
#include <gtest/gtest.h>

#include "graph_fixtures.hpp"
#include "mapfuse/graph/chordal.hpp"
#include "mapfuse/graph/optimizer_init.hpp"
#include "mapfuse/graph/se_sync_objective.hpp"

namespace mapfuse::graph {
namespace {

TEST(Chordal, RecoversRotationsAndTranslationsOfANoiseFreeGraph) {
  test::SyntheticGraph s = test::makeSpiral(3, 16);
  // Start far from the truth: the chordal initialisation must not depend on the poses.
  test::jitterPoses(s.graph, 3.0, 2.0);
  ASSERT_GT(test::maxRotationError(s.graph, s.truth), 1.0);
  const ChordalResult r = initialiseChordal(s.graph);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_LT(test::maxRotationError(s.graph, s.truth), 1e-9);
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), 1e-9);
  EXPECT_LT(seSyncObjective(s.graph), 1e-15);
}

TEST(Chordal, KeepsFixedNodesAndUsesThemAsTheGauge) {
  test::SyntheticGraph s = test::makeSpiral(2, 12);
  // Fix node 5 (not the first one): everything is expressed relative to it.
  s.graph.node({1, 5}).fixed = true;
  const Eigen::Isometry3d T5 = s.graph.node({1, 5}).T_world_node;
  test::jitterPoses(s.graph, 1.0, 0.5);
  s.graph.node({1, 5}).T_world_node = T5;
  ASSERT_TRUE(initialiseChordal(s.graph).ok);
  EXPECT_TRUE(s.graph.node({1, 5}).T_world_node.isApprox(T5, 1e-12));
  EXPECT_LT(test::maxRotationError(s.graph, s.truth), 1e-9);
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), 1e-9);
}

TEST(Chordal, NoisyGraphGivesRotationsCloseToTheTruth) {
  test::SyntheticGraph s = test::makeSpiral(3, 16, 0.01, 0.01, 4);
  test::jitterPoses(s.graph, 2.0, 1.5);
  ASSERT_TRUE(initialiseChordal(s.graph).ok);
  EXPECT_LT(test::maxRotationError(s.graph, s.truth), 0.05);
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), 0.3);
}

TEST(Chordal, HandlesSeveralComponents) {
  test::SyntheticGraph a = test::makeSpiral(2, 8, 0, 0, 1, 1);
  test::SyntheticGraph b = test::makeSpiral(2, 8, 0, 0, 1, 2);
  std::mt19937 rng(2);
  b.graph.transformNodes(test::randomPose(rng, 5, 1));
  PoseGraph g = a.graph;
  g.merge(b.graph);
  const PoseGraph reference = g;
  test::jitterPoses(g, 1.0, 0.5);
  // Each component's first node is its anchor; jitterPoses moved b's first node, put it back.
  g.node({2, 0}).T_world_node = reference.node({2, 0}).T_world_node;
  ASSERT_TRUE(initialiseChordal(g).ok);
  for (const auto& [id, node] : reference.nodes())
    EXPECT_TRUE(g.node(id).T_world_node.isApprox(node.T_world_node, 1e-9)) << id.str();
}

TEST(SpanningTree, ComposesMeasurementsExactlyOnANoiseFreeGraph) {
  test::SyntheticGraph s = test::makeSpiral(3, 16);
  test::jitterPoses(s.graph, 3.0, 2.0);
  initialiseSpanningTree(s.graph);
  EXPECT_LT(test::maxRotationError(s.graph, s.truth), 1e-9);
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), 1e-9);
}

TEST(InitMode, DefaultIsChordalForLoopsAndSeveralRobotsOdometryForTrees) {
  test::SyntheticGraph s = test::makeSpiral(2, 8);
  EXPECT_EQ(defaultInitFor(s.graph), InitMode::kChordal);
  PoseGraph chain;
  for (const auto& [id, node] : s.graph.nodes()) chain.addNode(node);
  for (const auto& e : s.graph.edges())
    if (e.kind == EdgeKind::kOdometry) chain.addEdge(e);
  EXPECT_EQ(defaultInitFor(chain), InitMode::kOdometry);
  PoseGraph two = chain;
  two.merge(test::makeSpiral(1, 4, 0, 0, 1, 2).graph);
  PoseEdge link;
  link.from = {1, 0};
  link.to = {2, 0};
  link.kind = EdgeKind::kLink;
  two.addEdge(link);
  EXPECT_EQ(defaultInitFor(two), InitMode::kChordal);
}

TEST(SeSyncObjective, WeightsFollowTheInformationBlocks) {
  PoseEdge e;
  e.information.topLeftCorner<3, 3>() = Eigen::Vector3d(10, 20, 40).asDiagonal();
  e.information.bottomRightCorner<3, 3>() = 400 * Eigen::Matrix3d::Identity();
  const SeSyncWeights w = seSyncWeights(e);
  EXPECT_NEAR(w.tau, 3.0 / (0.1 + 0.05 + 0.025), 1e-12);
  EXPECT_NEAR(w.kappa, 3.0 / (2.0 * 3.0 / 400.0), 1e-9);
  // One edge, T_j off by a known translation: F = τ ‖Δt‖².
  const Eigen::Isometry3d Ti = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d Tj = Eigen::Isometry3d::Identity();
  Tj.translation() = Eigen::Vector3d(0.1, 0, 0);
  EXPECT_NEAR(seSyncEdgeTerm(e, w, Ti, Tj), w.tau * 0.01, 1e-12);
}

}  // namespace
}  // namespace mapfuse::graph
