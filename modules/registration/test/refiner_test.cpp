// Every registered refiner, one parameterised fixture (STYLE §13): known motions on a real
// 7-Scenes pair and on an exact synthetic scene, failure statuses, determinism.
#include <gtest/gtest.h>

#include "mapfuse/registration/builtins.hpp"
#include "mapfuse/registration/refiner.hpp"
#include "mapfuse/test/support.hpp"
#include "test_frames.hpp"

namespace mapfuse {
namespace {

std::vector<std::string> refinerTypes() {
  PluginRegistry registry;
  registration::registerBuiltins(registry);
  return registry.of<Refiner>().types();
}

Eigen::Isometry3d perturbation(double t_m, double angle_deg) {
  Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
  P.linear() = expSO3(Eigen::Vector3d(1, -2, 1).normalized() * angle_deg * M_PI / 180.0);
  P.translation() = Eigen::Vector3d(2, 1, -1).normalized() * t_m;
  return P;
}

class RefinerPlugin : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { registration::registerBuiltins(registry_); }
  std::unique_ptr<Refiner> make() const { return registry_.of<Refiner>().create(GetParam()); }
  PluginRegistry registry_;
};

TEST_P(RefinerPlugin, ImprovesPerturbedGroundTruthOnRealFrames) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  const Eigen::Isometry3d gt = test::relativeGroundTruth(target, source);
  const Eigen::Isometry3d guess = gt * perturbation(0.03, 2.0);
  const auto refiner = make();
  const RegistrationResult r = refiner->refine(target, source, guess);
  ASSERT_TRUE(r.ok()) << toString(r.status) << ": " << r.message;
  const auto [dt, dr] = test::poseError(r.T_target_source, gt);
  // The ground truth is KinectFusion's own estimate; depth registration agrees to about 1 cm.
  EXPECT_LT(dt, 0.01) << GetParam();
  EXPECT_LT(dr, 0.6) << GetParam();
  EXPECT_GT(r.fitness, 0.5);
  EXPECT_LT(r.inlier_rmse_m, 0.012);
  EXPECT_GT(r.iterations, 0);
  EXPECT_GT(r.time.preprocess_ms, 0.0);
  // Information: symmetric positive definite, translation block in 1/m^2 well above 1/(1 cm)^2.
  EXPECT_LT((r.information - r.information.transpose()).norm(), 1e-6 * r.information.norm());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(r.information).eigenvalues().minCoeff(), 0.0);
  EXPECT_GT(r.information(0, 0), 1e4);
}

TEST_P(RefinerPlugin, RecoversExactMotionOnSyntheticScene) {
  const Eigen::Isometry3d T_target_source = perturbation(0.04, 3.0);
  const Frame target = test::renderSyntheticDepth(Eigen::Isometry3d::Identity());
  const Frame source = test::renderSyntheticDepth(T_target_source);
  const RegistrationResult r = make()->refine(target, source, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(r.ok()) << toString(r.status) << ": " << r.message;
  const auto [dt, dr] = test::poseError(r.T_target_source, T_target_source);
  // Voxel centroids of two views do not coincide exactly; millimetres remain.
  EXPECT_LT(dt, 0.004) << GetParam();
  EXPECT_LT(dr, 0.2) << GetParam();
}

TEST_P(RefinerPlugin, KeepsAnAlreadyGoodGuess) {
  const Eigen::Isometry3d T_target_source = perturbation(0.02, 1.0);
  const Frame target = test::renderSyntheticDepth(Eigen::Isometry3d::Identity());
  const Frame source = test::renderSyntheticDepth(T_target_source);
  const RegistrationResult r = make()->refine(target, source, T_target_source);
  ASSERT_TRUE(r.ok());
  EXPECT_LT(test::poseError(r.T_target_source, T_target_source).first, 0.004);
}

TEST_P(RefinerPlugin, PreparedFramesAreReusableAndDeterministic) {
  const Frame target = test::renderSyntheticDepth(Eigen::Isometry3d::Identity());
  const Frame source = test::renderSyntheticDepth(perturbation(0.03, 2.0));
  const auto refiner = make();
  const RefinerFrame t = refiner->prepare(target), s = refiner->prepare(source);
  EXPECT_EQ(t.refiner(), GetParam());
  EXPECT_EQ(t.status(), RegistrationStatus::kOk);
  EXPECT_GT(t.pointCount(), 1000u);
  const RegistrationResult a = refiner->refine(t, s, Eigen::Isometry3d::Identity());
  const RegistrationResult b = refiner->refine(t, s, Eigen::Isometry3d::Identity());
  EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix());
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST_P(RefinerPlugin, MissingDepthGivesStatusNotCrash) {
  const Frame target = test::renderSyntheticDepth(Eigen::Isometry3d::Identity());
  Frame empty = target;
  empty.depth = DepthImage(640, 480, 0.f);
  const auto refiner = make();
  EXPECT_EQ(refiner->prepare(empty).status(), RegistrationStatus::kNoDepth);
  EXPECT_EQ(refiner->refine(target, empty, Eigen::Isometry3d::Identity()).status,
            RegistrationStatus::kNoDepth);
  empty.depth = DepthImage();
  EXPECT_EQ(refiner->refine(empty, target, Eigen::Isometry3d::Identity()).status,
            RegistrationStatus::kInvalidInput);
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(refiner->refine(target, target, nan), InputError);
}

TEST_P(RefinerPlugin, RefusesFramesPreparedByAnotherRefiner) {
  const Frame target = test::renderSyntheticDepth(Eigen::Isometry3d::Identity());
  for (const auto& other : refinerTypes()) {
    if (other == GetParam()) continue;
    const auto foreign = registry_.of<Refiner>().create(other)->prepare(target);
    const auto refiner = make();
    const RegistrationResult r =
        refiner->refine(foreign, refiner->prepare(target), Eigen::Isometry3d::Identity());
    EXPECT_EQ(r.status, RegistrationStatus::kInvalidInput);
  }
}

INSTANTIATE_TEST_SUITE_P(AllRegistered, RefinerPlugin, ::testing::ValuesIn(refinerTypes()),
                         [](const auto& info) { return info.param; });

TEST(Refiner, RegistersTheThreeRefiners) {
  EXPECT_EQ(refinerTypes(), (std::vector<std::string>{"fast_gicp", "gicp", "icp"}));
}

}  // namespace
}  // namespace mapfuse
