#pragma once
// The objective SE-Sync certifies (Rosen, Carlone, Bandeira, Leonard, "SE-Sync: a certifiably
// correct algorithm for synchronization over the special Euclidean group", IJRR 2019, eq.
// 10/Problem 1):
//
//   F = Σ_edges κ ‖R_j − R_i R_ij‖²_F + τ ‖t_j − t_i − R_i t_ij‖²
//
// with, per edge, τ = 3 / tr(Σ_t) and κ = 3 / (2 tr(Σ_R)), Σ_t and Σ_R the inverses of the
// translation and rotation diagonal blocks of the edge's 6x6 information (as SE-Sync's g2o reader
// does). Published certified optima (Table 1): sphere2500 1.687e3, parking-garage 1.263,
// torus3D 2.423e4, cubicle 7.171e2. Evaluating it lets any optimizer be compared with the global
// optimum, whatever cost it minimised.
#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::graph {

struct SeSyncWeights {
  double kappa = 0.0;  ///< rotation weight κ
  double tau = 0.0;    ///< translation weight τ
};

/// κ and τ of one edge; a block that is not positive definite gives weight 0.
SeSyncWeights seSyncWeights(const PoseEdge& edge);

/// One edge's term at the given poses.
double seSyncEdgeTerm(const PoseEdge& edge, const SeSyncWeights& w,
                      const Eigen::Isometry3d& T_world_from, const Eigen::Isometry3d& T_world_to);

/// F at the graph's current poses.
double seSyncObjective(const PoseGraph& graph);

}  // namespace mapfuse::graph
