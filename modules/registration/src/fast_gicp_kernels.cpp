// The Gauss-Newton linearisation of the GICP cost (Segal, Haehnel, Thrun 2009, eq. 2:
// T* = argmin Σ d^T (C_q + R C_p R^T)^-1 d, d = q - T p) with projective data association.
// Float per point, double per block of points, so long sums keep their precision.
#include <thread>
#include <vector>

#include "fast_gicp_kernels.hpp"

namespace mapfuse::registration::detail {
namespace {

void accumulateRange(const GridCloud& target, const GridCloud& source, const Eigen::Matrix3f& R,
                     const Eigen::Vector3f& t, std::size_t begin, std::size_t end,
                     const LinearizeOptions& o, GicpLinearization& out) {
  using Mat6f = Eigen::Matrix<float, 6, 6>;
  using Vec6f = Eigen::Matrix<float, 6, 1>;
  Mat6f H = Mat6f::Zero();
  Vec6f b = Vec6f::Zero();
  float cost = 0.f, inlier_sq = 0.f;
  int in_block = 0;
  auto flush = [&] {
    out.H += H.cast<double>();
    out.b += b.cast<double>();
    out.cost += cost;
    out.inlier_sq_m2 += inlier_sq;
    H.setZero();
    b.setZero();
    cost = inlier_sq = 0.f;
    in_block = 0;
  };
  const std::size_t step = static_cast<std::size_t>(o.source_step);
  const float a = 1.0f - target.plane_epsilon;
  for (std::size_t i = begin; i < end; i += step) {
    const Eigen::Vector3f pt = R * source.points[i] + t;
    float d2;
    const std::int32_t j = associateProjective(target, pt, o.window, o.max_d2, d2);
    if (j < 0) continue;
    const auto ju = static_cast<std::size_t>(j);
    // C_q + R C_p R^T with C = I - a n n^T (a = 1 - eps; n = 0 where there is no plane).
    const Eigen::Vector3f nq = target.normals[ju], np = R * source.normals[i];
    Eigen::Matrix3f C =
        Eigen::Matrix3f::Identity() * 2.0f - a * (nq * nq.transpose() + np * np.transpose());
    if (o.depth_variance > 0.f) {
      // Depth noise along each point's viewing ray (sensor model, e.g. Khoshelham & Elberink
      // 2012: sigma_z grows with z^2), so far, noisy points weigh less.
      const Eigen::Vector3f& q = target.points[ju];
      const Eigen::Vector3f p = pt - t;  // R * source point: its ray in the target frame
      const float zq2 = q.z() * q.z(), zp = source.points[i].z(), zp2 = zp * zp;
      C += (o.depth_variance * zq2 * zq2 / q.squaredNorm()) * (q * q.transpose()) +
           (o.depth_variance * zp2 * zp2 / p.squaredNorm()) * (p * p.transpose());
    }
    const Eigen::Matrix3f M = C.inverse();
    const Eigen::Vector3f r = target.points[ju] - pt;
    const Eigen::Vector3f Mr = M * r;
    // J = [-I, S] with S = [pt]x, S^T = -S:
    //   H = [[M, -M S], [S M, -S M S]],  b = J^T M r = [-M r, -S M r] = [-Mr, Mr x pt].
    Eigen::Matrix3f S;
    S << 0.f, -pt.z(), pt.y(), pt.z(), 0.f, -pt.x(), -pt.y(), pt.x(), 0.f;
    const Eigen::Matrix3f MS = M * S;
    H.topLeftCorner<3, 3>() += M;
    H.topRightCorner<3, 3>() -= MS;
    H.bottomRightCorner<3, 3>() -= S * MS;
    b.head<3>() -= Mr;
    b.tail<3>() += Mr.cross(pt);
    cost += r.dot(Mr);
    ++out.pairs;
    if (d2 < o.inlier_d2) {
      ++out.inliers;
      inlier_sq += d2;
    }
    if (++in_block == 512) flush();
  }
  flush();
}

}  // namespace

GicpLinearization linearizeGicp(const GridCloud& target, const GridCloud& source,
                                const Eigen::Isometry3d& T, const LinearizeOptions& o) {
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const std::size_t n = source.points.size();
  const int threads = std::max(1, o.threads);
  // Only the upper-right translation/rotation block is accumulated; mirrored at the end.
  if (threads == 1) {  // in place: no allocation per call
    GicpLinearization out;
    accumulateRange(target, source, R, t, 0, n, o, out);
    out.H.bottomLeftCorner<3, 3>() = out.H.topRightCorner<3, 3>().transpose();
    return out;
  }
  // Fixed chunks on multiples of the step, reduced in chunk order: deterministic.
  std::vector<GicpLinearization> parts(static_cast<std::size_t>(threads));
  const std::size_t step = static_cast<std::size_t>(o.source_step);
  const std::size_t samples = (n + step - 1) / step;
  const std::size_t per = (samples + threads - 1) / threads;
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k)
    pool.emplace_back([&, k] {
      const std::size_t b = std::min(n, k * per * step), e = std::min(n, (k + 1) * per * step);
      accumulateRange(target, source, R, t, b, e, o, parts[static_cast<std::size_t>(k)]);
    });
  accumulateRange(target, source, R, t, 0, std::min(n, per * step), o, parts[0]);
  for (auto& th : pool) th.join();
  GicpLinearization out = parts[0];
  for (std::size_t k = 1; k < parts.size(); ++k) {
    out.H += parts[k].H;
    out.b += parts[k].b;
    out.cost += parts[k].cost;
    out.pairs += parts[k].pairs;
    out.inliers += parts[k].inliers;
    out.inlier_sq_m2 += parts[k].inlier_sq_m2;
  }
  out.H.bottomLeftCorner<3, 3>() = out.H.topRightCorner<3, 3>().transpose();
  return out;
}

Eigen::Isometry3d applyLeftUpdate(const Eigen::Isometry3d& T, const Vector6d& delta) {
  const Eigen::Matrix3d dR = expSO3(delta.tail<3>());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = dR * T.linear();
  out.translation() = dR * T.translation() + delta.head<3>();
  return orthonormalized(out);
}

Matrix6d leftToRightInformation(const Matrix6d& H_left, const Eigen::Isometry3d& T) {
  // Exp(δL)·T = T·Exp(δR) to first order: φL = R φR, ρL = R ρR + [t]x R φR.
  const Eigen::Matrix3d R = T.linear();
  Matrix6d A = Matrix6d::Zero();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = skew(T.translation()) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A.transpose() * H_left * A;
}

}  // namespace mapfuse::registration::detail
