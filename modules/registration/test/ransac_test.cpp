#include <random>

#include <gtest/gtest.h>

#include "mapfuse/registration/ransac.hpp"
#include "test_frames.hpp"

namespace mapfuse::registration {
namespace {

Eigen::Isometry3d knownMotion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = expSO3(Eigen::Vector3d(0.1, -0.2, 0.15));
  T.translation() = Eigen::Vector3d(0.3, -0.1, 0.2);
  return T;
}

/// n pairs target = T·source (+ noise) where a fraction `outliers` is replaced by random points.
void makePairs(int n, double outliers, double noise, std::vector<Eigen::Vector3d>& target,
               std::vector<Eigen::Vector3d>& source) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> box(-2.0, 2.0);
  std::normal_distribution<double> gauss(0.0, noise);
  const Eigen::Isometry3d T = knownMotion();
  for (int i = 0; i < n; ++i) {
    // Braced lists: drawn left to right on every compiler (call arguments are not).
    const Eigen::Vector3d s{box(rng), box(rng), 2.0 + box(rng)};
    source.push_back(s);
    if (i < static_cast<int>(outliers * n))
      target.push_back(Eigen::Vector3d{box(rng), box(rng), 2.0 + box(rng)});
    else
      target.push_back(T * s + Eigen::Vector3d{gauss(rng), gauss(rng), gauss(rng)});
  }
}

TEST(Ransac, AlignRigidIsExactWithoutNoise) {
  std::vector<Eigen::Vector3d> t, s;
  makePairs(20, 0.0, 0.0, t, s);
  Eigen::Isometry3d T;
  ASSERT_TRUE(alignRigid(t, s, {}, T));
  const auto [dt, dr] = test::poseError(T, knownMotion());
  EXPECT_LT(dt, 1e-9);
  EXPECT_LT(dr, 1e-7);
}

TEST(Ransac, AlignRigidRejectsCollinearPoints) {
  std::vector<Eigen::Vector3d> s{{0, 0, 1}, {0, 0, 2}, {0, 0, 3}};
  std::vector<Eigen::Vector3d> t = s;
  Eigen::Isometry3d T;
  EXPECT_FALSE(alignRigid(t, s, {}, T));
}

TEST(Ransac, RecoversKnownTransformWithHalfOutliers) {
  std::vector<Eigen::Vector3d> t, s;
  makePairs(400, 0.5, 0.005, t, s);
  RansacParams p;
  p.inlier_threshold_m = 0.02;
  const RansacOutcome out = ransacRigid(t, s, p);
  ASSERT_TRUE(out.ok);
  const auto [dt, dr] = test::poseError(out.T_target_source, knownMotion());
  EXPECT_LT(dt, 0.002);
  EXPECT_LT(dr, 0.1);
  // All 200 inliers found, outliers (which are uniform in a 4 m box) essentially never.
  EXPECT_GE(out.inliers.size(), 195u);
  EXPECT_LE(out.inliers.size(), 205u);
  for (int i : out.inliers) EXPECT_GE(i, 190);  // the first 200 are the outliers
  EXPECT_NEAR(out.inlier_rmse_m, 0.005 * std::sqrt(3.0), 0.002);
}

TEST(Ransac, SameSeedSameResultOtherSeedStillCorrect) {
  std::vector<Eigen::Vector3d> t, s;
  makePairs(300, 0.5, 0.005, t, s);
  RansacParams p;
  const RansacOutcome a = ransacRigid(t, s, p), b = ransacRigid(t, s, p);
  EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix());
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.iterations, b.iterations);
  p.seed = 12345;
  const RansacOutcome c = ransacRigid(t, s, p);
  ASSERT_TRUE(c.ok);
  EXPECT_LT(test::poseError(c.T_target_source, knownMotion()).first, 0.003);
}

TEST(Ransac, AllOutliersFails) {
  std::vector<Eigen::Vector3d> t, s;
  makePairs(100, 1.0, 0.0, t, s);
  RansacParams p;
  p.min_inliers = 20;
  EXPECT_FALSE(ransacRigid(t, s, p).ok);
}

TEST(Ransac, ValidateExplains) {
  RansacParams p;
  EXPECT_EQ(p.validate(), "");
  p.confidence = 1.5;
  EXPECT_NE(p.validate().find("ransac_confidence"), std::string::npos);
}

}  // namespace
}  // namespace mapfuse::registration
