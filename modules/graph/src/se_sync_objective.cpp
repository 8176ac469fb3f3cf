#include "mapfuse/graph/se_sync_objective.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace mapfuse::graph {
namespace {

/// tr(B⁻¹) of a symmetric 3x3 block, or +inf when B is not positive definite.
double traceOfInverse(const Eigen::Matrix3d& block) {
  const Eigen::LLT<Eigen::Matrix3d> llt(block);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return llt.solve(Eigen::Matrix3d::Identity()).trace();
}

}  // namespace

SeSyncWeights seSyncWeights(const PoseEdge& edge) {
  // Information in tangent order (translation, rotation): top-left is the translation block.
  SeSyncWeights w;
  const double tr_t = traceOfInverse(edge.information.topLeftCorner<3, 3>());
  const double tr_r = traceOfInverse(edge.information.bottomRightCorner<3, 3>());
  w.tau = std::isfinite(tr_t) && tr_t > 0 ? 3.0 / tr_t : 0.0;
  w.kappa = std::isfinite(tr_r) && tr_r > 0 ? 3.0 / (2.0 * tr_r) : 0.0;
  return w;
}

double seSyncEdgeTerm(const PoseEdge& edge, const SeSyncWeights& w,
                      const Eigen::Isometry3d& T_world_from, const Eigen::Isometry3d& T_world_to) {
  const Eigen::Matrix3d Ri = T_world_from.linear();
  const Eigen::Matrix3d rot = T_world_to.linear() - Ri * edge.T_from_to.linear();
  const Eigen::Vector3d tra =
      T_world_to.translation() - T_world_from.translation() - Ri * edge.T_from_to.translation();
  return w.kappa * rot.squaredNorm() + w.tau * tra.squaredNorm();
}

double seSyncObjective(const PoseGraph& graph) {
  double sum = 0.0;
  for (const auto& e : graph.edges())
    sum += seSyncEdgeTerm(e, seSyncWeights(e), graph.node(e.from).T_world_node,
                          graph.node(e.to).T_world_node);
  return sum;
}

}  // namespace mapfuse::graph
