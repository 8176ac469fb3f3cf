// Motion from keypoint bearings and inverse depths (see reprojection.hpp).
#include "mapfuse/registration/reprojection.hpp"

#include <cmath>

#include <Eigen/Cholesky>

#include "fast_gicp_kernels.hpp"

namespace mapfuse::registration {
namespace {

/// d residual / d predicted point (3x3) at `p`.
Eigen::Matrix3d residualJacobian(const FeatureConstraints& f, const Eigen::Vector3d& p) {
  const double iz = 1.0 / p.z(), iz2 = iz * iz;
  const double su = f.fx / f.pixel_sigma_px, sv = f.fy / f.pixel_sigma_px;
  Eigen::Matrix3d J;
  J << su * iz, 0.0, -su * p.x() * iz2,  //
      0.0, sv * iz, -sv * p.y() * iz2,   //
      0.0, 0.0, -iz2 / f.depth_noise;
  return J;
}

void accumulate(const FeatureConstraints& f, const Eigen::Vector3d& r,
                const Eigen::Matrix<double, 3, 6>& J, FeatureLinearization& out) {
  const double e = r.norm();
  const double w = e <= f.huber ? 1.0 : f.huber / e;
  out.H.noalias() += w * J.transpose() * J;
  out.b.noalias() += w * J.transpose() * r;
  out.cost += e <= f.huber ? e * e : 2.0 * f.huber * e - f.huber * f.huber;
  ++out.residuals;
  if (e <= f.huber) ++out.inliers;
}

}  // namespace

bool featureResidual(const FeatureConstraints& f, const Eigen::Vector3d& predicted,
                     const Eigen::Vector3d& measured, Eigen::Vector3d& residual) {
  if (!(predicted.z() > 0) || !(measured.z() > 0)) return false;
  const double su = f.fx / f.pixel_sigma_px, sv = f.fy / f.pixel_sigma_px;
  residual << su * (predicted.x() / predicted.z() - measured.x() / measured.z()),
      sv * (predicted.y() / predicted.z() - measured.y() / measured.z()),
      (1.0 / predicted.z() - 1.0 / measured.z()) / f.depth_noise;
  return true;
}

FeatureLinearization linearizeFeatures(const FeatureConstraints& f, const Eigen::Isometry3d& T) {
  FeatureLinearization out;
  if (!(f.fx > 0 && f.fy > 0 && f.pixel_sigma_px > 0 && f.depth_noise > 0)) return out;
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Matrix3d Rt = R.transpose();
  const Eigen::Isometry3d Ti = T.inverse();
  Eigen::Vector3d r;
  for (const FeatureCorrespondence& c : f.pairs) {
    const Eigen::Vector3d pt = c.target.cast<double>(), ps = c.source.cast<double>();
    // Source point seen in the target: q = Exp(d) T ps, dq/dd = [I, -[q]x].
    const Eigen::Vector3d q = T * ps;
    if (featureResidual(f, q, pt, r)) {
      Eigen::Matrix<double, 3, 6> Jq;
      Jq.leftCols<3>().setIdentity();
      Jq.rightCols<3>() = -skew(q);
      accumulate(f, r, residualJacobian(f, q) * Jq, out);
    }
    // Target point seen in the source: w = T^-1 Exp(-d) pt, dw/dd = [-R^T, R^T [pt]x].
    const Eigen::Vector3d w = Ti * pt;
    if (featureResidual(f, w, ps, r)) {
      Eigen::Matrix<double, 3, 6> Jw;
      Jw.leftCols<3>() = -Rt;
      Jw.rightCols<3>() = Rt * skew(pt);
      accumulate(f, r, residualJacobian(f, w) * Jw, out);
    }
  }
  return out;
}

bool refineByReprojection(const FeatureConstraints& f, Eigen::Isometry3d& T, int iterations,
                          Matrix6d* information) {
  if (f.pairs.size() < 3) return false;
  Eigen::Isometry3d X = T;
  FeatureLinearization lin;
  for (int it = 0; it < iterations; ++it) {
    lin = linearizeFeatures(f, X);
    if (lin.residuals < 6) return false;
    const Vector6d delta = lin.H.ldlt().solve(-lin.b);
    if (!delta.allFinite()) return false;
    X = detail::applyLeftUpdate(X, delta);
    if (delta.head<3>().norm() < 1e-6 && delta.tail<3>().norm() < 1e-7) break;
  }
  if (!X.matrix().allFinite()) return false;
  T = X;
  if (information) *information = detail::leftToRightInformation(linearizeFeatures(f, X).H, X);
  return true;
}

}  // namespace mapfuse::registration
