// The reprojection + inverse-depth motion refit (reprojection.hpp) and its use inside fast_gicp.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "fast_gicp_kernels.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/ransac.hpp"
#include "mapfuse/registration/reprojection.hpp"
#include "test_frames.hpp"

namespace mapfuse::registration {
namespace {

Eigen::Isometry3d motion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = expSO3(Eigen::Vector3d(0.02, -0.12, 0.03));
  T.translation() = Eigen::Vector3d(0.08, -0.02, 0.03);
  return T;
}

/// A Kinect-like measurement of a camera-frame point: bearing with pixel noise, depth with
/// sigma_z = c z^2 and 1 mm steps scaled by z^2 (disparity quantisation), as the sensor does.
Eigen::Vector3d measure(const Eigen::Vector3d& p, double f, double pixel_sigma, double c,
                        std::mt19937& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  const double u = f * p.x() / p.z() + pixel_sigma * n01(rng);
  const double v = f * p.y() / p.z() + pixel_sigma * n01(rng);
  double z = p.z() + c * p.z() * p.z() * n01(rng);
  const double step = 2.85e-3 * z * z;  // Kinect v1: 2.6 cm steps at 3 m
  z = step * std::round(z / step);
  return {u / f * z, v / f * z, z};
}

/// Points of a room 1-6 m deep, seen from the target and (moved by T) from the source.
FeatureConstraints scene(const Eigen::Isometry3d& T_target_source, double pixel_sigma, double c,
                         unsigned seed, int n = 150) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> depth(1.0, 6.0), lateral(-0.4, 0.4);
  FeatureConstraints f;
  f.fx = f.fy = 585.0;
  f.pixel_sigma_px = pixel_sigma;
  f.depth_noise = c;
  const Eigen::Isometry3d T_source_target = T_target_source.inverse();
  while (static_cast<int>(f.pairs.size()) < n) {
    const double z = depth(rng);
    const Eigen::Vector3d pt{lateral(rng) * z, 0.75 * lateral(rng) * z, z};
    const Eigen::Vector3d ps = T_source_target * pt;
    if (ps.z() < 0.5) continue;
    const Eigen::Vector3d mt = measure(pt, f.fx, pixel_sigma, c, rng);
    const Eigen::Vector3d ms = measure(ps, f.fx, pixel_sigma, c, rng);
    f.pairs.push_back({mt.cast<float>(), ms.cast<float>()});
  }
  return f;
}

double costAt(const FeatureConstraints& f, const Eigen::Isometry3d& T) {
  return linearizeFeatures(f, T).cost;
}

TEST(Reprojection, ResidualIsZeroAtTheTrueMotionWithoutNoise) {
  FeatureConstraints f = scene(motion(), 1e-9, 1e-12, 3, 20);
  // Without noise only the depth steps remain; take the exact points instead.
  const Eigen::Isometry3d T = motion();
  for (auto& c : f.pairs) c.target = (T * c.source.cast<double>()).cast<float>();
  f.pixel_sigma_px = 1.0;
  f.depth_noise = 1.6e-3;
  const FeatureLinearization lin = linearizeFeatures(f, T);
  EXPECT_EQ(lin.residuals, 40u);
  EXPECT_LT(lin.cost, 1e-6);
}

TEST(Reprojection, GradientMatchesNumericDifferences) {
  const FeatureConstraints f = scene(motion(), 1.0, 1.6e-3, 5, 40);
  // Away from the solution, so some residuals are beyond the Huber threshold too.
  Eigen::Isometry3d T = motion();
  T = detail::applyLeftUpdate(T,
                              (Vector6d() << 0.01, -0.02, 0.01, 0.004, 0.003, -0.002).finished());
  const FeatureLinearization lin = linearizeFeatures(f, T);
  ASSERT_GT(lin.residuals, 0u);
  ASSERT_LT(lin.inliers, lin.residuals);  // the Huber branch is exercised
  const double h = 1e-7;
  for (int k = 0; k < 6; ++k) {
    Vector6d d = Vector6d::Zero();
    d(k) = h;
    const double plus = costAt(f, detail::applyLeftUpdate(T, d));
    const double minus = costAt(f, detail::applyLeftUpdate(T, -d));
    const double numeric = (plus - minus) / (2 * h);
    // cost = sum rho(|r|^2): d cost = 2 sum w J^T r = 2 b.
    EXPECT_NEAR(2.0 * lin.b(k), numeric, 1e-4 * std::max(1.0, std::abs(numeric))) << "k=" << k;
  }
}

TEST(Reprojection, JacobiansMatchNumericDifferencesPerResidual) {
  FeatureConstraints f = scene(motion(), 1.0, 1.6e-3, 9, 1);
  f.huber = 1e9;  // plain least squares: H = J^T J exactly
  const Eigen::Isometry3d T = motion();
  const Eigen::Vector3d pt = f.pairs[0].target.cast<double>(),
                        ps = f.pairs[0].source.cast<double>();
  // Numeric J of both residual directions under the left perturbation.
  Eigen::Matrix<double, 6, 6> J;
  const double h = 1e-7;
  for (int k = 0; k < 6; ++k) {
    Vector6d d = Vector6d::Zero();
    d(k) = h;
    Eigen::Vector3d rp, rm, wp, wm;
    const Eigen::Isometry3d Tp = detail::applyLeftUpdate(T, d), Tm = detail::applyLeftUpdate(T, -d);
    ASSERT_TRUE(featureResidual(f, Tp * ps, pt, rp));
    ASSERT_TRUE(featureResidual(f, Tm * ps, pt, rm));
    ASSERT_TRUE(featureResidual(f, Tp.inverse() * pt, ps, wp));
    ASSERT_TRUE(featureResidual(f, Tm.inverse() * pt, ps, wm));
    J.block<3, 1>(0, k) = (rp - rm) / (2 * h);
    J.block<3, 1>(3, k) = (wp - wm) / (2 * h);
  }
  const Matrix6d H_numeric = J.transpose() * J;
  const FeatureLinearization lin = linearizeFeatures(f, T);
  EXPECT_LT((lin.H - H_numeric).norm(), 1e-4 * H_numeric.norm());
}

TEST(Reprojection, RecoversAKnownMotionBetterThanThe3dRefitWhenDepthIsFarAndNoisy) {
  const Eigen::Isometry3d T_true = motion();
  double t3 = 0, r3 = 0, tb = 0, rb = 0;
  const int trials = 20;
  for (int k = 0; k < trials; ++k) {
    const FeatureConstraints f = scene(T_true, 1.0, 1.6e-3, 100 + static_cast<unsigned>(k));
    std::vector<Eigen::Vector3d> tp, sp;
    for (const auto& c : f.pairs) {
      tp.push_back(c.target.cast<double>());
      sp.push_back(c.source.cast<double>());
    }
    Eigen::Isometry3d T3;
    ASSERT_TRUE(alignRigid(tp, sp, {}, T3));
    Eigen::Isometry3d Tb = T3;
    Matrix6d info;
    ASSERT_TRUE(refineByReprojection(f, Tb, 10, &info));
    EXPECT_TRUE(info.allFinite());
    const auto [et3, er3] = test::poseError(T3, T_true);
    const auto [etb, erb] = test::poseError(Tb, T_true);
    t3 += et3, r3 += er3, tb += etb, rb += erb;
  }
  // Mean over the trials: the bearings do clearly better than 3D-3D least squares at these
  // ranges (measured: translation 3.5x, rotation 1.8x lower).
  EXPECT_LT(tb, 0.5 * t3) << "3D " << t3 / trials << " m, reprojection " << tb / trials << " m";
  EXPECT_LT(rb, 0.7 * r3) << "3D " << r3 / trials << " deg, reprojection " << rb / trials;
  EXPECT_LT(tb / trials, 0.01);
}

TEST(Reprojection, FastGicpFeatureWeightDefaultsToOff) {
  EXPECT_DOUBLE_EQ(FastGicpParams{}.feature_weight, 0.0);
  FastGicpParams p;
  p.feature_weight = -1.0;
  EXPECT_NE(p.validate(), "");
}

TEST(Reprojection, RefusesTooFewPairs) {
  FeatureConstraints f = scene(motion(), 1.0, 1.6e-3, 4, 2);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  EXPECT_FALSE(refineByReprojection(f, T));
  EXPECT_TRUE(T.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(Reprojection, FastGicpIgnoresFeaturesAtZeroWeightAndUsesThemOtherwise) {
  const Eigen::Isometry3d T_scene_target = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d T_true = motion();
  const Frame target = test::renderSyntheticDepth(T_scene_target);
  const Frame source = test::renderSyntheticDepth(T_scene_target * T_true);
  FastGicpParams p;
  const FastGicpRefiner plain(p);
  const RefinerFrame t = plain.prepare(target), s = plain.prepare(source);
  const FeatureConstraints f = scene(T_true, 1.0, 1.6e-3, 11);
  const Eigen::Isometry3d guess = detail::applyLeftUpdate(
      T_true, (Vector6d() << 0.02, -0.01, 0.01, 0.01, -0.01, 0.005).finished());
  const RegistrationResult a = plain.refine(t, s, guess);
  const RegistrationResult b = plain.refine(t, s, guess, f);
  EXPECT_TRUE(a.T_target_source.isApprox(b.T_target_source, 0.0));  // bit-identical
  EXPECT_TRUE(a.information.isApprox(b.information, 0.0));
  p.feature_weight = 1.0;
  const FastGicpRefiner joint(p);
  const RefinerFrame tj = joint.prepare(target), sj = joint.prepare(source);
  const RegistrationResult c = joint.refine(tj, sj, guess, f);
  ASSERT_TRUE(c.ok()) << c.message;
  const auto [et, er] = test::poseError(c.T_target_source, T_true);
  EXPECT_LT(et, 0.01);
  EXPECT_LT(er, 0.5);
  // The features add information: the joint information dominates the geometry's alone.
  EXPECT_GT(c.information.trace(), a.information.trace());
}

TEST(Reprojection, FeaturesFixWhatAPlaneLeavesOpenToGicp) {
  // A flat wall 2 m ahead: GICP cannot see a sideways slide along it; the keypoints on the wall
  // can. Frames: the source camera is 5 cm to the right of the target camera.
  const Intrinsics K = Intrinsics::kinectV1();
  // A fronto-parallel plane looks the same from anywhere on it; 3 mm of depth noise (seeded)
  // as a real sensor has (an exact plane has no GICP residual to scale the features against).
  const auto wall = [&](unsigned seed) {
    Frame f;
    f.intrinsics = K;
    f.depth = DepthImage(640, 480);
    f.color = ColorImage(640, 480, 128);
    f.source = "wall";
    std::mt19937 noise(seed);
    std::normal_distribution<float> n(0.f, 3e-3f);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) f.depth.at(u, v) = 2.0f + n(noise);
    return f;
  };
  Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();
  T_true.translation() = Eigen::Vector3d(0.05, 0.0, 0.0);
  FeatureConstraints f;
  f.fx = K.fx;
  f.fy = K.fy;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> px(-1.5, 1.5), py(-1.0, 1.0);
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3d pt{px(rng), py(rng), 2.0};  // on the wall, target frame
    f.pairs.push_back({pt.cast<float>(), (T_true.inverse() * pt).cast<float>()});
  }
  FastGicpParams p;
  const FastGicpRefiner plain(p);
  p.feature_weight = 1.0;
  const FastGicpRefiner joint(p);
  const Frame target = wall(1), source = wall(2);
  const Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  const RegistrationResult a = plain.refine(plain.prepare(target), plain.prepare(source), guess);
  const RegistrationResult b = joint.refine(joint.prepare(target), joint.prepare(source), guess, f);
  // Geometry alone stays where it started; with the features most of the slide is found (the
  // plane's in-plane GICP terms, weight 1/2 per point against 1/(2 eps) along the normal, pull
  // the rest back: measured 45.6 of 50 mm).
  EXPECT_LT(std::abs(a.T_target_source.translation().x()), 0.005);
  EXPECT_GT(b.T_target_source.translation().x(), 0.04);
  EXPECT_LT(b.T_target_source.translation().x(), 0.052);
  const auto [et, er] = test::poseError(b.T_target_source, T_true);
  EXPECT_LT(et, 0.01);
  EXPECT_LT(er, 0.2);
}

}  // namespace
}  // namespace mapfuse::registration
