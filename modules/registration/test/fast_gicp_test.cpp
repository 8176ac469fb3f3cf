// fast_gicp kernels against brute-force oracles, and its agreement with PCL's GICP.
#include <random>

#include <gtest/gtest.h>

#include "fast_gicp_kernels.hpp"
#include "grid_cloud.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/gicp.hpp"
#include "mapfuse/test/support.hpp"
#include "test_frames.hpp"

namespace mapfuse::registration {
namespace {

Eigen::Isometry3d smallMotion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = expSO3(Eigen::Vector3d(0.01, -0.02, 0.015));
  T.translation() = Eigen::Vector3d(0.02, -0.01, 0.03);
  return T;
}

detail::GridCloud syntheticCloud(const Eigen::Isometry3d& pose) {
  const Frame f = test::renderSyntheticDepth(pose);
  detail::GridCloud c = detail::voxelizeDepth(f.depth, f.intrinsics, DepthCloudParams{});
  detail::computeGridCovariances(c, 2, 3.0f, 1e-3f);
  return c;
}

TEST(FastGicpKernels, VoxelizationKeepsOneCentroidPerVoxel) {
  const Frame f = test::renderSyntheticDepth(Eigen::Isometry3d::Identity());
  const detail::GridCloud c = syntheticCloud(Eigen::Isometry3d::Identity());
  ASSERT_GT(c.points.size(), 1000u);
  // Oracle: the point a grid cell names is the centroid of a voxel that contains the cell's pixel
  // (a centroid lies inside its own voxel: voxels are convex).
  auto voxelOf = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3i((p / c.voxel_m).array().floor().cast<int>());
  };
  int checked = 0, mismatched = 0;
  for (int v = 0; v < c.grid_h; v += 3)
    for (int u = 0; u < c.grid_w; u += 3) {
      const std::int32_t j = c.cell(u, v);
      const float z = f.depth.at(u * c.stride, v * c.stride);
      ASSERT_EQ(j >= 0, z > 0.3f && z < 5.0f);
      if (j < 0) continue;
      const Eigen::Vector3d pixel = f.intrinsics.backProject(u * c.stride, v * c.stride, z);
      const Eigen::Vector3d centroid = c.points[static_cast<std::size_t>(j)].cast<double>();
      if (voxelOf(pixel) != voxelOf(centroid)) ++mismatched;  // float vs double at a boundary
      ++checked;
    }
  EXPECT_GT(checked, 1000);
  EXPECT_LE(mismatched, checked / 200);
  // Covariances are plane-regularised: eigenvalues (eps, 1, 1) and unit normals.
  for (std::size_t i = 0; i < c.points.size(); i += 97) {
    const Eigen::Vector3f ev =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(c.covariance(i)).eigenvalues();
    EXPECT_NEAR(ev(2), 1.0f, 1e-3f);
    const float norm = c.normals[i].norm();  // unit, or zero where there is no plane
    EXPECT_TRUE(std::abs(norm - 1.0f) < 1e-4f || norm == 0.0f) << norm;
  }
}

TEST(FastGicpKernels, NormalsOfPlanesAreExact) {
  const detail::GridCloud c = syntheticCloud(Eigen::Isometry3d::Identity());
  // The back wall z = 3.013 m: normal (0, 0, -1) towards the camera, away from its edges and
  // from the slanted panel and the ball in front of it (x > -0.1 m).
  int checked = 0;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const Eigen::Vector3f& p = c.points[i];
    if (std::abs(p.z() - 3.013f) < 0.005f && p.x() > -1.2f && p.x() < -0.2f &&
        std::abs(p.y()) < 0.5f) {
      EXPECT_GT(-c.normals[i].z(), 0.999f) << p.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

/// Oracle of associateProjective: scan every grid cell of the window by its definition.
std::int32_t bruteForceWindow(const detail::GridCloud& t, const Eigen::Vector3f& p, int w,
                              float max_d2) {
  int cu, cv;
  if (!t.cellOf(p, cu, cv)) return -1;
  std::int32_t best = -1;
  float best_d2 = max_d2;
  for (std::size_t j = 0; j < t.points.size(); ++j) {
    bool in_window = false;
    for (int v = std::max(0, cv - w); v <= std::min(t.grid_h - 1, cv + w) && !in_window; ++v)
      for (int u = std::max(0, cu - w); u <= std::min(t.grid_w - 1, cu + w); ++u)
        if (t.cell(u, v) == static_cast<std::int32_t>(j)) in_window = true;
    if (!in_window) continue;
    const float d2 = (t.points[j] - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = static_cast<std::int32_t>(j);
    }
  }
  return best;
}

TEST(FastGicpKernels, ProjectiveAssociationMatchesBruteForceOracles) {
  const detail::GridCloud target = syntheticCloud(Eigen::Isometry3d::Identity());
  const detail::GridCloud source = syntheticCloud(smallMotion());
  const Eigen::Isometry3d T = smallMotion();
  const float max_d2 = 0.1f * 0.1f;
  int compared = 0, agree_nn = 0, close_pairs = 0;
  for (std::size_t i = 0; i < source.points.size(); i += 41) {
    const Eigen::Vector3f p = (T.cast<float>() * source.points[i]);
    float d2;
    const std::int32_t j = detail::associateProjective(target, p, 1, max_d2, d2);
    // Oracle 1: the definition (nearest among the window's voxels), scanned exhaustively.
    EXPECT_EQ(j, bruteForceWindow(target, p, 1, max_d2)) << i;
    // Oracle 2: the exact nearest neighbour over all target points.
    float nn_d2 = max_d2;
    std::int32_t nn = -1;
    for (std::size_t k = 0; k < target.points.size(); ++k) {
      const float dk = (target.points[k] - p).squaredNorm();
      if (dk < nn_d2) {
        nn_d2 = dk;
        nn = static_cast<std::int32_t>(k);
      }
    }
    if (j >= 0) {
      EXPECT_GE(d2, nn_d2);  // never better than the true nearest
    }
    if (nn >= 0 && nn_d2 < 0.01f * 0.01f) {
      ++close_pairs;
      if (j == nn || (j >= 0 && d2 < nn_d2 * 1.5f + 1e-6f)) ++agree_nn;
    }
    ++compared;
  }
  ASSERT_GT(compared, 300);
  ASSERT_GT(close_pairs, 200);
  // Where the surfaces overlap, the window finds the true nearest (or an equally close) voxel.
  EXPECT_GT(static_cast<double>(agree_nn) / close_pairs, 0.9);
}

TEST(FastGicpKernels, GradientMatchesNumericDifferentiation) {
  const detail::GridCloud target = syntheticCloud(Eigen::Isometry3d::Identity());
  const detail::GridCloud source = syntheticCloud(smallMotion());
  Eigen::Isometry3d T = smallMotion();
  T.translation() += Eigen::Vector3d(0.004, -0.003, 0.002);
  detail::LinearizeOptions o;
  o.max_d2 = 0.05f * 0.05f;
  const detail::GicpLinearization lin = detail::linearizeGicp(target, source, T, o);
  ASSERT_GT(lin.pairs, 1000u);
  // Translation: M does not depend on t, so d(cost)/dρ = 2 b_t exactly (associations fixed for
  // steps this small, up to the pairs whose association flips, a few per cent of the gradient).
  for (int k = 0; k < 3; ++k) {
    Vector6d e = Vector6d::Zero();
    e(k) = 1e-5;
    const double cp = detail::linearizeGicp(target, source, detail::applyLeftUpdate(T, e), o).cost;
    const double cm = detail::linearizeGicp(target, source, detail::applyLeftUpdate(T, -e), o).cost;
    const double numeric = (cp - cm) / 2e-5;
    EXPECT_NEAR(numeric, 2.0 * lin.b(k), 0.1 * std::abs(2.0 * lin.b(k)) + 1.0) << k;
  }
  // H is symmetric and positive semi-definite.
  EXPECT_LT((lin.H - lin.H.transpose()).norm(), 1e-6 * lin.H.norm());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(lin.H).eigenvalues().minCoeff(), 0.0);
}

TEST(FastGicpKernels, DepthNoiseWeighsFarPairsLessAndKeepsTheGradientExact) {
  const detail::GridCloud target = syntheticCloud(Eigen::Isometry3d::Identity());
  const detail::GridCloud source = syntheticCloud(smallMotion());
  Eigen::Isometry3d T = smallMotion();
  T.translation() += Eigen::Vector3d(0.004, -0.003, 0.002);
  detail::LinearizeOptions o;
  o.max_d2 = 0.05f * 0.05f;
  const detail::GicpLinearization plain = detail::linearizeGicp(target, source, T, o);
  o.depth_variance = 0.003f;  // (1.6e-3 / 3 cm)^2, the slam_7scenes setting
  const detail::GicpLinearization noisy = detail::linearizeGicp(target, source, T, o);
  // Same pairs; larger covariances, so a smaller cost and Hessian.
  EXPECT_EQ(noisy.pairs, plain.pairs);
  EXPECT_LT(noisy.cost, plain.cost);
  EXPECT_LT(noisy.H.trace(), plain.H.trace());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(noisy.H).eigenvalues().minCoeff(), 0.0);
  // The rays do not depend on the translation, so d(cost)/dρ = 2 b_t still holds.
  for (int k = 0; k < 3; ++k) {
    Vector6d e = Vector6d::Zero();
    e(k) = 1e-5;
    const double cp = detail::linearizeGicp(target, source, detail::applyLeftUpdate(T, e), o).cost;
    const double cm = detail::linearizeGicp(target, source, detail::applyLeftUpdate(T, -e), o).cost;
    EXPECT_NEAR((cp - cm) / 2e-5, 2.0 * noisy.b(k), 0.1 * std::abs(2.0 * noisy.b(k)) + 1.0) << k;
  }
}

TEST(FastGicpKernels, LeftToRightInformationAgreesWithPerturbation) {
  Eigen::Isometry3d T = smallMotion();
  T.translation() = Eigen::Vector3d(0.5, -0.3, 1.2);
  const Vector6d dr = (Vector6d() << 1e-6, -2e-6, 3e-6, 2e-6, 1e-6, -1e-6).finished();
  Eigen::Isometry3d right = T;
  right.linear() = T.linear() * expSO3(dr.tail<3>());
  right.translation() = T.translation() + T.linear() * dr.head<3>();
  // Find δL with Exp(δL)·T = right to first order, compare with A δR.
  const Eigen::Isometry3d L = right * T.inverse();
  Vector6d dl;
  dl.tail<3>() = logSO3(L.linear());
  dl.head<3>() = L.translation();
  Matrix6d H = Matrix6d::Identity();  // δL^T H δL == δR^T H_R δR
  const Matrix6d HR = detail::leftToRightInformation(H, T);
  EXPECT_NEAR(dl.dot(dl), dr.dot(HR * dr), 1e-4 * dl.dot(dl));
}

TEST(FastGicpKernels, ThreadsAreDeterministicAndAgree) {
  const detail::GridCloud target = syntheticCloud(Eigen::Isometry3d::Identity());
  const detail::GridCloud source = syntheticCloud(smallMotion());
  detail::LinearizeOptions o;
  const auto one = detail::linearizeGicp(target, source, smallMotion(), o);
  o.threads = 2;
  const auto a = detail::linearizeGicp(target, source, smallMotion(), o);
  const auto b = detail::linearizeGicp(target, source, smallMotion(), o);
  EXPECT_EQ(a.H, b.H);
  EXPECT_EQ(a.b, b.b);
  EXPECT_EQ(one.pairs, a.pairs);
  EXPECT_LT((one.H - a.H).norm(), 1e-6 * one.H.norm());
}

TEST(FastGicp, AgreesWithPclGicpOnRealPair) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  GicpParams pp;
  pp.max_iterations = 200;
  pp.transformation_epsilon = 1e-10;
  const RegistrationResult pcl =
      GicpRefiner(pp).refine(target, source, Eigen::Isometry3d::Identity());
  const RegistrationResult fast =
      FastGicpRefiner(FastGicpParams{}).refine(target, source, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(pcl.ok());
  ASSERT_TRUE(fast.ok()) << fast.message;
  const auto [dt, dr] = test::poseError(fast.T_target_source, pcl.T_target_source);
  EXPECT_LT(dt, 0.002);
  EXPECT_LT(dr, 0.1);
}

TEST(FastGicp, DepthNoiseModelStillRecoversRealMotion) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  const Eigen::Isometry3d gt = test::relativeGroundTruth(target, source);
  FastGicpParams p;
  p.cloud.voxel_m = 0.03;
  p.cloud.pixel_stride = 3;
  p.cloud.max_depth_m = 3.0;
  p.depth_noise = 0.0016;  // the slam_7scenes settings
  const RegistrationResult r =
      FastGicpRefiner(p).refine(target, source, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(r.ok()) << r.message;
  const auto [dt, dr] = test::poseError(r.T_target_source, gt);
  EXPECT_LT(dt, 0.01);
  EXPECT_LT(dr, 0.6);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(r.information).eigenvalues().minCoeff(), 0.0);
  p.depth_noise = -0.1;
  EXPECT_NE(p.validate().find("depth_noise"), std::string::npos);
}

TEST(FastGicp, ParamsValidateAndDefaultsArePinned) {
  FastGicpParams p;
  EXPECT_EQ(p.validate(), "");
  EXPECT_DOUBLE_EQ(p.cloud.voxel_m, 0.02);
  EXPECT_EQ(p.threads, 1);
  EXPECT_DOUBLE_EQ(p.depth_noise, 0.0);  // plain GICP unless a pipeline asks for the model
  p.threads = 0;
  EXPECT_NE(p.validate().find("threads"), std::string::npos);
}

}  // namespace
}  // namespace mapfuse::registration
