#include "mapfuse/graph/pose_graph_error.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace mapfuse::graph {

Eigen::Vector3d logQuaternion(const Eigen::Quaterniond& q_in) {
  // q and −q are the same rotation; take w >= 0 so the angle is in [0, π].
  const Eigen::Quaterniond q = q_in.w() < 0 ? Eigen::Quaterniond(-q_in.coeffs()) : q_in;
  const double n = q.vec().norm();
  if (n < 1e-8) return (2.0 / q.w()) * (1.0 - n * n / (3.0 * q.w() * q.w())) * q.vec();
  return (2.0 * std::atan2(n, q.w()) / n) * q.vec();
}

Eigen::Matrix3d rightJacobianInverseSO3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d W = skew(phi);
  // Coefficient of [φ]×²: 1/θ² − (1 + cos θ) / (2 θ sin θ); its series is 1/12 + θ²/720.
  const double c = theta < 1e-4 ? 1.0 / 12.0 + theta * theta / 720.0
                                : 1.0 / (theta * theta) -
                                      (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  return Eigen::Matrix3d::Identity() + 0.5 * W + c * W * W;
}

Matrix6d sqrtInformation(const Matrix6d& information) {
  const Matrix6d sym = 0.5 * (information + information.transpose());
  const Eigen::LLT<Matrix6d> llt(sym);
  if (llt.info() == Eigen::Success) return llt.matrixU();
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(sym);
  const Vector6d s = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return s.asDiagonal() * es.eigenvectors().transpose();
}

PoseGraphError::PoseGraphError(const PoseEdge& edge)
    : q_ij_inv_(Eigen::Quaterniond(edge.T_from_to.linear()).normalized().conjugate()),
      R_ij_t_(edge.T_from_to.linear().transpose()),
      t_ij_(edge.T_from_to.translation()),
      sqrt_information_(graph::sqrtInformation(edge.information)) {}

void PoseGraphError::evaluate(const Eigen::Vector3d& t_i, const Eigen::Quaterniond& q_i,
                              const Eigen::Vector3d& t_j, const Eigen::Quaterniond& q_j,
                              Vector6d* residual, Matrix6d* J_i, Matrix6d* J_j) const {
  const Eigen::Matrix3d R_i = q_i.toRotationMatrix();
  const Eigen::Matrix3d A = R_ij_t_ * R_i.transpose();  // R_ijᵀ R_iᵀ
  const Eigen::Vector3d a = R_i.transpose() * (t_j - t_i);
  const Eigen::Vector3d e = logQuaternion(q_ij_inv_ * (q_i.conjugate() * q_j));
  Vector6d r;
  r.head<3>() = R_ij_t_ * (a - t_ij_);
  r.tail<3>() = e;
  *residual = sqrt_information_ * r;
  if (!J_i && !J_j) return;
  const Eigen::Matrix3d Jinv = rightJacobianInverseSO3(e);
  if (J_i) {
    Matrix6d J;
    J.topLeftCorner<3, 3>() = -A;
    J.topRightCorner<3, 3>() = R_ij_t_ * skew(a);
    J.bottomLeftCorner<3, 3>().setZero();
    J.bottomRightCorner<3, 3>() = -Jinv * (q_j.conjugate() * q_i).toRotationMatrix();
    *J_i = sqrt_information_ * J;
  }
  if (J_j) {
    Matrix6d J;
    J.topLeftCorner<3, 3>() = A;
    J.topRightCorner<3, 3>().setZero();
    J.bottomLeftCorner<3, 3>().setZero();
    J.bottomRightCorner<3, 3>() = Jinv;
    *J_j = sqrt_information_ * J;
  }
}

}  // namespace mapfuse::graph
