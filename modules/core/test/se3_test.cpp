#include "mapfuse/core/se3.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace mapfuse {
namespace {

// Eq. (2) written out element by element from the paper's three printed matrices, independently of
// the implementation's matrix products.
Eigen::Matrix3d eq2Literal(double r, double p, double y) {
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p);
  const double cy = std::cos(y), sy = std::sin(y);
  Eigen::Matrix3d A, B, C;
  A << cr, -sr, 0, sr, cr, 0, 0, 0, 1;
  B << 1, 0, 0, 0, cp, -sp, 0, sp, cp;
  C << cy, 0, -sy, 0, 1, 0, sy, 0, cy;
  Eigen::Matrix3d out = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) out(i, j) += A(i, k) * B(k, l) * C(l, j);
  return out;
}

TEST(PaperEuler, Eq2MatchesThePrintedProduct) {
  const double r = 0.3, p = -0.7, y = 1.1;
  EXPECT_TRUE(rotationFromPaperEuler(r, p, y).isApprox(eq2Literal(r, p, y), 1e-12));
}

TEST(PaperEuler, ThirdFactorIsRotationAboutYByMinusYaw) {
  // The printed third matrix has -sin(y) top right: it is Ry(-y), not the usual Ry(y).
  const double y = 0.4;
  const Eigen::Matrix3d R = rotationFromPaperEuler(0, 0, y);
  EXPECT_TRUE(
      R.isApprox(Eigen::AngleAxisd(-y, Eigen::Vector3d::UnitY()).toRotationMatrix(), 1e-12));
}

TEST(PaperEuler, RoundTripsAwayFromGimbalLock) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(-3.0, 3.0), pitch(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    const double r = ang(rng), p = pitch(rng), y = ang(rng);
    double r2, p2, y2;
    paperEulerFromRotation(rotationFromPaperEuler(r, p, y), r2, p2, y2);
    EXPECT_TRUE(rotationFromPaperEuler(r2, p2, y2).isApprox(rotationFromPaperEuler(r, p, y), 1e-9));
    EXPECT_NEAR(p2, p, 1e-9);
  }
}

TEST(PaperEuler, GimbalLockStillReproducesTheRotation) {
  double r, p, y;
  const Eigen::Matrix3d R = rotationFromPaperEuler(0.2, M_PI / 2, 0.5);
  paperEulerFromRotation(R, r, p, y);
  EXPECT_TRUE(rotationFromPaperEuler(r, p, y).isApprox(R, 1e-9));
}

TEST(PaperEq5, ExpressesGraph2NodesInGraph1Frame) {
  // Robot 2's graph is robot 1's world seen through an unknown rigid offset T_2_1. The link-node
  // in graph 1 (T_l) and the corresponding node in graph 2 (T_c) are the same physical pose, so
  // eq. (5) must map every node of graph 2 onto its pose in graph 1's frame.
  PaperCoordinates link{1.0, 2.0, 0.1, 0.3, 0.05, -0.2};
  const Eigen::Isometry3d T_l = poseFromPaperCoordinates(link);
  const Eigen::Isometry3d T_2_1 = poseFromPaperCoordinates({-3.0, 0.5, 0.2, 1.2, 0.1, 0.3});
  const Eigen::Isometry3d T_c = T_2_1 * T_l;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Isometry3d T_i1_truth =
        poseFromPaperCoordinates({0.1 * i, -0.2 * i, 0.01 * i, 0.05 * i, 0.01 * i, -0.03 * i});
    const Eigen::Isometry3d T_i2 = T_2_1 * T_i1_truth;
    // Literal eq. (5): [R_l T_l; 0 1] · [R_c T_c; 0 1]^-1 · [R_i^2 T_i^2; 0 1].
    const Eigen::Matrix4d literal = T_l.matrix() * T_c.matrix().inverse() * T_i2.matrix();
    const Eigen::Isometry3d T_i1 = transformNodeToGraph1(T_l, T_c, T_i2);
    EXPECT_TRUE(T_i1.matrix().isApprox(literal, 1e-12));
    EXPECT_TRUE(T_i1.isApprox(T_i1_truth, 1e-9));
  }
  // The corresponding node itself lands exactly on the link-node.
  EXPECT_TRUE(transformNodeToGraph1(T_l, T_c, T_c).isApprox(T_l, 1e-12));
}

TEST(PaperEq5, EulerAnglesOfTheResultAreRecoverable) {
  const Eigen::Isometry3d T = poseFromPaperCoordinates({1, 2, 3, 0.4, -0.3, 0.2});
  const PaperCoordinates c = paperCoordinatesFromPose(T);
  EXPECT_NEAR(c.x, 1, 1e-12);
  EXPECT_NEAR(c.z, 3, 1e-12);
  EXPECT_NEAR(c.r, 0.4, 1e-9);
  EXPECT_NEAR(c.p, -0.3, 1e-9);
  EXPECT_NEAR(c.yaw, 0.2, 1e-9);
}

TEST(SE3, ExpLogRoundTrip) {
  const Eigen::Vector3d phi(0.3, -0.2, 0.9);
  EXPECT_TRUE(logSO3(expSO3(phi)).isApprox(phi, 1e-12));
  EXPECT_TRUE(expSO3(Eigen::Vector3d::Zero()).isApprox(Eigen::Matrix3d::Identity()));
}

TEST(SE3, ValidityAndOrthonormalisation) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  EXPECT_TRUE(isValidPose(T));
  T.matrix()(0, 1) = 0.01;
  EXPECT_FALSE(isValidPose(T));
  EXPECT_TRUE(isValidPose(orthonormalized(T)));
  T.matrix()(0, 3) = std::nan("");
  EXPECT_FALSE(isValidPose(T));
}

TEST(SE3, RowMajorLayout) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(1, 2, 3);
  const auto m = toRowMajor(T);
  EXPECT_EQ(m[3], 1);
  EXPECT_EQ(m[7], 2);
  EXPECT_EQ(m[11], 3);
  EXPECT_EQ(m[15], 1);
}

}  // namespace
}  // namespace mapfuse
