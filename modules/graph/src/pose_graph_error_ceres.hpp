#pragma once
// Ceres adapter of PoseGraphError. A node is one 7-vector parameter block [t (3), q (x, y, z, w)]
// on the manifold ℝ³ × EigenQuaternionManifold. Ceres wants Jacobians w.r.t. the ambient
// parameters and multiplies them by the manifold's PlusJacobian P (7x6) itself; we return the exact
// ambient Jacobian of the residual written with the normalised quaternion q/‖q‖:
//   ∂r/∂q = ∂r/∂δφ · (2 Rᵀ) · Pqᵀ
// where 2 Rᵀ maps Ceres' quaternion increment (world frame, half angle: q ← [δ, 1] ⊗ q) to our body
// increment δφ, and Pqᵀ (PᵀP = I, Pᵀq = 0) is the pseudo-inverse of the quaternion PlusJacobian.
// Private to the graph module (tests include it).
#include <memory>

#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <ceres/sized_cost_function.h>

#include "mapfuse/graph/pose_graph_error.hpp"

namespace mapfuse::graph::detail {

using PoseManifold =
    ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold>;

class PoseGraphCost final : public ceres::SizedCostFunction<6, 7, 7> {
 public:
  explicit PoseGraphCost(const PoseEdge& edge) : error_(edge) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  PoseGraphError error_;
};

}  // namespace mapfuse::graph::detail
