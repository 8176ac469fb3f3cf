#include "mapfuse/core/pose_graph.hpp"

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse {
namespace {

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

TEST(PoseGraph, NodesOfDifferentRobotsDoNotCollide) {
  PoseGraph g;
  g.addNode({{1, 0}, translation(0, 0, 0)});
  g.addNode({{2, 0}, translation(1, 0, 0)});
  EXPECT_EQ(g.nodeCount(), 2u);
  EXPECT_EQ(g.robots(), (std::vector<int>{1, 2}));
  EXPECT_NEAR(g.node({2, 0}).T_world_node.translation().x(), 1.0, 1e-12);
}

TEST(PoseGraph, RejectsInvalidPosesAndDanglingEdges) {
  PoseGraph g;
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.matrix()(0, 0) = std::nan("");
  EXPECT_THROW(g.addNode({{1, 0}, bad}), InputError);
  g.addNode({{1, 0}, translation(0, 0, 0)});
  PoseEdge e;
  e.from = {1, 0};
  e.to = {1, 1};
  EXPECT_THROW(g.addEdge(e), InputError);
  EXPECT_THROW(g.node({1, 5}), InputError);
}

TEST(PoseGraph, Chi2IsZeroForConsistentMeasurementsAndGrowsWithError) {
  PoseGraph g;
  g.addNode({{1, 0}, translation(0, 0, 0)});
  g.addNode({{1, 1}, translation(1, 0, 0)});
  PoseEdge e;
  e.from = {1, 0};
  e.to = {1, 1};
  e.T_from_to = translation(1, 0, 0);
  g.addEdge(e);
  EXPECT_NEAR(g.chi2(), 0.0, 1e-20);
  g.node({1, 1}).T_world_node = translation(1.1, 0, 0);
  EXPECT_NEAR(g.chi2(), 0.01, 1e-12);
}

TEST(PoseGraph, ConnectedComponentsSeparateUnlinkedRobots) {
  PoseGraph g;
  for (int r = 1; r <= 2; ++r)
    for (int i = 0; i < 3; ++i) g.addNode({{r, i}, translation(i, r, 0)});
  for (int r = 1; r <= 2; ++r)
    for (int i = 0; i + 1 < 3; ++i) {
      PoseEdge e;
      e.from = {r, i};
      e.to = {r, i + 1};
      e.T_from_to = translation(1, 0, 0);
      g.addEdge(e);
    }
  EXPECT_EQ(g.connectedComponents().size(), 2u);
  PoseEdge link;
  link.from = {1, 2};
  link.to = {2, 0};
  link.kind = EdgeKind::kLink;
  g.addEdge(link);
  ASSERT_EQ(g.connectedComponents().size(), 1u);
  EXPECT_EQ(g.connectedComponents()[0].size(), 6u);
}

TEST(PoseGraph, TransformNodesOfOneRobot) {
  PoseGraph g;
  g.addNode({{1, 0}, translation(0, 0, 0)});
  g.addNode({{2, 0}, translation(0, 0, 0)});
  g.transformNodes(translation(0, 0, 5), 2);
  EXPECT_NEAR(g.node({1, 0}).T_world_node.translation().z(), 0, 1e-12);
  EXPECT_NEAR(g.node({2, 0}).T_world_node.translation().z(), 5, 1e-12);
}

TEST(NodeId, OrdersByRobotThenIndexAndPrints) {
  EXPECT_LT((NodeId{1, 9}), (NodeId{2, 0}));
  EXPECT_LT((NodeId{1, 1}), (NodeId{1, 2}));
  EXPECT_EQ((NodeId{3, 42}).str(), "r3:42");
}

}  // namespace
}  // namespace mapfuse
