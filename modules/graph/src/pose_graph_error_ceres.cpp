#include "pose_graph_error_ceres.hpp"

namespace mapfuse::graph::detail {
namespace {

using RowMajor67 = Eigen::Matrix<double, 6, 7, Eigen::RowMajor>;

/// (2 Rᵀ) · Pqᵀ, 3x4: body increment per unit of ambient quaternion coordinates (see header).
Eigen::Matrix<double, 3, 4> ambientFromTangent(const Eigen::Quaterniond& q,
                                               const Eigen::Matrix3d& R) {
  // PlusJacobian of EigenQuaternionManifold at q (rows x, y, z, w): [w I − [v]× ; −vᵀ].
  Eigen::Matrix<double, 4, 3> P;
  P.topRows<3>() = q.w() * Eigen::Matrix3d::Identity() - skew(q.vec());
  P.row(3) = -q.vec().transpose();
  return 2.0 * R.transpose() * P.transpose();
}

void toAmbient(const Matrix6d& J_tangent, const Eigen::Quaterniond& q, double* out) {
  Eigen::Map<RowMajor67> J(out);
  J.leftCols<3>() = J_tangent.leftCols<3>();
  J.rightCols<4>() = J_tangent.rightCols<3>() * ambientFromTangent(q, q.toRotationMatrix());
}

}  // namespace

bool PoseGraphCost::Evaluate(double const* const* parameters, double* residuals,
                             double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> t_i(parameters[0]), t_j(parameters[1]);
  const Eigen::Quaterniond q_i =
      Eigen::Map<const Eigen::Quaterniond>(parameters[0] + 3).normalized();
  const Eigen::Quaterniond q_j =
      Eigen::Map<const Eigen::Quaterniond>(parameters[1] + 3).normalized();
  Vector6d r;
  Eigen::Map<Vector6d> out(residuals);
  if (!jacobians) {
    error_.evaluate(t_i, q_i, t_j, q_j, &r);
    out = r;
    return true;
  }
  Matrix6d J_i, J_j;
  error_.evaluate(t_i, q_i, t_j, q_j, &r, jacobians[0] ? &J_i : nullptr,
                  jacobians[1] ? &J_j : nullptr);
  out = r;
  if (jacobians[0]) toAmbient(J_i, q_i, jacobians[0]);
  if (jacobians[1]) toAmbient(J_j, q_j, jacobians[1]);
  return true;
}

}  // namespace mapfuse::graph::detail
