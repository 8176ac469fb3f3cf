#include "mapfuse/eval/alignment.hpp"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"

namespace mapfuse::eval {
namespace {

std::vector<Eigen::Vector3d> randomPoints(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<Eigen::Vector3d> pts(n);
  for (auto& p : pts) p = Eigen::Vector3d{u(rng), u(rng), u(rng)};
  return pts;
}

double cost(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
            const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double s) {
  double c = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i) c += (gt[i] - (s * R * est[i] + t)).squaredNorm();
  return c;
}

TEST(Alignment, NamesRoundTripAndUnknownNameListsChoices) {
  for (Alignment a : {Alignment::kNone, Alignment::kSE3, Alignment::kSim3}) {
    EXPECT_EQ(alignmentFromName(alignmentName(a)), a);
  }
  try {
    alignmentFromName("affine");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("se3, sim3"), std::string::npos) << e.what();
  }
}

TEST(Alignment, RecoversExactRigidAndSimilarityTransforms) {
  const auto est = randomPoints(50, 1);
  const Eigen::Matrix3d R = expSO3(Eigen::Vector3d(0.4, -1.1, 2.5));
  const Eigen::Vector3d t(0.3, -4.0, 1.7);
  for (double s : {1.0, 0.37, 2.9}) {
    std::vector<Eigen::Vector3d> gt;
    for (const auto& p : est) gt.push_back(s * R * p + t);
    const auto sim = umeyamaAlignment(est, gt, s == 1.0 ? Alignment::kSE3 : Alignment::kSim3);
    EXPECT_NEAR(sim.scale, s, 1e-12);
    EXPECT_LT((sim.T_gt_est.linear() - R).norm(), 1e-10);
    EXPECT_LT((sim.T_gt_est.translation() - t).norm(), 1e-10);
    EXPECT_NEAR(std::abs(sim.T_gt_est.linear().determinant() - 1.0), 0.0, 1e-12);
  }
}

TEST(Alignment, AgreesWithEigenUmeyamaOnNoisyData) {
  // Independent reference: Eigen's own implementation of the same paper.
  const auto est = randomPoints(200, 7);
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Eigen::Matrix3d R = expSO3(Eigen::Vector3d(-0.2, 0.9, 0.4));
  std::vector<Eigen::Vector3d> gt;
  for (const auto& p : est)
    gt.push_back(1.3 * R * p + Eigen::Vector3d(1, 2, 3) +
                 Eigen::Vector3d{noise(rng), noise(rng), noise(rng)});
  Eigen::Matrix3Xd src(3, est.size()), dst(3, est.size());
  for (std::size_t i = 0; i < est.size(); ++i) {
    src.col(static_cast<Eigen::Index>(i)) = est[i];
    dst.col(static_cast<Eigen::Index>(i)) = gt[i];
  }
  for (bool with_scale : {false, true}) {
    const Eigen::Matrix4d ref = Eigen::umeyama(src, dst, with_scale);
    const auto sim = umeyamaAlignment(est, gt, with_scale ? Alignment::kSim3 : Alignment::kSE3);
    Eigen::Matrix4d mine = Eigen::Matrix4d::Identity();
    mine.topLeftCorner<3, 3>() = sim.scale * sim.T_gt_est.linear();
    mine.topRightCorner<3, 1>() = sim.T_gt_est.translation();
    EXPECT_LT((mine - ref).norm(), 1e-9) << "with_scale=" << with_scale;
  }
}

TEST(Alignment, IsALeastSquaresMinimumUnderRandomPerturbations) {
  // Brute-force optimality check: no nearby (R, t, s) has a lower cost.
  const auto est = randomPoints(60, 3);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<Eigen::Vector3d> gt;
  const Eigen::Matrix3d R0 = expSO3(Eigen::Vector3d(1.0, 0.2, -0.3));
  for (const auto& p : est)
    gt.push_back(0.8 * R0 * p + Eigen::Vector3d{noise(rng), noise(rng), noise(rng)});
  for (Alignment mode : {Alignment::kSE3, Alignment::kSim3}) {
    const auto sim = umeyamaAlignment(est, gt, mode);
    const Eigen::Matrix3d R = sim.T_gt_est.linear();
    const Eigen::Vector3d t = sim.T_gt_est.translation();
    const double best = cost(est, gt, R, t, sim.scale);
    std::normal_distribution<double> step(0.0, 1e-3);
    for (int k = 0; k < 500; ++k) {
      const Eigen::Matrix3d dR = expSO3(Eigen::Vector3d{step(rng), step(rng), step(rng)});
      const Eigen::Vector3d dt{step(rng), step(rng), step(rng)};
      const double ds = mode == Alignment::kSim3 ? step(rng) : 0.0;
      EXPECT_GE(cost(est, gt, dR * R, t + dt, sim.scale + ds), best - 1e-12);
    }
  }
}

TEST(Alignment, HandlesReflectionAndPlanarPoints) {
  // Planar points mirrored: the best proper rotation is not the reflection.
  std::vector<Eigen::Vector3d> est, gt;
  for (int i = 0; i < 10; ++i) {
    est.emplace_back(std::cos(i), std::sin(2 * i), 0.0);
    gt.push_back(expSO3(Eigen::Vector3d(0, 0, 0.5)) * est.back() + Eigen::Vector3d(0, 0, 1));
  }
  const auto sim = umeyamaAlignment(est, gt, Alignment::kSE3);
  EXPECT_NEAR(sim.T_gt_est.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT((sim.T_gt_est.linear() - expSO3(Eigen::Vector3d(0, 0, 0.5))).norm(), 1e-10);
  for (auto& p : gt) p.x() = -p.x();  // a reflection cannot be matched by a rotation
  EXPECT_NEAR(umeyamaAlignment(est, gt, Alignment::kSE3).T_gt_est.linear().determinant(), 1.0,
              1e-12);
}

TEST(Alignment, RejectsTooFewOrDegeneratePoints) {
  const auto pts = randomPoints(2, 5);
  EXPECT_THROW(umeyamaAlignment(pts, pts, Alignment::kSE3), InputError);
  EXPECT_NO_THROW(umeyamaAlignment(pts, pts, Alignment::kNone));
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(umeyamaAlignment(same, randomPoints(5, 6), Alignment::kSim3), InputError);
  EXPECT_THROW(umeyamaAlignment(randomPoints(4, 1), randomPoints(5, 1), Alignment::kSE3),
               InputError);
}

}  // namespace
}  // namespace mapfuse::eval
