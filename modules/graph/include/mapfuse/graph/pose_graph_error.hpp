#pragma once
// Error of one SE(3) pose-graph edge and its analytic Jacobians.
//
// Edge i -> j measures T_ij = (R_ij, t_ij) ≈ T_i⁻¹ T_j. The error is the one PoseGraph::chi2()
// uses,
//   r = [ R_ijᵀ (R_iᵀ (t_j − t_i) − t_ij) ;  Log(R_ijᵀ R_iᵀ R_j) ]      (translation first)
// whitened by S with SᵀS = Ω (the edge's information), so the edge's cost is ‖S r‖² = rᵀ Ω r.
//
// Jacobians are taken w.r.t. the perturbation t ← t + δt (world frame), R ← R Exp(δφ) (body frame),
// tangent order (δt, δφ). With a = R_iᵀ(t_j − t_i), e = Log(E), E = R_ijᵀ R_iᵀ R_j and J_r⁻¹ the
// inverse right Jacobian of SO(3) (Barfoot, "State Estimation for Robotics", eq. 7.77b):
//   ∂r_t/∂δt_i = −R_ijᵀ R_iᵀ   ∂r_t/∂δφ_i = R_ijᵀ [a]×   ∂r_t/∂δt_j = R_ijᵀ R_iᵀ   ∂r_t/∂δφ_j = 0
//   ∂e/∂δφ_i  = −J_r⁻¹(e) R_jᵀ R_i          (from E Exp(−E ᵀR_ijᵀ δφ_i) for R_i Exp(δφ_i))
//   ∂e/∂δφ_j  =  J_r⁻¹(e)                    ∂e/∂δt = 0
// The test checks them against central differences and against Ceres' automatic derivatives.
#include <Eigen/Geometry>

#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::graph {

/// Log of a unit quaternion as a rotation vector (angle in [0, π]).
Eigen::Vector3d logQuaternion(const Eigen::Quaterniond& q);
/// Inverse of the right Jacobian of SO(3) at φ.
Eigen::Matrix3d rightJacobianInverseSO3(const Eigen::Vector3d& phi);

class PoseGraphError {
 public:
  explicit PoseGraphError(const PoseEdge& edge);

  /// Whitened residual S r and, when non-null, its tangent Jacobians (see the header comment).
  /// q_i and q_j must be unit quaternions.
  void evaluate(const Eigen::Vector3d& t_i, const Eigen::Quaterniond& q_i,
                const Eigen::Vector3d& t_j, const Eigen::Quaterniond& q_j, Vector6d* residual,
                Matrix6d* J_i = nullptr, Matrix6d* J_j = nullptr) const;

  const Matrix6d& sqrtInformation() const { return sqrt_information_; }

 private:
  Eigen::Quaterniond q_ij_inv_;
  Eigen::Matrix3d R_ij_t_;  ///< R_ijᵀ
  Eigen::Vector3d t_ij_;
  Matrix6d sqrt_information_;
};

/// S with SᵀS = Ω (upper Cholesky factor; eigen-decomposition when Ω is only semi-definite).
Matrix6d sqrtInformation(const Matrix6d& information);

}  // namespace mapfuse::graph
