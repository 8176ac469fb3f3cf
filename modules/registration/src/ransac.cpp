// RANSAC for a rigid 3D-3D transform. Hypotheses from 3 random pairs solved in closed form
// (Umeyama 1991, "Least-squares estimation of transformation parameters between two point
// patterns", eq. 34-43 with c = 1), scored by inlier count, then refit on the inliers.
#include "mapfuse/registration/ransac.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/SVD>

namespace mapfuse::registration {

std::string RansacParams::validate() const {
  if (max_iterations < 1) return "ransac_iterations must be >= 1";
  if (!(inlier_threshold_m > 0)) return "ransac_threshold_m must be > 0";
  if (min_inliers < 3) return "min_inliers must be >= 3";
  if (!(confidence > 0 && confidence < 1)) return "ransac_confidence must be in (0, 1)";
  if (refit_rounds < 0) return "refit_rounds must be >= 0";
  return "";
}

bool alignRigid(const std::vector<Eigen::Vector3d>& target,
                const std::vector<Eigen::Vector3d>& source, const std::vector<int>& subset,
                Eigen::Isometry3d& T_target_source) {
  const std::size_t n = subset.empty() ? std::min(target.size(), source.size()) : subset.size();
  if (n < 3) return false;
  auto at = [&](std::size_t k) { return subset.empty() ? k : static_cast<std::size_t>(subset[k]); };
  Eigen::Vector3d mt = Eigen::Vector3d::Zero(), ms = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    mt += target[at(k)];
    ms += source[at(k)];
  }
  mt /= static_cast<double>(n);
  ms /= static_cast<double>(n);
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();  // Umeyama eq. 38 (up to 1/n)
  for (std::size_t k = 0; k < n; ++k)
    sigma.noalias() += (target[at(k)] - mt) * (source[at(k)] - ms).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Collinear or coincident points: rank < 2 leaves the rotation undetermined.
  if (!(sv(1) > 1e-9 * std::max(1.0, sv(0)))) return false;
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1;  // eq. 39
  const Eigen::Matrix3d R = svd.matrixU() * S * svd.matrixV().transpose();
  if (!R.allFinite()) return false;
  T_target_source.setIdentity();
  T_target_source.linear() = R;
  T_target_source.translation() = mt - R * ms;  // eq. 41 with c = 1
  return true;
}

namespace {

/// Indices of pairs within `threshold` under T, and their sum of squared distances.
std::vector<int> scoreInliers(const std::vector<Eigen::Vector3d>& target,
                              const std::vector<Eigen::Vector3d>& source,
                              const Eigen::Isometry3d& T, double threshold, double& sum_sq) {
  std::vector<int> inliers;
  sum_sq = 0.0;
  const double t2 = threshold * threshold;
  for (std::size_t i = 0; i < target.size(); ++i) {
    const double d2 = (target[i] - T * source[i]).squaredNorm();
    if (d2 < t2) {
      inliers.push_back(static_cast<int>(i));
      sum_sq += d2;
    }
  }
  return inliers;
}

}  // namespace

RansacOutcome ransacRigid(const std::vector<Eigen::Vector3d>& target,
                          const std::vector<Eigen::Vector3d>& source, const RansacParams& p) {
  RansacOutcome out;
  const std::size_t n = std::min(target.size(), source.size());
  if (n < 3 || static_cast<int>(n) < p.min_inliers) return out;
  // std::mt19937 is specified bit for bit; the index draw below avoids the distributions,
  // whose output differs between standard libraries.
  std::mt19937 rng(static_cast<std::uint32_t>(p.seed));
  auto draw = [&] { return static_cast<int>(rng() % static_cast<std::uint32_t>(n)); };

  std::vector<int> best;
  double best_sq = 0.0;
  Eigen::Isometry3d best_T = Eigen::Isometry3d::Identity();
  long needed = p.max_iterations;
  const double min_dist2 = 1e-4;  // sample points closer than 1 cm are degenerate
  for (long it = 0; it < needed && it < p.max_iterations; ++it) {
    ++out.iterations;
    const int a = draw(), b = draw(), c = draw();
    if (a == b || a == c || b == c) continue;
    if ((source[a] - source[b]).squaredNorm() < min_dist2 ||
        (source[a] - source[c]).squaredNorm() < min_dist2 ||
        (source[b] - source[c]).squaredNorm() < min_dist2)
      continue;
    Eigen::Isometry3d T;
    if (!alignRigid(target, source, {a, b, c}, T)) continue;
    double sq;
    std::vector<int> inliers = scoreInliers(target, source, T, p.inlier_threshold_m, sq);
    if (inliers.size() > best.size() || (inliers.size() == best.size() && sq < best_sq)) {
      best = std::move(inliers);
      best_sq = sq;
      best_T = T;
      // Adaptive stop (Hartley & Zisserman §4.7.1): N = log(1-p) / log(1 - w^3).
      const double w = static_cast<double>(best.size()) / static_cast<double>(n);
      const double denom = std::log(std::max(1e-12, 1.0 - w * w * w));
      if (denom < 0) needed = static_cast<long>(std::ceil(std::log(1.0 - p.confidence) / denom));
    }
  }
  if (static_cast<int>(best.size()) < p.min_inliers) return out;

  for (int round = 0; round < p.refit_rounds; ++round) {
    Eigen::Isometry3d T;
    if (!alignRigid(target, source, best, T)) break;
    double sq;
    std::vector<int> inliers = scoreInliers(target, source, T, p.inlier_threshold_m, sq);
    if (inliers.size() < best.size()) break;
    const bool same = inliers == best;
    best = std::move(inliers);
    best_sq = sq;
    best_T = T;
    if (same) break;
  }
  out.ok = static_cast<int>(best.size()) >= p.min_inliers;
  out.T_target_source = best_T;
  out.inlier_rmse_m =
      std::sqrt(best_sq / static_cast<double>(std::max<std::size_t>(1, best.size())));
  out.inliers = std::move(best);
  return out;
}

}  // namespace mapfuse::registration
