// Pairwise link consistency (PCM) and the maximum clique, on small hand-made cases.
#include <gtest/gtest.h>

#include "fusion_fixtures.hpp"
#include "mapfuse/fusion/link_consistency.hpp"

namespace mapfuse::fusion {
namespace {

using test::pose;

std::vector<std::vector<bool>> adjacency(std::size_t n,
                                         const std::vector<std::pair<int, int>>& edges) {
  std::vector<std::vector<bool>> a(n, std::vector<bool>(n, false));
  for (auto [i, j] : edges) a[i][j] = a[j][i] = true;
  return a;
}

std::vector<std::vector<double>> zeros(std::size_t n) {
  return std::vector<std::vector<double>>(n, std::vector<double>(n, 0.0));
}

TEST(MaximumClique, FindsTheLargestSet) {
  // 0-1-2-3 a 4-clique, 4-5 a separate pair, 6 alone.
  const auto a = adjacency(7, {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}, {4, 5}, {3, 4}});
  const CliqueResult c = maximumClique(a, zeros(7));
  EXPECT_EQ(c.members, (std::vector<std::size_t>{0, 1, 2, 3}));
  EXPECT_FALSE(c.tie);
  EXPECT_TRUE(c.exact);
}

TEST(MaximumClique, BreaksTiesByCostAndSaysSo) {
  // Two triangles {0,1,2} and {3,4,5}; the second is tighter.
  const auto a = adjacency(6, {{0, 1}, {0, 2}, {1, 2}, {3, 4}, {3, 5}, {4, 5}});
  auto cost = zeros(6);
  cost[0][1] = cost[1][0] = 1.0;
  cost[3][4] = cost[4][3] = 0.1;
  const CliqueResult c = maximumClique(a, cost);
  EXPECT_EQ(c.members, (std::vector<std::size_t>{3, 4, 5}));
  EXPECT_TRUE(c.tie);
}

TEST(MaximumClique, ReturnsEveryTiedCliqueTightestFirst) {
  // Triangles {0,1,2}, {3,4,5} and {3,4,6} (5 and 6 disagree); {3,4,6} is the tightest.
  const auto a =
      adjacency(7, {{0, 1}, {0, 2}, {1, 2}, {3, 4}, {3, 5}, {4, 5}, {3, 6}, {4, 6}, {1, 3}});
  auto cost = zeros(7);
  cost[0][1] = cost[1][0] = 0.5;
  cost[3][5] = cost[5][3] = 0.2;
  cost[3][6] = cost[6][3] = 0.1;
  const CliqueResult c = maximumClique(a, cost);
  EXPECT_TRUE(c.tie);
  EXPECT_EQ(c.members, (std::vector<std::size_t>{3, 4, 6}));
  EXPECT_EQ(c.tied, (std::vector<std::vector<std::size_t>>{{3, 4, 6}, {3, 4, 5}, {0, 1, 2}}));
  // Smaller maximal cliques ({1, 3}) are not among them.
  EXPECT_EQ(maximumClique(adjacency(3, {{0, 1}, {1, 2}, {0, 2}}), zeros(3)).tied.size(), 1u);
}

TEST(CliqueHypotheses, CliquesThatShareALinkAreOneHypothesis) {
  // {3,4,6} and {3,4,5} share 3 and 4, {5,7} shares 5 with the second and {7,8} 7 with it;
  // {0,1,2} and {9,10} share nothing.
  const std::vector<std::vector<std::size_t>> cliques{{3, 4, 6}, {3, 4, 5}, {0, 1, 2},
                                                      {7, 8},    {9, 10},   {5, 7}};
  EXPECT_EQ(cliqueHypotheses(cliques),
            (std::vector<std::vector<std::size_t>>{{0, 1, 3, 5}, {2}, {4}}));
  EXPECT_TRUE(cliqueHypotheses({}).empty());
  EXPECT_EQ(cliqueHypotheses({{0}, {1}}), (std::vector<std::vector<std::size_t>>{{0}, {1}}));
}

TEST(MaximumClique, SingletonsAndEmpty) {
  EXPECT_TRUE(maximumClique({}, {}).members.empty());
  const CliqueResult c = maximumClique(adjacency(3, {}), zeros(3));
  EXPECT_EQ(c.members.size(), 1u);
  EXPECT_TRUE(c.tie);
}

TEST(MaximumClique, CompleteGraphOfFortyIsQuick) {
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < 40; ++i)
    for (int j = i + 1; j < 40; ++j)
      if ((i * 7 + j * 3) % 11 != 0 || i < 20) edges.emplace_back(i, j);
  const CliqueResult c = maximumClique(adjacency(40, edges), zeros(40));
  EXPECT_TRUE(c.exact);
  EXPECT_GE(c.members.size(), 20u);
  // A clique indeed.
  const auto a = adjacency(40, edges);
  for (std::size_t i : c.members)
    for (std::size_t j : c.members)
      if (i != j) {
        EXPECT_TRUE(a[i][j]);
      }
}

/// Two robots whose frames differ by T_A_B; every link is exact, one is shifted.
struct TwoRobots {
  PoseGraph ga, gb;
  Eigen::Isometry3d T_A_B = pose(2.0, -1.0, 0.3, 0.7);
  TwoRobots() {
    for (int i = 0; i < 10; ++i) {
      ga.addNode({{1, i}, pose(0.5 * i, 0.1 * i, 0.0, 0.05 * i), 0.0, false});
      gb.addNode({{2, i}, pose(0.3 * i, -0.2 * i, 0.0, -0.04 * i), 0.0, false});
    }
  }
  OrientedLink link(int j, int k, const Eigen::Isometry3d& error = Eigen::Isometry3d::Identity()) {
    OrientedLink l;
    l.node_a = {1, j};
    l.node_b = {2, k};
    // Truth: T_a_b = T_A_a⁻¹ · T_A_B · T_B_b.
    l.T_a_b =
        ga.node(l.node_a).T_world_node.inverse() * T_A_B * gb.node(l.node_b).T_world_node * error;
    return l;
  }
};

TEST(LinkConsistency, ExactLinksAgreeAndImplyTheRobotTransform) {
  TwoRobots s;
  const RobotOdometry a(&s.ga), b(&s.gb);
  const OrientedLink l1 = s.link(2, 3), l2 = s.link(8, 6);
  EXPECT_TRUE(impliedRobotTransform(l1, a, b).isApprox(s.T_A_B, 1e-9));
  const Discrepancy d = pairwiseDiscrepancy(l1, l2, a, b);
  EXPECT_NEAR(d.translation_m, 0.0, 1e-9);
  EXPECT_NEAR(d.rotation_deg, 0.0, 1e-6);
  // Travel: A moved 6 steps of ~0.51 m, B 3 steps of ~0.36 m.
  EXPECT_NEAR(d.travel_m, 6 * std::hypot(0.5, 0.1) + 3 * std::hypot(0.3, 0.2), 1e-9);
  const Discrepancy e = discrepancyToEstimate(l1, s.T_A_B, a, b);
  EXPECT_NEAR(e.translation_m, 0.0, 1e-9);
}

TEST(LinkConsistency, WrongLinkDisagreesByItsError) {
  TwoRobots s;
  const RobotOdometry a(&s.ga), b(&s.gb);
  const OrientedLink good = s.link(2, 3), bad = s.link(5, 5, pose(0.4, 0.0, 0.0, 0.0));
  const Discrepancy d = pairwiseDiscrepancy(good, bad, a, b);
  // E is expressed at good's B node; a pure translation error of 0.4 m stays 0.4 m up to the
  // rotation between the two B nodes.
  EXPECT_NEAR(d.translation_m, 0.4, 1e-9);
  ConsistencyThresholds th;
  EXPECT_FALSE(th.accepts(d));
  EXPECT_TRUE(th.accepts(pairwiseDiscrepancy(good, s.link(9, 0), a, b)));
}

TEST(LinkConsistency, OrientInvertsLinksFoundByTheOtherRobot) {
  LinkNode l;
  l.observer = {2, 4};
  l.observed = {1, 7};
  l.T_observer_observed = pose(1, 2, 3, 0.4);
  const OrientedLink o = orient(l, 1, 5);
  EXPECT_EQ(o.node_a, (NodeId{1, 7}));
  EXPECT_EQ(o.node_b, (NodeId{2, 4}));
  EXPECT_TRUE(o.T_a_b.isApprox(l.T_observer_observed.inverse()));
  EXPECT_EQ(o.source, 5u);
}

TEST(LinkConsistency, ThresholdsGrowWithTravel) {
  ConsistencyThresholds th;  // 0.15 m + 0.05 m/m, 3 deg + 0.5 deg/m
  EXPECT_TRUE(th.accepts({0.2, 1.0, 2.0}));
  EXPECT_FALSE(th.accepts({0.2, 1.0, 0.5}));
  EXPECT_FALSE(th.accepts({0.1, 4.5, 2.0}));
  EXPECT_TRUE(th.accepts({0.1, 4.5, 4.0}));
}

}  // namespace
}  // namespace mapfuse::fusion
