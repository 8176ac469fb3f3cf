// The registration gate: each of its four tests rejects on its own, at its bound.
#include "mapfuse/registration/gate.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "mapfuse/core/params.hpp"

namespace mapfuse {
namespace {

RegistrationResult refined(double fitness, double rmse_m, const Eigen::Isometry3d& T) {
  RegistrationResult r;
  r.status = RegistrationStatus::kOk;
  r.fitness = fitness;
  r.inlier_rmse_m = rmse_m;
  r.T_target_source = T;
  return r;
}

RegistrationGate gate() {
  RegistrationGate g;
  g.min_inliers = 20;
  g.min_fitness = 0.3;
  g.max_rmse_m = 0.02;
  g.max_correction_m = 0.1;
  g.max_correction_deg = 5.0;
  return g;
}

TEST(RegistrationGate, KeypointsNeedTheirStatusAndEnoughInliers) {
  RegistrationResult kp;
  kp.status = RegistrationStatus::kOk;
  kp.inliers = 20;
  EXPECT_TRUE(checkKeypoints(kp, gate()).accepted());
  kp.inliers = 19;
  EXPECT_EQ(checkKeypoints(kp, gate()).verdict, GateVerdict::kTooFewInliers);
  kp.inliers = 500;
  kp.status = RegistrationStatus::kRansacFailed;
  EXPECT_EQ(checkKeypoints(kp, gate()).verdict, GateVerdict::kTooFewInliers);
}

TEST(RegistrationGate, OverlapAndStatus) {
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  EXPECT_TRUE(verifyRefinement(I, refined(0.3, 0.02, I), gate()).accepted());
  EXPECT_EQ(verifyRefinement(I, refined(0.29, 0.01, I), gate()).verdict, GateVerdict::kLowOverlap);
  EXPECT_EQ(verifyRefinement(I, refined(0.9, 0.021, I), gate()).verdict, GateVerdict::kLowOverlap);
  RegistrationResult nc = refined(0.9, 0.01, I);
  nc.status = RegistrationStatus::kNotConverged;
  EXPECT_EQ(verifyRefinement(I, nc, gate()).verdict, GateVerdict::kRefinerFailed);
  RegistrationGate lenient = gate();
  lenient.accept_not_converged = true;
  EXPECT_TRUE(verifyRefinement(I, nc, lenient).accepted());
  nc.status = RegistrationStatus::kTooFewPoints;
  EXPECT_EQ(verifyRefinement(I, nc, lenient).verdict, GateVerdict::kRefinerFailed);
}

TEST(RegistrationGate, TheCorrectionIsMeasuredFromTheGuess) {
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  guess.translation() << 1.0, 2.0, 0.0;
  guess.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // 9 cm and 4 degrees from the guess, in the guess's frame: accepted, with those figures.
  Eigen::Isometry3d near = Eigen::Isometry3d::Identity();
  near.translation() << 0.0, 0.09, 0.0;
  near.linear() =
      Eigen::AngleAxisd(4.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const GateCheck ok = verifyRefinement(guess, refined(0.5, 0.01, guess * near), gate());
  EXPECT_TRUE(ok.accepted());
  EXPECT_NEAR(ok.correction_m, 0.09, 1e-12);
  EXPECT_NEAR(ok.correction_deg, 4.0, 1e-9);
  Eigen::Isometry3d far = near;
  far.translation() << 0.0, 0.11, 0.0;
  EXPECT_EQ(verifyRefinement(guess, refined(0.5, 0.01, guess * far), gate()).verdict,
            GateVerdict::kLargeCorrection);
  Eigen::Isometry3d turned = near;
  turned.linear() =
      Eigen::AngleAxisd(6.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_EQ(verifyRefinement(guess, refined(0.5, 0.01, guess * turned), gate()).verdict,
            GateVerdict::kLargeCorrection);
  // Without a guess to agree with, only the overlap counts.
  EXPECT_TRUE(checkOverlap(refined(0.5, 0.01, guess * turned), gate()).accepted());
}

TEST(RegistrationGate, ParamsAreValidated) {
  const Config cfg = Config::fromString("g: {min_fitness: 1.5}\n", "g.yaml");
  EXPECT_THROW(parseParams<RegistrationGate>(cfg, cfg.root()["g"], "gate"), ConfigError);
  const Config ok = Config::fromString("g: {min_inliers: 40, max_rmse_m: 0.01}\n", "g.yaml");
  const auto g = parseParams<RegistrationGate>(ok, ok.root()["g"], "gate");
  EXPECT_EQ(g.min_inliers, 40);
  EXPECT_DOUBLE_EQ(g.max_rmse_m, 0.01);
  EXPECT_TRUE(std::isinf(g.max_correction_m));
}

}  // namespace
}  // namespace mapfuse
