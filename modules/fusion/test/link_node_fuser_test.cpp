// The `link_node` fuser on synthetic robots with known truth: eq. 5 alignment, joint optimization,
// rejection of wrong link-nodes (pairwise, across a cycle of robots, by residual), and robots that
// never met staying apart.
#include <gtest/gtest.h>

#include "fusion_fixtures.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/fusion/builtins.hpp"
#include "mapfuse/fusion/link_node_fuser.hpp"

namespace mapfuse::fusion {
namespace {

using test::pose;

constexpr double kDeg = M_PI / 180.0;
// Fused poses against the truth: what odometry drift away from the links leaves (random walk of
// 24 steps of 4 mm and 0.05 deg, over circles of 2 m).
constexpr double kTruthTolM = 0.08, kTruthTolDeg = 1.0;
const test::Noise kOdometry{0.004, 0.05 * kDeg};
const test::Noise kLink{0.01, 0.3 * kDeg};
const test::Noise kExact{0.0, 0.0};

/// Three robots on overlapping circles in one world.
struct Scene {
  std::vector<test::TruthRobot> truth{test::circleRobot(1, 24, {0, 0, 0}, 2.0, 0.0),
                                      test::circleRobot(2, 24, {1.5, 0.5, 0.1}, 1.8, 1.0),
                                      test::circleRobot(3, 24, {0.5, 2.0, -0.1}, 2.2, 2.0)};
  std::vector<RobotMap> maps;
  std::mt19937 rng{7};

  Scene(int robots, const test::Noise& odometry) {
    for (int r = 0; r < robots; ++r) maps.push_back(test::robotMap(truth[r], odometry, rng));
  }
  /// A link found by robot `observer` (1-based ids).
  LinkNode& link(int observer, std::int64_t j, int observed, std::int64_t k,
                 const test::Noise& noise) {
    maps[observer - 1].links.push_back(
        test::trueLink(truth[observer - 1], j, truth[observed - 1], k, noise, rng));
    return maps[observer - 1].links.back();
  }
  /// The optimum of all robots' edges and links with every node started at its true pose in
  /// `reference`'s frame (its first node fixed): what a fuser that chains the frames right finds.
  PoseGraph optimumInTruthFrame(int reference) const {
    PoseGraph g;
    for (std::size_t r = 0; r < maps.size(); ++r)
      for (std::size_t i = 0; i < truth[r].T_world_node.size(); ++i)
        g.addNode({{truth[r].id, static_cast<std::int64_t>(i)},
                   test::truthInReference(truth[reference - 1], truth[r], i),
                   0.0,
                   truth[r].id == reference && i == 0});
    for (const auto& m : maps) {
      for (const PoseEdge& e : m.graph.edges()) g.addEdge(e);
      for (const LinkNode& l : m.links) g.addEdge(l.edge());
    }
    test::ceres(graph::InitMode::kOdometry)->optimize(g);
    return g;
  }
  /// Largest error of robot r's fused poses against the truth in `reference`'s frame.
  test::PoseDifference error(const FusionResult& f, int reference) const {
    PoseGraph truth_graph;
    for (const auto& t : truth)
      for (std::size_t i = 0; i < t.T_world_node.size(); ++i)
        truth_graph.addNode({{t.id, static_cast<std::int64_t>(i)},
                             test::truthInReference(truth[reference - 1], t, i),
                             0.0,
                             false});
    PoseGraph group_only;
    for (int r : f.groupOf(reference)->robots)
      for (const auto& [id, n] : f.graph.nodes())
        if (id.robot == r) group_only.addNode(n);
    return test::maxDifference(group_only, truth_graph);
  }
};

FusionResult fuse(const std::vector<RobotMap>& maps, LinkNodeFuserParams p = {},
                  graph::InitMode init = graph::InitMode::kAuto) {
  LinkNodeFuser fuser(p);
  fuser.setOptimizer(test::ceres(init));
  return fuser.fuse(maps);
}

std::size_t acceptedCount(const FusionResult& f) {
  std::size_t n = 0;
  for (const auto& d : f.links) n += d.accepted ? 1 : 0;
  return n;
}

const LinkDecision& decisionOf(const FusionResult& f, const NodeId& observer) {
  for (const auto& d : f.links)
    if (d.link.observer == observer) return d;
  throw std::runtime_error("no such link");
}

void expectPoseNear(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double t_m,
                    double r_deg) {
  EXPECT_LT((a.translation() - b.translation()).norm(), t_m);
  EXPECT_LT(rotationAngle(a.inverse() * b) / kDeg, r_deg);
}

TEST(LinkNodeFuser, Equation5LiterallyForOnePair) {
  // Paper eq. 1–5 with the matrices typed as printed: M from the link-node's coordinates in
  // graph 1, the corresponding node's coordinates in graph 2, node i of graph 2.
  auto R = [](double r, double p, double y) {
    Eigen::Matrix3d Rz, Rx, Ry;
    Rz << std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r), 0, 0, 0, 1;
    Rx << 1, 0, 0, 0, std::cos(p), -std::sin(p), 0, std::sin(p), std::cos(p);
    Ry << std::cos(y), 0, -std::sin(y), 0, 1, 0, std::sin(y), 0, std::cos(y);
    return Eigen::Matrix3d(Rz * Rx * Ry);
  };
  auto M = [&](double x, double y, double z, double r, double p, double yaw) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = R(r, p, yaw);
    m.topRightCorner<3, 1>() = Eigen::Vector3d(x, y, z);
    return m;
  };
  // Robot 1 (graph 1): link-node j = 3 at (x_l .. y_l); robot 2 (graph 2): corresponding node
  // k = 2 at (x_c .. y_c), node i = 5 at (x_i^2 .. y_i^2). Both graphs exact, one link.
  const Eigen::Matrix4d Ml = M(1.2, -0.4, 0.3, 0.5, 0.1, -0.2);
  const Eigen::Matrix4d Mc = M(0.7, 0.9, -0.1, -0.3, 0.05, 0.15);
  const Eigen::Matrix4d Mi2 = M(2.1, 0.2, 0.0, 0.8, -0.1, 0.3);
  const Eigen::Matrix4d Mi1 = Ml * Mc.inverse() * Mi2;  // eq. 5

  RobotMap r1, r2;
  r1.robot_id = 1;
  r2.robot_id = 2;
  const Eigen::Isometry3d T_1_j = pose(1.0, 0.0, 0.0, 0.3);
  for (int i = 0; i < 6; ++i) {
    r1.graph.addNode({{1, i}, pose(0.3 * i, 0.0, 0.0, 0.1 * i), 0.0, false});
    r2.graph.addNode({{2, i}, pose(0.0, 0.2 * i, 0.0, -0.1 * i), 0.0, false});
  }
  r1.graph.node({1, 3}).T_world_node = T_1_j;
  r2.graph.node({2, 2}).T_world_node = Eigen::Isometry3d(Mc);
  r2.graph.node({2, 5}).T_world_node = Eigen::Isometry3d(Mi2);
  for (auto* r : {&r1, &r2})
    for (int i = 1; i < 6; ++i) {
      PoseEdge e;
      e.from = {r->robot_id, i - 1};
      e.to = {r->robot_id, i};
      e.T_from_to = r->graph.node(e.from).T_world_node.inverse() * r->graph.node(e.to).T_world_node;
      r->graph.addEdge(e);
    }
  // The link-node's pose in graph 1 is T_1_j · T_j_k, so T_j_k = T_1_j⁻¹ · M_l.
  LinkNode l;
  l.observer = {1, 3};
  l.observed = {2, 2};
  l.T_observer_observed = T_1_j.inverse() * Eigen::Isometry3d(Ml);
  r1.links.push_back(l);

  // The helper in se3.hpp is eq. 5.
  EXPECT_TRUE(
      transformNodeToGraph1(Eigen::Isometry3d(Ml), Eigen::Isometry3d(Mc), Eigen::Isometry3d(Mi2))
          .matrix()
          .isApprox(Mi1, 1e-12));
  // The paper's own coordinates give the same M (eq. 1–3).
  PaperCoordinates c{1.2, -0.4, 0.3, 0.5, 0.1, -0.2};
  EXPECT_TRUE(poseFromPaperCoordinates(c).matrix().isApprox(Ml, 1e-12));

  const FusionResult f = fuse({r1, r2}, {}, graph::InitMode::kOdometry);
  ASSERT_TRUE(f.merged(1, 2));
  EXPECT_TRUE(f.graph.node({2, 5}).T_world_node.matrix().isApprox(Mi1, 1e-6));
  EXPECT_TRUE(f.graph.node({1, 3}).T_world_node.isApprox(T_1_j, 1e-9));
  // T_reference_robot maps robot 2's frame into robot 1's: M_l · M_c⁻¹.
  EXPECT_TRUE(f.groups.front().T_reference_robot.at(2).matrix().isApprox(Ml * Mc.inverse(), 1e-6));
  EXPECT_NE(decisionOf(f, {1, 3}).reason.find("unverified"), std::string::npos);
}

TEST(LinkNodeFuser, TwoRobotsMatchTheTruth) {
  Scene s(2, kOdometry);
  for (auto [j, k] : {std::pair{2, 5}, {9, 11}, {15, 14}, {21, 20}}) s.link(1, j, 2, k, kLink);
  s.link(2, 17, 1, 12, kLink);  // found by robot 2: the fuser orients it
  const FusionResult f = fuse(s.maps);
  EXPECT_EQ(f.order, (std::vector<int>{1, 2}));
  ASSERT_EQ(f.groups.size(), 1u);
  EXPECT_EQ(f.groups[0].robots, (std::vector<int>{1, 2}));
  EXPECT_EQ(acceptedCount(f), 5u);
  for (const auto& d : f.links)
    EXPECT_NE(d.reason.find("consistent with the other 4"), std::string::npos) << d.reason;
  EXPECT_TRUE(f.optimizer.usable) << f.optimizer.reason;
  EXPECT_EQ(f.optimizer.init, graph::InitMode::kChordal);
  const test::PoseDifference e = s.error(f, 1);
  EXPECT_LT(e.translation_m, kTruthTolM);
  EXPECT_LT(e.rotation_deg, kTruthTolDeg);
  // Robot 2's frame (its first node) in robot 1's frame.
  expectPoseNear(f.groups[0].T_reference_robot.at(2),
                 s.truth[0].T_world_node.front().inverse() * s.truth[1].T_world_node.front(),
                 kTruthTolM, kTruthTolDeg);
  EXPECT_TRUE(f.groups[0].T_reference_robot.at(1).isApprox(Eigen::Isometry3d::Identity(), 1e-9));
  for (const char* stage : {"merge", "reject", "optimize", "total"})
    EXPECT_EQ(f.times.all().count(stage), 1u) << stage;
  EXPECT_EQ(f.graph.nodeCount(), 48u);
  std::size_t link_edges = 0;
  for (const auto& e : f.graph.edges()) link_edges += e.kind == EdgeKind::kLink ? 1 : 0;
  EXPECT_EQ(link_edges, 5u);
}

/// The first `n` nodes of a robot's map (and the edges and links among them): the robot earlier.
RobotMap firstNodes(const RobotMap& m, std::int64_t n) {
  RobotMap out;
  out.robot_id = m.robot_id;
  out.name = m.name;
  for (const auto& [id, node] : m.graph.nodes())
    if (id.index < n) out.graph.addNode(node);
  for (const PoseEdge& e : m.graph.edges())
    if (out.graph.hasNode(e.from) && out.graph.hasNode(e.to)) out.graph.addEdge(e);
  for (const LinkNode& l : m.links)
    if (l.observer.index < n) out.links.push_back(l);
  return out;
}

TEST(LinkNodeFuser, WarmStartFromAnEarlierFusionReachesTheSameOptimum) {
  Scene s(2, kOdometry);
  for (auto [j, k] : {std::pair{2, 5}, {9, 11}, {15, 14}}) s.link(1, j, 2, k, kLink);
  s.link(2, 12, 1, 10, kLink);
  // Earlier: 18 nodes per robot (every link already found); now: all 24, the same links.
  std::vector<RobotMap> early;
  for (const auto& m : s.maps) early.push_back(firstNodes(m, 18));
  LinkNodeFuser fuser({});
  fuser.setOptimizer(test::ceres());
  const FusionResult before = fuser.fuse(early);
  ASSERT_EQ(before.groups.size(), 1u);
  EXPECT_TRUE(before.regrouped);
  EXPECT_FALSE(before.warm_started);

  const FusionResult cold = fuser.fuse(s.maps);
  FusionPrior prior;
  prior.previous = &before;
  prior.links_changed = false;
  const FusionResult warm = fuser.fuse(s.maps, prior);
  EXPECT_FALSE(warm.regrouped) << "the links did not change: the decisions stand";
  EXPECT_TRUE(warm.warm_started);
  EXPECT_EQ(warm.optimizer.init, graph::InitMode::kOdometry) << "no initialisation";
  EXPECT_TRUE(warm.optimizer.usable) << warm.optimizer.reason;
  EXPECT_EQ(acceptedCount(warm), acceptedCount(cold));
  EXPECT_EQ(warm.graph.nodeCount(), 48u);
  const test::PoseDifference d = test::maxDifference(warm.graph, cold.graph);
  EXPECT_LT(d.translation_m, 1e-3) << "the same optimum as from scratch";
  EXPECT_LT(d.rotation_deg, 0.02);
  EXPECT_LT(warm.optimizer.final_cost.chi2, cold.optimizer.final_cost.chi2 * 1.001 + 1e-9);
  expectPoseNear(warm.groups[0].T_reference_robot.at(2), cold.groups[0].T_reference_robot.at(2),
                 1e-3, 0.02);

  // A new link: decided again, still warm (the same group), still the same optimum.
  s.link(1, 21, 2, 20, kLink);
  const FusionResult cold2 = fuser.fuse(s.maps);
  prior.links_changed = true;
  const FusionResult warm2 = fuser.fuse(s.maps, prior);
  EXPECT_TRUE(warm2.regrouped);
  EXPECT_TRUE(warm2.warm_started);
  EXPECT_EQ(acceptedCount(warm2), 5u);
  EXPECT_LT(test::maxDifference(warm2.graph, cold2.graph).translation_m, 1e-3);
}

TEST(LinkNodeFuser, ARobotJoiningAGroupIsNotWarmStarted) {
  Scene s(2, kOdometry);
  const FusionResult apart = fuse(s.maps);  // no links: two groups
  ASSERT_EQ(apart.groups.size(), 2u);
  for (auto [j, k] : {std::pair{2, 5}, {9, 11}}) s.link(1, j, 2, k, kLink);
  LinkNodeFuser fuser({});
  fuser.setOptimizer(test::ceres());
  const FusionResult joined = fuser.fuse(s.maps, {&apart, true});
  ASSERT_EQ(joined.groups.size(), 1u);
  EXPECT_FALSE(joined.warm_started) << "robot 2 is placed by eq. 5, the optimizer initialises";
  EXPECT_EQ(joined.optimizer.init, graph::InitMode::kChordal);
  EXPECT_LT(test::maxDifference(joined.graph, fuse(s.maps).graph).translation_m, 1e-9);
}

TEST(LinkNodeFuser, ThreeRobotsChainedThroughTheSpanningTree) {
  Scene s(3, kOdometry);
  // Robot 2 found robot 1 and robot 3; robot 1 found nothing: robot 2 is the reference.
  for (auto [j, k] : {std::pair{3, 4}, {10, 12}, {18, 19}}) s.link(2, j, 1, k, kLink);
  for (auto [j, k] : {std::pair{5, 2}, {13, 11}, {20, 22}}) s.link(2, j, 3, k, kLink);
  const FusionResult f = fuse(s.maps);
  EXPECT_EQ(f.order, (std::vector<int>{2, 1, 3}));
  ASSERT_EQ(f.groups.size(), 1u);
  EXPECT_EQ(f.groups[0].robots, (std::vector<int>{2, 1, 3}));
  EXPECT_EQ(acceptedCount(f), 6u);
  // What the chaining must give: the optimum of the same edges with every robot already in the
  // reference frame (started at the truth), whatever the noise realisation. How far that optimum
  // is from the truth depends on the draw: over seeds 1-40 of this scene 0.026-0.084 m (mean
  // 0.047 m), 0.40-0.82 deg; seed 7 is the largest of them, hence the wider truth bound here.
  const PoseGraph oracle = s.optimumInTruthFrame(2);
  const test::PoseDifference vs_oracle = test::maxDifference(f.graph, oracle);
  EXPECT_LT(vs_oracle.translation_m, 1e-3);
  EXPECT_LT(vs_oracle.rotation_deg, 0.01);
  constexpr double kChainTruthTolM = 0.1;
  const test::PoseDifference e = s.error(f, 2);
  EXPECT_LT(e.translation_m, kChainTruthTolM);
  EXPECT_LT(e.rotation_deg, kTruthTolDeg);
  for (int r : {1, 3})
    expectPoseNear(f.groups[0].T_reference_robot.at(r),
                   s.truth[1].T_world_node.front().inverse() * s.truth[r - 1].T_world_node.front(),
                   kChainTruthTolM, kTruthTolDeg);
}

TEST(LinkNodeFuser, ThreeRobotsExactChainIsExactBeforeAndAfterOptimizing) {
  // Robot 3 is reached only through robot 2 (1–2, 2–3): eq. 5 chained along the tree.
  Scene s(3, kExact);
  s.link(1, 4, 2, 6, kExact);
  s.link(3, 9, 2, 15, kExact);
  const FusionResult f = fuse(s.maps, {}, graph::InitMode::kOdometry);
  ASSERT_EQ(f.groups.size(), 1u);
  EXPECT_EQ(f.order, (std::vector<int>{1, 3, 2}));
  EXPECT_EQ(f.groups[0].robots, (std::vector<int>{1, 2, 3}));
  const test::PoseDifference e = s.error(f, 1);
  EXPECT_LT(e.translation_m, 1e-6);
  EXPECT_LT(e.rotation_deg, 1e-4);
  EXPECT_LT(f.optimizer.final_cost.chi2, 1e-9);
}

TEST(LinkNodeFuser, WrongLinkAmongGoodOnesIsRejectedAndChangesNothing) {
  Scene s(2, kOdometry);
  for (auto [j, k] : {std::pair{2, 5}, {9, 11}, {15, 14}, {21, 20}, {6, 8}})
    s.link(1, j, 2, k, kLink);
  const FusionResult clean = fuse(s.maps);
  // The injected link: plausible nodes, transform off by 0.5 m and 10 degrees.
  LinkNode& bad = s.link(1, 12, 2, 12, kLink);
  bad.T_observer_observed = bad.T_observer_observed * pose(0.5, 0.0, 0.0, 10 * kDeg);
  bad.cue = "injected";
  const FusionResult f = fuse(s.maps);
  const LinkDecision& d = decisionOf(f, {1, 12});
  EXPECT_FALSE(d.accepted);
  EXPECT_NE(d.reason.find("inconsistent with 5 of 5 links of r1-r2"), std::string::npos)
      << d.reason;
  EXPECT_EQ(acceptedCount(f), 5u);
  const test::PoseDifference moved = test::maxDifference(clean.graph, f.graph);
  EXPECT_LT(moved.translation_m, 0.01);
  EXPECT_LT(moved.rotation_deg, 0.1);
}

TEST(LinkNodeFuser, RejectionStrategiesCompared) {
  // What each way of handling the injected link costs (docs/fusion.md): the consistency checks,
  // the residual post-check alone, Ceres' Cauchy loss alone, nothing.
  Scene s(2, kOdometry);
  for (auto [j, k] : {std::pair{2, 5}, {9, 11}, {15, 14}, {21, 20}, {6, 8}})
    s.link(1, j, 2, k, kLink);
  const FusionResult clean = fuse(s.maps);
  LinkNode& bad = s.link(1, 12, 2, 12, kLink);
  bad.T_observer_observed = bad.T_observer_observed * pose(0.5, 0.0, 0.0, 10 * kDeg);
  LinkNodeFuserParams off;
  off.consistency_translation_m = 100.0;
  off.consistency_rotation_deg = 180.0;
  off.cycle_check = false;
  off.post_check = LinkPostCheck::kNone;
  LinkNodeFuserParams residual_only = off;
  residual_only.post_check = LinkPostCheck::kResidual;
  graph::CeresOptimizerParams cauchy;
  cauchy.robust = graph::RobustLoss::kCauchy;
  auto run = [&](const LinkNodeFuserParams& p, const graph::CeresOptimizerParams& o) {
    LinkNodeFuser fuser(p);
    fuser.setOptimizer(std::make_unique<graph::CeresOptimizer>(o));
    return test::maxDifference(clean.graph, fuser.fuse(s.maps).graph);
  };
  const test::PoseDifference pcm = run({}, {}), res = run(residual_only, {}),
                             robust = run(off, cauchy), none = run(off, {});
  std::printf(
      "[ strategies ] moved by the wrong link: consistency %.4f m %.3f deg, residual "
      "post-check %.4f m %.3f deg, cauchy loss %.4f m %.3f deg, nothing %.4f m %.3f deg\n",
      pcm.translation_m, pcm.rotation_deg, res.translation_m, res.rotation_deg,
      robust.translation_m, robust.rotation_deg, none.translation_m, none.rotation_deg);
  EXPECT_LT(pcm.translation_m, 0.01);
  EXPECT_GT(none.translation_m, 0.05);  // the wrong link does matter when nothing rejects it
}

TEST(LinkNodeFuser, SingleWrongLinkRejectedByTheCycleThroughOtherRobots) {
  Scene s(3, kOdometry);
  for (auto [j, k] : {std::pair{3, 4}, {10, 12}, {18, 19}}) s.link(1, j, 2, k, kLink);
  for (auto [j, k] : {std::pair{5, 2}, {13, 11}, {20, 22}}) s.link(2, j, 3, k, kLink);
  const FusionResult clean = fuse(s.maps);
  LinkNode& bad = s.link(1, 7, 3, 9, kLink);
  bad.T_observer_observed = bad.T_observer_observed * pose(0.0, 0.6, 0.1, -15 * kDeg);
  const FusionResult f = fuse(s.maps);
  const LinkDecision& d = decisionOf(f, {1, 7});
  EXPECT_FALSE(d.accepted);
  EXPECT_NE(d.reason.find("r1-r3 disagrees with the chain r1-r2-r3"), std::string::npos)
      << d.reason;
  EXPECT_EQ(f.groups.size(), 1u);
  EXPECT_LT(test::maxDifference(clean.graph, f.graph).translation_m, 0.01);

  // A good single link between 1 and 3 is confirmed by the same chain.
  Scene g(3, kOdometry);
  for (auto [j, k] : {std::pair{3, 4}, {10, 12}, {18, 19}}) g.link(1, j, 2, k, kLink);
  for (auto [j, k] : {std::pair{5, 2}, {13, 11}, {20, 22}}) g.link(2, j, 3, k, kLink);
  g.link(1, 7, 3, 9, kLink);
  const FusionResult fg = fuse(g.maps);
  const LinkDecision& dg = decisionOf(fg, {1, 7});
  EXPECT_TRUE(dg.accepted);
  EXPECT_NE(dg.reason.find("agrees with the chain r1-r2-r3"), std::string::npos) << dg.reason;
}

TEST(LinkNodeFuser, ResidualPostCheckCatchesWhatTheCycleCheckWouldHave) {
  Scene s(3, kOdometry);
  for (auto [j, k] : {std::pair{3, 4}, {10, 12}, {18, 19}}) s.link(1, j, 2, k, kLink);
  for (auto [j, k] : {std::pair{5, 2}, {13, 11}, {20, 22}}) s.link(2, j, 3, k, kLink);
  LinkNode& bad = s.link(1, 7, 3, 9, kLink);
  bad.T_observer_observed = bad.T_observer_observed * pose(0.0, 0.6, 0.1, -15 * kDeg);
  LinkNodeFuserParams p;
  p.cycle_check = false;
  p.post_check = LinkPostCheck::kNone;
  EXPECT_TRUE(decisionOf(fuse(s.maps, p), {1, 7}).accepted);  // nothing catches it
  p.post_check = LinkPostCheck::kResidual;
  const FusionResult f = fuse(s.maps, p);
  const LinkDecision& d = decisionOf(f, {1, 7});
  EXPECT_FALSE(d.accepted);
  EXPECT_EQ(d.reason.rfind("residual after the joint optimization", 0), 0u) << d.reason;
  EXPECT_EQ(acceptedCount(f), 6u);
  EXPECT_LT(s.error(f, 1).translation_m, kTruthTolM);
}

TEST(LinkNodeFuser, OnlyDisagreeingLinksLeaveTheRobotsApart) {
  Scene s(2, kOdometry);
  s.link(1, 4, 2, 6, kLink);
  LinkNode& bad = s.link(1, 15, 2, 3, kLink);
  bad.T_observer_observed = bad.T_observer_observed * pose(1.0, 0.0, 0.0, 30 * kDeg);
  const FusionResult f = fuse(s.maps);
  EXPECT_EQ(acceptedCount(f), 0u);
  for (const auto& d : f.links)
    EXPECT_NE(d.reason.find("no two of the 2 links"), std::string::npos) << d.reason;
  ASSERT_EQ(f.groups.size(), 2u);
  EXPECT_FALSE(f.merged(1, 2));
}

/// Repeated structure: links robot `observer` (1-based) would measure if robot `observed` stood
/// where `alias` (a world motion) puts it. They agree with one another like true links and all
/// disagree with the truth by the same motion. Exact (no noise): the tighter set.
void addAliasedLinks(Scene& s, int observer, int observed,
                     const std::vector<std::pair<std::int64_t, std::int64_t>>& nodes,
                     const Eigen::Isometry3d& alias) {
  for (auto [j, k] : nodes) {
    LinkNode& l = s.link(observer, j, observed, k, kExact);
    l.T_observer_observed =
        orthonormalized(s.truth[observer - 1].T_world_node[static_cast<std::size_t>(j)].inverse() *
                        alias * s.truth[observed - 1].T_world_node[static_cast<std::size_t>(k)]);
    l.cue = "appearance";
  }
}

/// Robot 2 moved 1.4 m and 2 degrees in the world: the office's repeated furniture.
const Eigen::Isometry3d kAlias = pose(1.4, 0.3, 0.0, 2 * kDeg);

/// Two equally large sets of robot 1's links to robot 2 that disagree: four true ones (1 cm and
/// 0.3 deg of noise) and four aliased ones (exact, so the tighter set). Odometry exact.
Scene twoRobotsWithATie(const char* cue_of_one_true_link) {
  Scene s(2, kExact);
  for (auto [j, k] : {std::pair{14, 15}, {15, 16}, {16, 17}, {17, 18}})
    s.link(1, j, 2, k, kLink).cue = "appearance";
  s.maps[0].links[1].cue = cue_of_one_true_link;
  addAliasedLinks(s, 1, 2, {{2, 5}, {3, 6}, {4, 7}, {5, 8}}, kAlias);
  return s;
}

TEST(LinkNodeFuser, ATieBetweenDisagreeingSetsGoesToTheOneADetectionFound) {
  const Scene s = twoRobotsWithATie("detection");
  const FusionResult f = fuse(s.maps);
  ASSERT_TRUE(f.merged(1, 2));
  for (std::int64_t j : {14, 15, 16, 17}) {
    const LinkDecision& d = decisionOf(f, {1, j});
    EXPECT_TRUE(d.accepted) << j << ": " << d.reason;
    EXPECT_NE(d.reason.find("the only one with a link found at a detection"), std::string::npos)
        << d.reason;
  }
  for (std::int64_t j : {2, 3, 4, 5}) {
    const LinkDecision& d = decisionOf(f, {1, j});
    EXPECT_FALSE(d.accepted) << j;
    EXPECT_NE(d.reason.find("inconsistent with 4 of 4 links of r1-r2"), std::string::npos)
        << d.reason;
  }
  EXPECT_LT(s.error(f, 1).translation_m, kTruthTolM);
}

TEST(LinkNodeFuser, ATieBetweenDisagreeingSetsThatNothingDecidesKeepsTheRobotsApart) {
  // The same links, none from a detection: the tighter set is the aliased one, and tightness is
  // no evidence of which place the robots shared.
  const Scene s = twoRobotsWithATie("appearance");
  const FusionResult f = fuse(s.maps);
  EXPECT_FALSE(f.merged(1, 2));
  EXPECT_EQ(acceptedCount(f), 0u);
  for (const auto& d : f.links)
    EXPECT_NE(d.reason.find("2 equally large sets of 4 mutually consistent links of r1-r2 "
                            "disagree and neither a chain of robots nor a detection decides"),
              std::string::npos)
        << d.reason;
}

TEST(LinkNodeFuser, ATieBetweenSetsThatShareLinksKeepsTheTighterOne) {
  // Three true links and two that each agree with them but not with each other (0.1 m either
  // way, 0.2 m apart; no drift allowance): two sets of four, one place. The tighter stands.
  Scene s(2, kExact);
  for (auto [j, k] : {std::pair{2, 5}, {9, 11}, {15, 14}}) s.link(1, j, 2, k, kExact);
  for (auto [j, dx, dz] : {std::tuple{20, 0.1, 0.0}, {21, -0.1, 0.02}}) {
    LinkNode& l = s.link(1, j, 2, j, kExact);
    l.T_observer_observed = l.T_observer_observed * pose(dx, 0.0, dz, 0.0);
  }
  LinkNodeFuserParams p;
  p.consistency_translation_per_m = 0.0;
  p.consistency_rotation_deg_per_m = 0.0;
  p.post_check = LinkPostCheck::kNone;
  const FusionResult f = fuse(s.maps, p);
  ASSERT_TRUE(f.merged(1, 2));
  EXPECT_EQ(acceptedCount(f), 4u);
  EXPECT_TRUE(decisionOf(f, {1, 20}).accepted) << decisionOf(f, {1, 20}).reason;
  EXPECT_FALSE(decisionOf(f, {1, 21}).accepted);
  EXPECT_NE(decisionOf(f, {1, 20}).reason.find("sharing links with this one; kept the tighter"),
            std::string::npos)
      << decisionOf(f, {1, 20}).reason;
}

TEST(LinkNodeFuser, ATieIsDecidedByTheChainThroughTheOtherRobotsEvenWhenItIsTheStrongestPair) {
  // r1-r2 and r1-r3: three true links each. r2-r3: four true links and four aliased ones, a tie
  // and the pair with the most consistent links. Decided first, it would have put robot 3 where
  // the tighter, aliased set says and the true r1-r3 links would then disagree with that chain.
  Scene s(3, kExact);
  for (auto [j, k] : {std::pair{3, 4}, {10, 12}, {18, 19}}) s.link(1, j, 2, k, kLink);
  for (auto [j, k] : {std::pair{5, 2}, {13, 11}, {20, 22}}) s.link(1, j, 3, k, kLink);
  for (auto [j, k] : {std::pair{14, 15}, {15, 16}, {16, 17}, {17, 18}}) s.link(2, j, 3, k, kLink);
  addAliasedLinks(s, 2, 3, {{2, 5}, {3, 6}, {4, 7}, {5, 8}}, kAlias);
  const FusionResult f = fuse(s.maps);
  ASSERT_EQ(f.groups.size(), 1u);
  for (const auto& d : f.links) {
    const bool aliased = d.link.observer.robot == 2 && d.link.observer.index < 10;
    EXPECT_EQ(d.accepted, !aliased) << d.link.observer.str() << ": " << d.reason;
  }
  for (std::int64_t j : {14, 15, 16, 17})
    EXPECT_NE(decisionOf(f, {2, j}).reason.find("chosen by the chain r2-r1-r3 among 2 equally "
                                                "large sets"),
              std::string::npos)
        << decisionOf(f, {2, j}).reason;
  EXPECT_LT(s.error(f, 1).translation_m, kTruthTolM);
}

TEST(LinkNodeFuser, OfLinksThatAllDisagreeTheOnlyOneFromADetectionStands) {
  // The case above with the true link found at a detection: single links are sets of one, and
  // the same rule as for ties decides. With min_links_per_pair 2 it stays unmerged.
  Scene s(2, kOdometry);
  s.link(1, 4, 2, 6, kLink).cue = "detection";
  LinkNode& bad = s.link(1, 15, 2, 3, kLink);
  bad.T_observer_observed = bad.T_observer_observed * pose(1.0, 0.0, 0.0, 30 * kDeg);
  bad.cue = "appearance";
  const FusionResult f = fuse(s.maps);
  ASSERT_TRUE(f.merged(1, 2));
  EXPECT_TRUE(decisionOf(f, {1, 4}).accepted) << decisionOf(f, {1, 4}).reason;
  EXPECT_NE(decisionOf(f, {1, 4}).reason.find("found at a detection"), std::string::npos);
  EXPECT_FALSE(decisionOf(f, {1, 15}).accepted);
  // One link and the drift of both robots away from it (the wrong link is 1 m and 30 deg off).
  EXPECT_LT(s.error(f, 1).translation_m, 0.15);
  LinkNodeFuserParams two;
  two.min_links_per_pair = 2;
  EXPECT_FALSE(fuse(s.maps, two).merged(1, 2));
}

TEST(LinkNodeFuser, NoLinksNoMerge) {
  Scene s(3, kOdometry);
  const FusionResult f = fuse(s.maps);
  EXPECT_TRUE(f.links.empty());
  EXPECT_EQ(f.order, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(f.groups.size(), 3u);
  for (std::size_t g = 0; g < 3; ++g) {
    ASSERT_EQ(f.groups[g].robots.size(), 1u);
    const int r = f.groups[g].robots[0];
    EXPECT_TRUE(f.groups[g].T_reference_robot.at(r).isApprox(Eigen::Isometry3d::Identity(), 1e-9));
    // Each robot stays in its own frame: an odometry chain is already at its optimum.
    EXPECT_LT(test::maxDifference(s.maps[r - 1].graph, f.graph).translation_m, 1e-6);
  }
  for (int a = 1; a <= 3; ++a)
    for (int b = a + 1; b <= 3; ++b) EXPECT_FALSE(f.merged(a, b));
  const FusionResult none = fuse({});
  EXPECT_TRUE(none.groups.empty());
  EXPECT_TRUE(none.graph.empty());
}

TEST(LinkNodeFuser, RobotThatMetNoOneIsAGroupAloneAfterTheLargest) {
  Scene s(3, kOdometry);
  for (auto [j, k] : {std::pair{3, 4}, {10, 12}}) s.link(3, j, 2, k, kLink);
  const FusionResult f = fuse(s.maps);
  EXPECT_EQ(f.order, (std::vector<int>{3, 2, 1}));
  ASSERT_EQ(f.groups.size(), 2u);
  EXPECT_EQ(f.groups[0].robots, (std::vector<int>{3, 2}));
  EXPECT_EQ(f.groups[1].robots, (std::vector<int>{1}));
  EXPECT_LT(s.error(f, 3).translation_m, kTruthTolM);
  EXPECT_TRUE(f.graph.node({3, 0}).fixed);
  EXPECT_TRUE(f.graph.node({1, 0}).fixed);
  EXPECT_FALSE(f.graph.node({2, 0}).fixed);
}

TEST(LinkNodeFuser, MinLinksPerPairKeepsWeakPairsApart) {
  Scene s(2, kOdometry);
  s.link(1, 4, 2, 6, kLink);
  LinkNodeFuserParams p;
  p.min_links_per_pair = 2;
  const FusionResult f = fuse(s.maps, p);
  EXPECT_FALSE(f.merged(1, 2));
  EXPECT_NE(f.links[0].reason.find("min_links_per_pair is 2"), std::string::npos);
}

TEST(LinkNodeFuser, InputErrors) {
  Scene s(2, kOdometry);
  LinkNodeFuser fuser{LinkNodeFuserParams{}};
  EXPECT_THROW(fuser.fuse(s.maps), ConfigError);  // no optimizer
  fuser.setOptimizer(test::ceres());
  std::vector<RobotMap> twice{s.maps[0], s.maps[0]};
  EXPECT_THROW(fuser.fuse(twice), InputError);
  std::vector<RobotMap> missing = s.maps;
  LinkNode l;
  l.observer = {1, 3};
  l.observed = {2, 99};
  missing[0].links.push_back(l);
  EXPECT_THROW(fuser.fuse(missing), InputError);
  std::vector<RobotMap> foreign = s.maps;
  l.observer = {2, 3};
  l.observed = {1, 2};
  foreign[0].links.push_back(l);  // robot 1 reports a link robot 2 observed
  EXPECT_THROW(fuser.fuse(foreign), InputError);
  LinkNodeFuserParams bad;
  bad.min_links_per_pair = 0;
  EXPECT_NE(bad.validate(), "");
  EXPECT_THROW(LinkNodeFuser{bad}, ConfigError);
}

TEST(LinkNodeFuser, RegisteredWithItsDefaults) {
  PluginRegistry registry;
  registerBuiltins(registry);
  ASSERT_TRUE(registry.of<Fuser>().has("link_node"));
  auto fuser = registry.of<Fuser>().create("link_node");
  ASSERT_NE(fuser, nullptr);
  const LinkNodeFuserParams p;
  EXPECT_DOUBLE_EQ(p.consistency_translation_m, 0.15);
  EXPECT_DOUBLE_EQ(p.consistency_rotation_deg, 3.0);
  EXPECT_DOUBLE_EQ(p.consistency_translation_per_m, 0.05);
  EXPECT_DOUBLE_EQ(p.consistency_rotation_deg_per_m, 0.5);
  EXPECT_EQ(p.min_links_per_pair, 1);
  EXPECT_TRUE(p.cycle_check);
  EXPECT_EQ(p.post_check, LinkPostCheck::kResidual);
  EXPECT_TRUE(p.fix_reference_first_node);
  EXPECT_EQ(p.validate(), "");
}

}  // namespace
}  // namespace mapfuse::fusion
