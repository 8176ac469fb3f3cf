#pragma once
// SE(3) helpers and the paper's conventions (Chen et al., §III.D, eq. 1-5).
//
// Names carry frames: T_a_b maps points from frame b to frame a. Poses are Eigen::Isometry3d.
// The paper's Euler angles exist only in the conversion functions below.
#include <array>
#include <string>

#include <Eigen/Geometry>

namespace mapfuse {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// The paper's six coordinates of a node: translation (x, y, z) and Euler angles (r, p, y).
struct PaperCoordinates {
  double x = 0, y = 0, z = 0;    ///< metres
  double r = 0, p = 0, yaw = 0;  ///< radians, the paper's (r, p, y)
};

/// Eq. (2) as printed: R = Rz(r) · Rx(p) · [[cos y, 0, -sin y], [0, 1, 0], [sin y, 0, cos y]].
/// The third factor is a rotation about y by -y (the printed sign); we reproduce it literally.
Eigen::Matrix3d rotationFromPaperEuler(double r, double p, double yaw);

/// Inverse of rotationFromPaperEuler for p in (-pi/2, pi/2); at p = ±pi/2 r absorbs the yaw.
void paperEulerFromRotation(const Eigen::Matrix3d& R, double& r, double& p, double& yaw);

/// Eq. (1)-(3): the homogeneous matrix M = [R T; 0 1] of a node's paper coordinates.
Eigen::Isometry3d poseFromPaperCoordinates(const PaperCoordinates& c);
PaperCoordinates paperCoordinatesFromPose(const Eigen::Isometry3d& T);

/// Eq. (5): node i of graph 2 expressed in graph 1's frame, given the link-node's pose in graph 1
/// (T_l = T_1_link) and the corresponding node's pose in graph 2 (T_c = T_2_corresponding):
///   T_i^1 = T_l · T_c^-1 · T_i^2.
Eigen::Isometry3d transformNodeToGraph1(const Eigen::Isometry3d& T_l, const Eigen::Isometry3d& T_c,
                                        const Eigen::Isometry3d& T_i2);

/// Quaternion (qx, qy, qz, qw) + translation, as in TUM and g2o files.
Eigen::Isometry3d poseFromTranslationQuaternion(const Eigen::Vector3d& t,
                                                const Eigen::Quaterniond& q);

/// Re-orthonormalises the rotation part (SVD projection onto SO(3)).
Eigen::Isometry3d orthonormalized(const Eigen::Isometry3d& T);

/// True when every entry is finite and the rotation is orthonormal within tol.
bool isValidPose(const Eigen::Isometry3d& T, double tol = 1e-6);

/// Rotation angle of T in radians, in [0, pi].
double rotationAngle(const Eigen::Isometry3d& T);
/// Translation norm of T in metres.
inline double translationNorm(const Eigen::Isometry3d& T) {
  return T.translation().norm();
}

/// SO(3)/SE(3) exponential and logarithm. Tangent order: (rho_x, rho_y, rho_z, phi_x, phi_y,
/// phi_z), translation first; exp is the "decoupled" form t = rho, R = Exp(phi), which is what the
/// pose-graph error terms use.
Eigen::Matrix3d expSO3(const Eigen::Vector3d& phi);
Eigen::Vector3d logSO3(const Eigen::Matrix3d& R);
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

/// Row-major 16 numbers of the 4x4 matrix, for JSON and logs.
std::array<double, 16> toRowMajor(const Eigen::Isometry3d& T);

/// "t=(x, y, z) m, angle=a deg" for messages.
std::string describePose(const Eigen::Isometry3d& T);

}  // namespace mapfuse
