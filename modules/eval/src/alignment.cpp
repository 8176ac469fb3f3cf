#include "mapfuse/eval/alignment.hpp"

#include <Eigen/SVD>

#include "mapfuse/core/error.hpp"

namespace mapfuse::eval {

const char* alignmentName(Alignment a) {
  switch (a) {
    case Alignment::kNone:
      return "none";
    case Alignment::kSE3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
  }
  return "?";
}

Alignment alignmentFromName(const std::string& name) {
  for (Alignment a : {Alignment::kNone, Alignment::kSE3, Alignment::kSim3}) {
    if (name == alignmentName(a)) return a;
  }
  throw ConfigError("unknown alignment '" + name + "' (valid: none, se3, sim3)");
}

Eigen::Isometry3d SimilarityTransform::apply(const Eigen::Isometry3d& T_est_camera) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = T_gt_est.linear() * T_est_camera.linear();
  T.translation() = apply(Eigen::Vector3d(T_est_camera.translation()));
  return T;
}

SimilarityTransform umeyamaAlignment(const std::vector<Eigen::Vector3d>& est,
                                     const std::vector<Eigen::Vector3d>& gt, Alignment mode) {
  if (est.size() != gt.size()) {
    throw InputError("alignment needs corresponding points: " + std::to_string(est.size()) +
                     " estimated vs " + std::to_string(gt.size()) + " ground-truth");
  }
  SimilarityTransform result;
  if (mode == Alignment::kNone) return result;
  if (est.size() < 3) {
    throw InputError(std::string(alignmentName(mode)) +
                     " alignment needs at least 3 matched poses, got " +
                     std::to_string(est.size()));
  }
  // Umeyama (1991) eq. 34-42: centre both sets, SVD of the cross-covariance, reflection guard.
  const double n = static_cast<double>(est.size());
  Eigen::Vector3d mu_est = Eigen::Vector3d::Zero(), mu_gt = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    mu_est += est[i];
    mu_gt += gt[i];
  }
  mu_est /= n;
  mu_gt /= n;
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();  // (1/n) sum (gt - mu_gt)(est - mu_est)^T
  double var_est = 0.0;                             // (1/n) sum |est - mu_est|^2
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Eigen::Vector3d de = est[i] - mu_est;
    sigma += (gt[i] - mu_gt) * de.transpose();
    var_est += de.squaredNorm();
  }
  sigma /= n;
  var_est /= n;

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d s = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s(2) = -1.0;
  const Eigen::Matrix3d R = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();

  if (mode == Alignment::kSim3) {
    if (!(var_est > 1e-18)) {
      throw InputError("sim3 alignment: the estimated positions all coincide, scale is undefined");
    }
    result.scale = svd.singularValues().dot(s) / var_est;
  }
  result.T_gt_est.linear() = R;
  result.T_gt_est.translation() = mu_gt - result.scale * R * mu_est;
  return result;
}

}  // namespace mapfuse::eval
