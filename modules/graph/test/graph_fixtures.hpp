#pragma once
// Synthetic pose graphs for the optimizer tests: a robot walking a square spiral (so there are
// loops between passes), odometry edges i -> i+1, loop closures between nodes of successive laps.
#include <random>

#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::graph::test {

inline Eigen::Isometry3d randomPose(std::mt19937& rng, double t_sigma, double r_sigma) {
  std::normal_distribution<double> n(0.0, 1.0);
  // Braces, not parentheses: a braced list is evaluated left to right, function arguments in an
  // unspecified order (GCC right to left, Clang left to right), which made the graphs differ.
  const Eigen::Vector3d t{n(rng) * t_sigma, n(rng) * t_sigma, n(rng) * t_sigma};
  const Eigen::Vector3d phi{n(rng) * r_sigma, n(rng) * r_sigma, n(rng) * r_sigma};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = expSO3(phi);
  T.translation() = t;
  return T;
}

struct SyntheticGraph {
  PoseGraph graph;                       ///< poses = ground truth, measurements as asked
  std::vector<Eigen::Isometry3d> truth;  ///< by node index
};

/// `laps` laps of `per_lap` nodes around a square of side 4 m, rising 0.5 m per lap, yawing and
/// rolling a little. Measurements are exact when noise is 0. Nodes get `robot`.
inline SyntheticGraph makeSpiral(int laps = 3, int per_lap = 16, double t_noise = 0.0,
                                 double r_noise = 0.0, unsigned seed = 1, int robot = 1) {
  SyntheticGraph s;
  std::mt19937 rng(seed);
  const int n = laps * per_lap;
  for (int k = 0; k < n; ++k) {
    const double u = 2.0 * M_PI * k / per_lap;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(4.0 * std::cos(u), 4.0 * std::sin(u), 0.5 * k / per_lap);
    T.linear() = (Eigen::AngleAxisd(u + M_PI / 2, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(0.2 * std::sin(3 * u), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(0.1 * std::cos(2 * u), Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    s.truth.push_back(T);
    PoseNode node;
    node.id = {robot, k};
    node.T_world_node = T;
    s.graph.addNode(node);
  }
  Matrix6d info = Matrix6d::Identity();
  info.topLeftCorner<3, 3>() *= 100.0;
  info.bottomRightCorner<3, 3>() *= 400.0;
  info(0, 1) = info(1, 0) = 5.0;
  auto add = [&](int i, int j, EdgeKind kind) {
    PoseEdge e;
    e.from = {robot, i};
    e.to = {robot, j};
    e.T_from_to = s.truth[i].inverse() * s.truth[j];
    if (t_noise > 0 || r_noise > 0) e.T_from_to = e.T_from_to * randomPose(rng, t_noise, r_noise);
    e.information = info;
    e.kind = kind;
    s.graph.addEdge(e);
  };
  for (int k = 0; k + 1 < n; ++k) add(k, k + 1, EdgeKind::kOdometry);
  for (int k = per_lap; k < n; k += 2) add(k - per_lap, k, EdgeKind::kLoopClosure);
  return s;
}

/// Dead reckoning with drift: node k+1 = node k · measurement · small error, as a robot's own
/// estimate would be before loop closure.
inline void driftPoses(PoseGraph& g, double t_sigma, double r_sigma, unsigned seed = 7) {
  std::mt19937 rng(seed);
  for (const auto& e : g.edges()) {
    if (e.kind != EdgeKind::kOdometry) continue;
    g.node(e.to).T_world_node = orthonormalized(g.node(e.from).T_world_node * e.T_from_to *
                                                randomPose(rng, t_sigma, r_sigma));
  }
}

/// Independent random errors on every node but the first.
inline void jitterPoses(PoseGraph& g, double t_sigma, double r_sigma, unsigned seed = 9) {
  std::mt19937 rng(seed);
  bool first = true;
  for (const auto& kv : g.nodes()) {
    if (first) {
      first = false;
      continue;
    }
    auto& T = g.node(kv.first).T_world_node;
    T = orthonormalized(T * randomPose(rng, t_sigma, r_sigma));
  }
}

inline double maxRotationError(const PoseGraph& g, const std::vector<Eigen::Isometry3d>& truth) {
  double worst = 0;
  int k = 0;
  for (const auto& kv : g.nodes())
    worst = std::max(worst, rotationAngle(truth[k++].inverse() * kv.second.T_world_node));
  return worst;
}

inline double maxTranslationError(const PoseGraph& g, const std::vector<Eigen::Isometry3d>& truth) {
  double worst = 0;
  int k = 0;
  for (const auto& kv : g.nodes())
    worst =
        std::max(worst, (truth[k++].translation() - kv.second.T_world_node.translation()).norm());
  return worst;
}

}  // namespace mapfuse::graph::test
