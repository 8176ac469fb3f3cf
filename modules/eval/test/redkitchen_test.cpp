// ATE/RPE on the real 7-Scenes redkitchen ground truth (1000 KinectFusion poses, 30 Hz, frame i at
// i/30 s; see the data README). The 4x4 files are parsed here so eval's tests need only core.
#include <cstdio>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/eval/trajectory_eval.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::eval {
namespace {

Trajectory readSevenScenesPoses(const std::filesystem::path& dir) {
  Trajectory traj;
  for (int i = 0;; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame-%06d.pose.txt", i);
    std::ifstream in(dir / name);
    if (!in) break;
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) in >> M(r, c);
    }
    EXPECT_TRUE(in) << name;
    StampedPose p;
    p.timestamp_s = i / 30.0;
    p.T_world_camera.matrix() = M;
    p.T_world_camera = orthonormalized(p.T_world_camera);  // the files carry ~1e-7 rounding
    traj.push_back(p);
  }
  return traj;
}

class RedKitchen : public ::testing::Test {
 protected:
  void SetUp() override {
    MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
    gt_ = readSevenScenesPoses(dir);
    ASSERT_EQ(gt_.size(), 1000u);
  }
  Trajectory gt_;
};

TEST_F(RedKitchen, AgainstItselfIsZero) {
  AteOptions o;
  o.alignment = Alignment::kNone;
  const AteResult ate = computeAte(gt_, gt_, o);
  EXPECT_EQ(ate.matched, 1000u);
  EXPECT_EQ(ate.translation_m.rmse, 0.0);
  EXPECT_LT(computeAte(gt_, gt_).translation_m.rmse, 1e-12);
  const RpeResult rpe = computeRpe(gt_, gt_);
  EXPECT_EQ(rpe.translation_m.count, 999u);
  EXPECT_LT(rpe.translation_m.max, 1e-12);
  EXPECT_LT(rpe.rotation_deg.max, 1e-5);
}

TEST_F(RedKitchen, PerturbedCopyInAnotherFrame) {
  // The estimate: another world frame, 4 ms clock offset, every position moved by exactly 2 cm.
  Eigen::Isometry3d T_gt_est = Eigen::Isometry3d::Identity();
  T_gt_est.linear() = expSO3(Eigen::Vector3d(0.1, 0.2, 1.0));
  T_gt_est.translation() = Eigen::Vector3d(0.5, -2.0, 1.0);
  std::mt19937 rng(2024);
  std::normal_distribution<double> n(0.0, 1.0);
  Trajectory est = gt_;
  for (auto& p : est) {
    p.timestamp_s += 0.004;
    p.T_world_camera.translation() += 0.02 * Eigen::Vector3d{n(rng), n(rng), n(rng)}.normalized();
  }
  AteOptions none;
  none.alignment = Alignment::kNone;
  EXPECT_NEAR(computeAte(gt_, est, none).translation_m.rmse, 0.02, 1e-9);

  for (auto& p : est) p.T_world_camera = T_gt_est.inverse() * p.T_world_camera;
  const AteResult ate = computeAte(gt_, est);
  EXPECT_EQ(ate.matched, 1000u);
  EXPECT_LE(ate.translation_m.rmse, 0.02);
  EXPECT_GT(ate.translation_m.rmse, 0.019);
  // 2 cm of noise over a trajectory that spans ~1 m in its thinnest direction leaves the fitted
  // rotation within a few tenths of a degree (measured: 0.16 deg, 5 mm at the world origin).
  EXPECT_LT((ate.transform.T_gt_est.translation() - T_gt_est.translation()).norm(), 0.015);
  EXPECT_LT(rotationAngle(ate.transform.T_gt_est.inverse() * T_gt_est), 0.5 * M_PI / 180.0);
  EXPECT_LT(ate.rotation_deg.max, 0.5);

  // Frame-to-frame the 2 cm perturbations of two poses add up: E|a - b|^2 = 2 (0.02)^2.
  const RpeResult rpe = computeRpe(gt_, est);
  EXPECT_NEAR(rpe.translation_m.rmse, 0.02 * std::sqrt(2.0), 0.002);
  EXPECT_LT(rpe.rotation_deg.max, 1e-5);

  // A monocular-style estimate: scaled by 0.6; sim3 recovers 1/0.6.
  Trajectory scaled = est;
  for (auto& p : scaled) p.T_world_camera.translation() *= 0.6;
  AteOptions sim;
  sim.alignment = Alignment::kSim3;
  const AteResult s = computeAte(gt_, scaled, sim);
  EXPECT_NEAR(s.transform.scale, 1.0 / 0.6, 0.005);
  EXPECT_NEAR(s.translation_m.rmse, ate.translation_m.rmse, 1e-3);
}

}  // namespace
}  // namespace mapfuse::eval
