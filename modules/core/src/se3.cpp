#include "mapfuse/core/se3.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/SVD>

namespace mapfuse {

Eigen::Matrix3d rotationFromPaperEuler(double r, double p, double yaw) {
  // The three factors of eq. (2), exactly as printed in the paper.
  Eigen::Matrix3d Rz;
  Rz << std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r), 0, 0, 0, 1;
  Eigen::Matrix3d Rx;
  Rx << 1, 0, 0, 0, std::cos(p), -std::sin(p), 0, std::sin(p), std::cos(p);
  Eigen::Matrix3d Ry;
  Ry << std::cos(yaw), 0, -std::sin(yaw), 0, 1, 0, std::sin(yaw), 0, std::cos(yaw);
  return Rz * Rx * Ry;
}

void paperEulerFromRotation(const Eigen::Matrix3d& R, double& r, double& p, double& yaw) {
  // With a = -yaw the product is Rz(r)·Rx(p)·Ry(a), whose last row is (-cos p sin a, sin p,
  // cos p cos a) and whose middle column starts (-sin r cos p, cos r cos p).
  p = std::asin(std::clamp(R(2, 1), -1.0, 1.0));
  if (std::abs(R(2, 1)) < 1.0 - 1e-12) {
    const double a = std::atan2(-R(2, 0), R(2, 2));
    yaw = -a;
    r = std::atan2(-R(0, 1), R(1, 1));
  } else {
    // Gimbal lock: only r - a (or r + a) is defined; put everything into r.
    yaw = 0.0;
    r = std::atan2(R(1, 0), R(0, 0));
  }
}

Eigen::Isometry3d poseFromPaperCoordinates(const PaperCoordinates& c) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = rotationFromPaperEuler(c.r, c.p, c.yaw);  // eq. (2)
  M.translation() = Eigen::Vector3d(c.x, c.y, c.z);      // eq. (3)
  return M;                                              // eq. (1)
}

PaperCoordinates paperCoordinatesFromPose(const Eigen::Isometry3d& T) {
  PaperCoordinates c;
  c.x = T.translation().x();
  c.y = T.translation().y();
  c.z = T.translation().z();
  paperEulerFromRotation(T.linear(), c.r, c.p, c.yaw);
  return c;
}

Eigen::Isometry3d transformNodeToGraph1(const Eigen::Isometry3d& T_l, const Eigen::Isometry3d& T_c,
                                        const Eigen::Isometry3d& T_i2) {
  const Eigen::Isometry3d T_ic = T_c.inverse() * T_i2;  // eq. (4)
  return T_l * T_ic;                                    // eq. (5)
}

Eigen::Isometry3d poseFromTranslationQuaternion(const Eigen::Vector3d& t,
                                                const Eigen::Quaterniond& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

Eigen::Isometry3d orthonormalized(const Eigen::Isometry3d& T) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    R = U * svd.matrixV().transpose();
  }
  Eigen::Isometry3d out = T;
  out.linear() = R;
  return out;
}

bool isValidPose(const Eigen::Isometry3d& T, double tol) {
  if (!T.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < tol &&
         std::abs(R.determinant() - 1.0) < tol;
}

double rotationAngle(const Eigen::Isometry3d& T) {
  return Eigen::AngleAxisd(Eigen::Matrix3d(T.linear())).angle();
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d expSO3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  if (theta < 1e-10) return Eigen::Matrix3d::Identity() + skew(phi);
  return Eigen::AngleAxisd(theta, phi / theta).toRotationMatrix();
}

Eigen::Vector3d logSO3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

std::array<double, 16> toRowMajor(const Eigen::Isometry3d& T) {
  std::array<double, 16> out{};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r * 4 + c] = T.matrix()(r, c);
  return out;
}

std::string describePose(const Eigen::Isometry3d& T) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "t=(%.4f, %.4f, %.4f) m, angle=%.3f deg", T.translation().x(),
                T.translation().y(), T.translation().z(), rotationAngle(T) * 180.0 / M_PI);
  return buf;
}

}  // namespace mapfuse
