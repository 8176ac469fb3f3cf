// Analytic Jacobians of the pose-graph error against central differences and Ceres' autodiff.
#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>
#include <gtest/gtest.h>

#include "graph_fixtures.hpp"
#include "mapfuse/graph/pose_graph_error.hpp"
#include "pose_graph_error_ceres.hpp"

namespace mapfuse::graph {
namespace {

PoseEdge randomEdge(std::mt19937& rng) {
  PoseEdge e;
  e.T_from_to = test::randomPose(rng, 1.0, 0.8);
  Matrix6d A = Matrix6d::Random();
  e.information = A * A.transpose() + 10.0 * Matrix6d::Identity();
  return e;
}

/// Residual at poses perturbed by (δt, δφ) in the plugin's convention.
Vector6d residualAt(const PoseGraphError& err, const Eigen::Isometry3d& Ti,
                    const Eigen::Isometry3d& Tj, int which, const Vector6d& d) {
  Eigen::Isometry3d A = Ti, B = Tj;
  Eigen::Isometry3d& P = which == 0 ? A : B;
  P.translation() += d.head<3>();
  P.linear() = P.linear() * expSO3(d.tail<3>());
  Vector6d r;
  err.evaluate(A.translation(), Eigen::Quaterniond(A.linear()), B.translation(),
               Eigen::Quaterniond(B.linear()), &r);
  return r;
}

TEST(PoseGraphError, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const PoseEdge e = randomEdge(rng);
    const PoseGraphError err(e);
    const Eigen::Isometry3d Ti = test::randomPose(rng, 2.0, 1.0);
    // T_j near T_i T_ij, but with errors up to ~1 rad so J_r⁻¹ is exercised.
    const Eigen::Isometry3d Tj = Ti * e.T_from_to * test::randomPose(rng, 0.5, 0.5);
    Vector6d r;
    Matrix6d Ji, Jj;
    err.evaluate(Ti.translation(), Eigen::Quaterniond(Ti.linear()), Tj.translation(),
                 Eigen::Quaterniond(Tj.linear()), &r, &Ji, &Jj);
    for (int which = 0; which < 2; ++which) {
      Matrix6d numeric;
      const double h = 1e-6;
      for (int c = 0; c < 6; ++c) {
        Vector6d d = Vector6d::Zero();
        d(c) = h;
        numeric.col(c) =
            (residualAt(err, Ti, Tj, which, d) - residualAt(err, Ti, Tj, which, -d)) / (2 * h);
      }
      const Matrix6d& analytic = which == 0 ? Ji : Jj;
      EXPECT_LT((numeric - analytic).cwiseAbs().maxCoeff(), 1e-5 * (1.0 + analytic.norm()))
          << "trial " << trial << " node " << which << "\nanalytic\n"
          << analytic << "\nnumeric\n"
          << numeric;
    }
  }
}

TEST(PoseGraphError, WhitenedSquaredNormIsTheEdgeChi2) {
  std::mt19937 rng(5);
  const PoseEdge e = randomEdge(rng);
  const Eigen::Isometry3d Ti = test::randomPose(rng, 2.0, 1.0);
  const Eigen::Isometry3d Tj = Ti * e.T_from_to * test::randomPose(rng, 0.3, 0.3);
  Vector6d r;
  PoseGraphError(e).evaluate(Ti.translation(), Eigen::Quaterniond(Ti.linear()), Tj.translation(),
                             Eigen::Quaterniond(Tj.linear()), &r);
  const Vector6d raw = edgeResidual(e, Ti, Tj);
  EXPECT_NEAR(r.squaredNorm(), raw.dot(e.information * raw), 1e-9 * (1 + r.squaredNorm()));
}

TEST(PoseGraphError, LogAndRightJacobianInverseSmallAngles) {
  const Eigen::Vector3d phi(1e-9, -2e-9, 3e-9);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(phi.norm(), phi.normalized()));
  EXPECT_LT((logQuaternion(q) - phi).norm(), 1e-15);
  EXPECT_LT((logQuaternion(Eigen::Quaterniond(-q.coeffs())) - phi).norm(), 1e-15);
  EXPECT_LT((rightJacobianInverseSO3(phi) - Eigen::Matrix3d::Identity()).norm(), 1e-8);
}

/// The same residual written generically, for Ceres' automatic differentiation over the ambient
/// parameters [t, q(x, y, z, w)], with the quaternion normalised as the analytic cost does.
struct AutoDiffResidual {
  explicit AutoDiffResidual(const PoseEdge& e)
      : q_ij_inv(Eigen::Quaterniond(e.T_from_to.linear()).conjugate()),
        t_ij(e.T_from_to.translation()),
        S(sqrtInformation(e.information)) {}
  template <class T>
  bool operator()(const T* pi, const T* pj, T* out) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    using Quat = Eigen::Quaternion<T>;
    const Eigen::Map<const Vec3> ti(pi), tj(pj);
    const Quat qi = Eigen::Map<const Quat>(pi + 3).normalized();
    const Quat qj = Eigen::Map<const Quat>(pj + 3).normalized();
    const Quat qij_inv = q_ij_inv.cast<T>();
    const Vec3 rt = qij_inv * (qi.conjugate() * (tj - ti) - t_ij.cast<T>());
    Quat qe = qij_inv * (qi.conjugate() * qj);
    if (qe.w() < T(0)) qe.coeffs() = -qe.coeffs();
    const T n = qe.vec().norm();
    const Vec3 re = (T(2) * atan2(n, qe.w()) / n) * qe.vec();
    Eigen::Matrix<T, 6, 1> r;
    r << rt, re;
    {
      Eigen::Map<Eigen::Matrix<T, 6, 1>> m_(out);
      m_ = S.cast<T>() * r;
    }
    return true;
  }
  Eigen::Quaterniond q_ij_inv;
  Eigen::Vector3d t_ij;
  Matrix6d S;
};

TEST(PoseGraphError, CeresAmbientJacobiansMatchAutoDiff) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const PoseEdge e = randomEdge(rng);
    const Eigen::Isometry3d Ti = test::randomPose(rng, 2.0, 1.0);
    const Eigen::Isometry3d Tj = Ti * e.T_from_to * test::randomPose(rng, 0.4, 0.4);
    double xi[7], xj[7];
    {
      Eigen::Map<Eigen::Vector3d> m_(xi);
      m_ = Ti.translation();
    }
    {
      Eigen::Map<Eigen::Quaterniond> m_(xi + 3);
      m_ = Eigen::Quaterniond(Ti.linear());
    }
    {
      Eigen::Map<Eigen::Vector3d> m_(xj);
      m_ = Tj.translation();
    }
    {
      Eigen::Map<Eigen::Quaterniond> m_(xj + 3);
      m_ = Eigen::Quaterniond(Tj.linear());
    }
    const double* params[2] = {xi, xj};
    double r1[6], r2[6], J1[2][42], J2[2][42];
    double* jac1[2] = {J1[0], J1[1]};
    double* jac2[2] = {J2[0], J2[1]};
    detail::PoseGraphCost analytic(e);
    ceres::AutoDiffCostFunction<AutoDiffResidual, 6, 7, 7> autodiff(new AutoDiffResidual(e));
    ASSERT_TRUE(analytic.Evaluate(params, r1, jac1));
    ASSERT_TRUE(autodiff.Evaluate(params, r2, jac2));
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(r1[k], r2[k], 1e-9);
    for (int b = 0; b < 2; ++b)
      for (int k = 0; k < 42; ++k)
        EXPECT_NEAR(J1[b][k], J2[b][k], 1e-8) << "block " << b << " entry " << k;
  }
}

}  // namespace
}  // namespace mapfuse::graph
