#pragma once
// Chordal initialisation of a pose graph, independent of the current poses (Martinec & Pajdla,
// CVPR 2007; Carlone, Tron, Daniilidis, Dellaert, "Initialization techniques for 3D SLAM", ICRA
// 2015; the same relaxation SE-Sync and GTSAM's InitializePose3 use):
//
// 1. Rotations: minimise Σ κ_ij ‖R_j − R_i R_ij‖²_F over unconstrained 3x3 matrices with the fixed
//    nodes' rotations known. Row k of R_j equals row k of R_i times R_ij, so the problem splits
//    into three linear least-squares problems with one sparse normal matrix (blocks κI and −κR_ij);
//    one sparse Cholesky factorisation, three right-hand sides. Each 3x3 result is projected onto
//    SO(3) (SVD).
// 2. Translations: with the rotations fixed, Σ ‖R_ijᵀR_iᵀ(t_j − t_i − R_i t_ij)‖²_Ω_t is linear
//    least squares in the t's; one more sparse Cholesky solve.
//
// Fixed nodes (PoseNode::fixed, or the first node of a component without one) keep their poses.
// κ_ij is SE-Sync's rotation weight (se_sync_objective.hpp). On a noise-free graph both steps are
// exact.
#include <string>

#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::graph {

struct ChordalResult {
  bool ok = false;
  std::string message;  ///< why not ok (factorisation failed, non-finite result)
  double rotation_ms = 0.0;
  double translation_ms = 0.0;
};

/// Sets every non-fixed node's pose from the chordal relaxation. On failure the graph is unchanged.
ChordalResult initialiseChordal(PoseGraph& graph);

/// Only step 2: the translations that best fit the edges given the current rotations.
ChordalResult initialiseTranslations(PoseGraph& graph);

}  // namespace mapfuse::graph
