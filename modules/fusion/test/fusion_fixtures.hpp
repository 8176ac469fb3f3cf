#pragma once
// Synthetic multi-robot fixtures with known truth: robots drive in one world, each keeps its graph
// in its own frame (its first node at the identity), odometry and link-nodes are the true relative
// poses with seeded noise.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/fusion/fuser.hpp"
#include "mapfuse/graph/optimizer_ceres.hpp"

namespace mapfuse::fusion::test {

inline Eigen::Isometry3d pose(double x, double y, double z, double yaw_rad, double roll_rad = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

struct Noise {
  double translation_m = 0.0;
  double rotation_rad = 0.0;
};

inline Eigen::Isometry3d perturb(const Eigen::Isometry3d& T, const Noise& n, std::mt19937& rng) {
  // One draw per statement: the order in which a constructor's arguments are evaluated is
  // unspecified (GCC goes right to left, Clang left to right), so `Vector3d(g(rng), g(rng),
  // g(rng))` gives each compiler a different noise realisation from the same seed.
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Vector3d dt, dr;
  for (int i = 0; i < 3; ++i) dt[i] = g(rng);
  for (int i = 0; i < 3; ++i) dr[i] = g(rng);
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = expSO3(dr * n.rotation_rad);
  D.translation() = dt * n.translation_m;
  return T * D;
}

inline Matrix6d informationOf(const Noise& n) {
  Matrix6d I = Matrix6d::Zero();
  const double st = std::max(n.translation_m, 1e-3), sr = std::max(n.rotation_rad, 1e-4);
  I.diagonal() << 1 / (st * st), 1 / (st * st), 1 / (st * st), 1 / (sr * sr), 1 / (sr * sr),
      1 / (sr * sr);
  return I;
}

/// Ground truth of one robot: node-to-world poses in the world frame.
struct TruthRobot {
  int id = 1;
  std::vector<Eigen::Isometry3d> T_world_node;
};

/// A circle of `n` nodes of radius `radius_m` around `centre`, heading along the circle.
inline TruthRobot circleRobot(int id, int n, const Eigen::Vector3d& centre, double radius_m,
                              double phase_rad) {
  TruthRobot t;
  t.id = id;
  for (int i = 0; i < n; ++i) {
    const double a = phase_rad + 1.6 * M_PI * i / n;
    t.T_world_node.push_back(pose(centre.x() + radius_m * std::cos(a),
                                  centre.y() + radius_m * std::sin(a),
                                  centre.z() + 0.05 * std::sin(3 * a), a + M_PI / 2, 0.05 * a));
  }
  return t;
}

/// The robot's own map: poses dead-reckoned from noisy odometry in its own frame (first node at
/// the identity), odometry edges with the noise's information.
inline RobotMap robotMap(const TruthRobot& truth, const Noise& odometry, std::mt19937& rng) {
  RobotMap m;
  m.robot_id = truth.id;
  m.name = "robot" + std::to_string(truth.id);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < truth.T_world_node.size(); ++i) {
    Eigen::Isometry3d Z = Eigen::Isometry3d::Identity();
    if (i > 0) {
      Z = orthonormalized(
          perturb(truth.T_world_node[i - 1].inverse() * truth.T_world_node[i], odometry, rng));
      T = orthonormalized(T * Z);
    }
    PoseNode n;
    n.id = {truth.id, static_cast<std::int64_t>(i)};
    n.T_world_node = T;
    n.timestamp_s = static_cast<double>(i);
    m.graph.addNode(n);
    if (i > 0) {
      PoseEdge e;
      e.from = {truth.id, static_cast<std::int64_t>(i - 1)};
      e.to = n.id;
      e.T_from_to = Z;
      e.information = informationOf(odometry);
      m.graph.addEdge(e);
    }
  }
  return m;
}

/// A link-node from the truth: observer robot's node j sees observed robot's node k.
inline LinkNode trueLink(const TruthRobot& observer, std::int64_t j, const TruthRobot& observed,
                         std::int64_t k, const Noise& noise, std::mt19937& rng) {
  LinkNode l;
  l.observer = {observer.id, j};
  l.observed = {observed.id, k};
  l.T_observer_observed =
      orthonormalized(perturb(observer.T_world_node[static_cast<std::size_t>(j)].inverse() *
                                  observed.T_world_node[static_cast<std::size_t>(k)],
                              noise, rng));
  l.information = informationOf(noise);
  l.cue = "synthetic";
  return l;
}

/// Truth of a node in the frame of `reference`'s first node.
inline Eigen::Isometry3d truthInReference(const TruthRobot& reference, const TruthRobot& robot,
                                          std::size_t i) {
  return reference.T_world_node.front().inverse() * robot.T_world_node[i];
}

inline std::unique_ptr<graph::Optimizer> ceres(graph::InitMode init = graph::InitMode::kAuto) {
  graph::CeresOptimizerParams p;
  p.init = init;
  return std::make_unique<graph::CeresOptimizer>(p);
}

/// Largest translation (m) and rotation (deg) difference of the nodes two graphs share.
struct PoseDifference {
  double translation_m = 0.0;
  double rotation_deg = 0.0;
};
inline PoseDifference maxDifference(const PoseGraph& a, const PoseGraph& b) {
  PoseDifference d;
  for (const auto& [id, n] : a.nodes()) {
    if (!b.hasNode(id)) continue;
    const Eigen::Isometry3d E = n.T_world_node.inverse() * b.node(id).T_world_node;
    d.translation_m =
        std::max(d.translation_m,
                 (n.T_world_node.translation() - b.node(id).T_world_node.translation()).norm());
    d.rotation_deg = std::max(d.rotation_deg, rotationAngle(E) * 180.0 / M_PI);
  }
  return d;
}

}  // namespace mapfuse::fusion::test
