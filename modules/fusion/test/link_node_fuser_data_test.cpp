// The `link_node` fuser on real multi-robot pose graphs (distributed-mapper's blocks world, one
// g2o file per robot, inter-robot edges in both robots' files): each robot's graph moved into its
// own frame, inter-robot edges as link-nodes of the robot with the smaller id; the fused result
// against the full graph optimized with the same optimizer.
#include <chrono>
#include <set>

#include <gtest/gtest.h>

#include "fusion_fixtures.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/fusion/link_node_fuser.hpp"
#include "mapfuse/io/g2o.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::fusion {
namespace {

/// The edge as a link-node found by `observer`'s robot: inverted (with its information carried
/// through the first-order Jacobian of the inversion) when the edge starts at the other robot.
LinkNode linkFrom(const PoseEdge& e, int observer) {
  LinkNode l;
  l.cue = "g2o";
  if (e.from.robot == observer) {
    l.observer = e.from;
    l.observed = e.to;
    l.T_observer_observed = e.T_from_to;
    l.information = e.information;
    return l;
  }
  l.observer = e.to;
  l.observed = e.from;
  l.T_observer_observed = e.T_from_to.inverse();
  // r' = J r with J = [[-R, -[t]x R], [0, -R]] for Z = (R, t) (error of the reversed edge).
  const Eigen::Matrix3d R = e.T_from_to.linear();
  Matrix6d J = Matrix6d::Zero();
  J.topLeftCorner<3, 3>() = -R;
  J.topRightCorner<3, 3>() = -skew(e.T_from_to.translation()) * R;
  J.bottomRightCorner<3, 3>() = -R;
  const Matrix6d Jinv = J.inverse();
  l.information = Jinv.transpose() * e.information * Jinv;
  return l;
}

/// One RobotMap per file: own nodes and edges, optimized, moved into the robot's frame (first node
/// at the identity), inter-robot edges as links of the lower robot id, each once.
std::vector<RobotMap> robotMaps(const std::filesystem::path& dir, int robots) {
  std::vector<RobotMap> maps;
  std::set<std::pair<NodeId, NodeId>> seen;
  for (int k = 0; k < robots; ++k) {
    io::G2oReadOptions opt;
    opt.ids = io::G2oIds::kSymbol;
    opt.drop_dangling_edges = true;
    io::G2oReadResult read =
        io::readG2oDetailed({(dir / (std::to_string(k) + ".g2o")).string()}, opt);
    RobotMap m;
    m.robot_id = k + 1;
    m.name = "robot" + std::to_string(m.robot_id);
    m.graph = read.graph;
    EXPECT_EQ(m.graph.robots(), std::vector<int>{m.robot_id});
    // A robot uploads its own optimized graph (the file holds the initial guess), in its frame.
    const graph::OptimizeResult own = test::ceres()->optimize(m.graph);
    EXPECT_TRUE(own.usable) << own.reason;
    m.graph.transformNodes(m.graph.nodes().begin()->second.T_world_node.inverse());
    for (const PoseEdge& e : read.dangling_edges) {
      const int lower = std::min(e.from.robot, e.to.robot);
      if (lower != m.robot_id) continue;  // the other robot reports it
      const LinkNode l = linkFrom(e, lower);
      if (seen.insert({l.observer, l.observed}).second) m.links.push_back(l);
    }
    maps.push_back(std::move(m));
  }
  return maps;
}

/// The blocks-world graphs are noisy: after each robot optimizes its own graph, two good links of
/// one pair still disagree by up to ~1.3 m and ~16 deg (the full graph's optimum moves the robots'
/// own poses by up to 0.4 m and 6 deg). The thresholds are set to that noise, not to RGB-D's.
LinkNodeFuserParams blocksWorldParams() {
  LinkNodeFuserParams p;
  p.consistency_translation_m = 1.0;
  p.consistency_rotation_deg = 15.0;
  p.residual_translation_m = 1.0;
  p.residual_rotation_deg = 15.0;
  return p;
}

class FuseData : public ::testing::TestWithParam<int> {};

TEST_P(FuseData, MatchesTheFullGraphOptimizedAlike) {
  const int robots = GetParam();
  MAPFUSE_REQUIRE_DATA(dir, "multirobot-posegraphs/" + std::to_string(robots) + "robots");
  const std::vector<RobotMap> maps = robotMaps(dir, robots);
  std::size_t links = 0;
  for (const auto& m : maps) links += m.links.size();
  EXPECT_EQ(links, robots == 2 ? 16u : 32u);  // a-b; a-b, a-c, b-d, c-d

  LinkNodeFuser fuser{blocksWorldParams()};
  fuser.setOptimizer(test::ceres());
  const auto t0 = std::chrono::steady_clock::now();
  const FusionResult f = fuser.fuse(maps);
  const double ms = msSince(t0);
  ASSERT_EQ(f.groups.size(), 1u);
  EXPECT_EQ(static_cast<int>(f.groups[0].robots.size()), robots);
  std::size_t accepted = 0;
  for (const auto& d : f.links) {
    accepted += d.accepted ? 1 : 0;
    EXPECT_TRUE(d.accepted) << d.link.observer.str() << " -> " << d.link.observed.str() << ": "
                            << d.reason;
  }
  EXPECT_TRUE(f.optimizer.usable) << f.optimizer.reason;
  if (robots == 4) {
    // a-b, a-c, b-d, c-d: the robots form a cycle; the weakest pair is checked against the chain.
    std::size_t by_chain = 0;
    for (const auto& d : f.links)
      by_chain += d.reason.find("agrees with the chain") != std::string::npos;
    EXPECT_EQ(by_chain, 8u);
    std::printf("[ fuse data ] cycle-checked: %s\n", f.links.back().reason.c_str());
  }

  io::G2oReadOptions plain;
  plain.ids = io::G2oIds::kPlain;  // fullGraph.g2o numbers the nodes 0..n-1 = the Symbol indices
  PoseGraph full = io::readG2o((dir / "fullGraph.g2o").string(), plain);
  const graph::OptimizeResult rf = test::ceres()->optimize(full);
  ASSERT_TRUE(rf.usable);
  EXPECT_LT(f.optimizer.final_cost.chi2, 1.05 * rf.final_cost.chi2);
  EXPECT_GT(f.optimizer.final_cost.chi2, 0.95 * rf.final_cost.chi2);
  // Relative to node a0 (the gauge of both), every pose agrees.
  const Eigen::Isometry3d T_0 = full.node({1, 0}).T_world_node;
  double worst_m = 0.0, worst_deg = 0.0;
  for (const auto& [id, n] : f.graph.nodes()) {
    const Eigen::Isometry3d expected = T_0.inverse() * full.node({1, id.index}).T_world_node;
    worst_m = std::max(worst_m, (n.T_world_node.translation() - expected.translation()).norm());
    worst_deg =
        std::max(worst_deg, rotationAngle(n.T_world_node.inverse() * expected) * 180 / M_PI);
  }
  EXPECT_LT(worst_m, 0.02);
  EXPECT_LT(worst_deg, 0.2);
  std::printf(
      "[ fuse data ] %d robots: %zu nodes, %zu/%zu links accepted, chi2 %.4f (full graph "
      "%.4f), worst pose %.4f m %.3f deg, fuse %.1f ms (reject %.2f, merge %.2f, optimize "
      "%.1f)\n",
      robots, f.graph.nodeCount(), accepted, f.links.size(), f.optimizer.final_cost.chi2,
      rf.final_cost.chi2, worst_m, worst_deg, ms, f.times.all().at("reject").total(),
      f.times.all().at("merge").total(), f.times.all().at("optimize").total());
}

TEST_P(FuseData, InjectedWrongLinkIsRejected) {
  const int robots = GetParam();
  MAPFUSE_REQUIRE_DATA(dir, "multirobot-posegraphs/" + std::to_string(robots) + "robots");
  std::vector<RobotMap> maps = robotMaps(dir, robots);
  LinkNodeFuser fuser{blocksWorldParams()};
  fuser.setOptimizer(test::ceres());
  const FusionResult clean = fuser.fuse(maps);
  LinkNode bad = maps[0].links.front();
  bad.observed.index = maps[1].graph.nodes().rbegin()->first.index;  // a wrong node of robot 2
  bad.cue = "injected";
  maps[0].links.push_back(bad);
  const FusionResult f = fuser.fuse(maps);
  ASSERT_EQ(f.links.size(), clean.links.size() + 1);
  for (const auto& d : f.links) {
    const bool injected = d.link.cue == "injected";
    EXPECT_EQ(d.accepted, !injected) << d.reason;
    if (injected) std::printf("[ fuse data ] injected link: %s\n", d.reason.c_str());
  }
  const test::PoseDifference moved = test::maxDifference(clean.graph, f.graph);
  EXPECT_LT(moved.translation_m, 0.01);
}

INSTANTIATE_TEST_SUITE_P(MultiRobot, FuseData, ::testing::Values(2, 4));

}  // namespace
}  // namespace mapfuse::fusion
