#include "mapfuse/eval/trajectory_eval.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <tuple>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"
#include "synthetic.hpp"

namespace mapfuse::eval {
namespace {

using test::smoothTrajectory;
using test::someRigidTransform;
using test::transformed;

AteOptions ateWith(Alignment a) {
  AteOptions o;
  o.alignment = a;
  return o;
}

TEST(Associate, MatchesOneToOneNearestWithinTolerance) {
  const Trajectory gt = smoothTrajectory(30);
  Trajectory est = smoothTrajectory(60, 0.004, 60.0);  // twice the rate, 4 ms late
  const auto pairs = associate(gt, est);
  ASSERT_EQ(pairs.size(), gt.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    EXPECT_EQ(pairs[k].gt_index, k);
    EXPECT_EQ(pairs[k].est_index, 2 * k);  // 4 ms beats 1/60 - 4 ms
    EXPECT_NEAR(pairs[k].time_diff_s, 0.004, 1e-12);
  }
}

TEST(Associate, GreedyByTimeDifferenceLikeAssociatePy) {
  // gt 0.00 and 0.01 both want est 0.006; the closer one (0.01, 4 ms) wins, 0.00 takes est -0.012.
  Trajectory gt(2), est(2);
  gt[0].timestamp_s = 0.0;
  gt[1].timestamp_s = 0.01;
  est[0].timestamp_s = 0.006;
  est[1].timestamp_s = -0.012;
  const auto pairs = associate(gt, est);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].gt_index, 0u);
  EXPECT_EQ(pairs[0].est_index, 1u);
  EXPECT_EQ(pairs[1].gt_index, 1u);
  EXPECT_EQ(pairs[1].est_index, 0u);
}

TEST(Associate, DoesNotNeedSortedInput) {
  const Trajectory gt = smoothTrajectory(50);
  Trajectory est = smoothTrajectory(50, 0.005);
  std::mt19937 rng(3);
  std::shuffle(est.begin(), est.end(), rng);
  const auto pairs = associate(gt, est);
  ASSERT_EQ(pairs.size(), 50u);
  for (const auto& m : pairs) {
    EXPECT_NEAR(est[m.est_index].timestamp_s - gt[m.gt_index].timestamp_s, 0.005, 1e-12);
  }
}

TEST(Associate, AgreesWithBruteForceAssociatePy) {
  // Oracle: associate.py literally (all pairs, sort by |dt|, greedy), on jittery random clocks.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.015, 0.015);
  Trajectory gt(300), est(250);
  for (std::size_t i = 0; i < gt.size(); ++i) gt[i].timestamp_s = i / 30.0 + jitter(rng);
  for (std::size_t i = 0; i < est.size(); ++i) est[i].timestamp_s = i / 25.0 + jitter(rng);
  std::vector<std::tuple<double, std::size_t, std::size_t>> all;
  for (std::size_t g = 0; g < gt.size(); ++g) {
    for (std::size_t e = 0; e < est.size(); ++e) {
      const double d = std::abs(est[e].timestamp_s - gt[g].timestamp_s);
      if (d <= 0.02) all.emplace_back(d, g, e);
    }
  }
  std::sort(all.begin(), all.end());
  std::vector<bool> gu(gt.size()), eu(est.size());
  std::vector<std::pair<std::size_t, std::size_t>> expected;
  for (const auto& [d, g, e] : all) {
    if (gu[g] || eu[e]) continue;
    gu[g] = eu[e] = true;
    expected.emplace_back(g, e);
  }
  std::sort(expected.begin(), expected.end(), [&](const auto& a, const auto& b) {
    return gt[a.first].timestamp_s < gt[b.first].timestamp_s;
  });
  const auto pairs = associate(gt, est);
  ASSERT_EQ(pairs.size(), expected.size());
  EXPECT_GT(pairs.size(), 200u);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    EXPECT_EQ(pairs[k].gt_index, expected[k].first);
    EXPECT_EQ(pairs[k].est_index, expected[k].second);
  }
}

TEST(Ate, TrajectoryAgainstItselfIsExactlyZero) {
  const Trajectory gt = smoothTrajectory(100);
  const AteResult none = computeAte(gt, gt, ateWith(Alignment::kNone));
  EXPECT_EQ(none.matched, 100u);
  EXPECT_EQ(none.translation_m.rmse, 0.0);
  EXPECT_EQ(none.translation_m.max, 0.0);
  EXPECT_LT(none.rotation_deg.max, 1e-6);  // acos near 1
  for (Alignment a : {Alignment::kSE3, Alignment::kSim3}) {
    const AteResult r = computeAte(gt, gt, ateWith(a));
    EXPECT_LT(r.translation_m.max, 1e-12) << alignmentName(a);
    EXPECT_NEAR(r.transform.scale, 1.0, 1e-12);
  }
}

TEST(Ate, RigidlyTransformedCopyAlignsToZero) {
  const Trajectory gt = smoothTrajectory(150);
  const Eigen::Isometry3d T = someRigidTransform();
  const Trajectory est = transformed(gt, T.inverse());  // est lives in another world frame
  const AteResult r = computeAte(gt, est, ateWith(Alignment::kSE3));
  EXPECT_LT(r.translation_m.rmse, 1e-9);
  EXPECT_LT(r.rotation_deg.max, 1e-6);
  EXPECT_LT((r.transform.T_gt_est.matrix() - T.matrix()).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(r.transform.scale, 1.0);
  EXPECT_GT(computeAte(gt, est, ateWith(Alignment::kNone)).translation_m.rmse, 0.5);
}

TEST(Ate, WithoutAlignmentAConstantOffsetIsTheError) {
  const Trajectory gt = smoothTrajectory(80);
  Eigen::Isometry3d shift = Eigen::Isometry3d::Identity();
  shift.translation() = Eigen::Vector3d(0.3, -0.4, 0.0);  // |offset| = 0.5 m
  const AteResult r = computeAte(gt, transformed(gt, shift), ateWith(Alignment::kNone));
  EXPECT_NEAR(r.translation_m.rmse, 0.5, 1e-12);
  EXPECT_NEAR(r.translation_m.min, 0.5, 1e-12);
  EXPECT_NEAR(r.translation_m.stddev, 0.0, 1e-12);
  EXPECT_NEAR(r.rotation_deg.max, 0.0, 1e-6);
  EXPECT_LT(computeAte(gt, transformed(gt, shift)).translation_m.rmse, 1e-9);  // default se3
}

TEST(Ate, Sim3RecoversScale) {
  const Trajectory gt = smoothTrajectory(120);
  const Trajectory est = transformed(gt, someRigidTransform(), 2.5);
  const AteResult sim = computeAte(gt, est, ateWith(Alignment::kSim3));
  EXPECT_NEAR(sim.transform.scale, 1.0 / 2.5, 1e-10);
  EXPECT_LT(sim.translation_m.rmse, 1e-9);
  EXPECT_LT(sim.rotation_deg.max, 1e-6);
  EXPECT_GT(computeAte(gt, est, ateWith(Alignment::kSE3)).translation_m.rmse, 0.3);
}

TEST(Ate, NoiseOfFixedMagnitudeGivesThatRmse) {
  // Each position moved by exactly 0.05 m in a random (seeded) direction.
  const Trajectory gt = smoothTrajectory(300);
  Trajectory est = gt;
  std::mt19937 rng(42);
  std::normal_distribution<double> n(0.0, 1.0);
  for (auto& p : est) {
    p.T_world_camera.translation() += 0.05 * Eigen::Vector3d{n(rng), n(rng), n(rng)}.normalized();
  }
  const AteResult none = computeAte(gt, est, ateWith(Alignment::kNone));
  EXPECT_NEAR(none.translation_m.rmse, 0.05, 1e-12);
  EXPECT_NEAR(none.translation_m.median, 0.05, 1e-12);
  // Alignment can only lower the least-squares error.
  EXPECT_LE(computeAte(gt, est, ateWith(Alignment::kSE3)).translation_m.rmse, 0.05);
}

TEST(Ate, GaussianNoiseGivesExpectedRmse) {
  // E[|e|^2] = 3 sigma^2 per pose; the se3 fit absorbs only 6 of 3N degrees of freedom.
  const double sigma = 0.02;
  const Trajectory gt = smoothTrajectory(3000);
  Trajectory est = transformed(gt, someRigidTransform());
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, sigma);
  for (auto& p : est) p.T_world_camera.translation() += Eigen::Vector3d{n(rng), n(rng), n(rng)};
  const AteResult r = computeAte(gt, est);
  EXPECT_NEAR(r.translation_m.rmse, sigma * std::sqrt(3.0), 0.03 * sigma * std::sqrt(3.0));
  EXPECT_LT(
      (r.transform.T_gt_est.translation() - someRigidTransform().inverse().translation()).norm(),
      0.01);
}

TEST(Ate, TimestampOffsetsWithinAndOutsideTolerance) {
  const Trajectory gt = smoothTrajectory(60);
  const Trajectory late10 = smoothTrajectory(60, 0.010);
  const AteResult r = computeAte(gt, late10);
  EXPECT_EQ(r.matched, 60u);

  // At 10 Hz a 30 ms offset is 30 ms from one neighbour and 70 ms from the other.
  const Trajectory gt10 = smoothTrajectory(60, 0.0, 10.0);
  const Trajectory late30 = smoothTrajectory(60, 0.030, 10.0);
  AteOptions o;
  o.association.gt_name = "gt.txt";
  o.association.est_name = "est.txt";
  try {
    computeAte(gt10, late30, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("gt.txt"), std::string::npos) << msg;
    EXPECT_NE(msg.find("est.txt"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0.02 s"), std::string::npos) << msg;
  }
  o.association.max_time_diff_s = 0.035;
  EXPECT_EQ(computeAte(gt10, late30, o).matched, 60u);
  o.association.max_time_diff_s = 0.02;
  o.association.est_time_offset_s = -0.03;
  const AteResult shifted = computeAte(gt10, late30, o);
  EXPECT_EQ(shifted.matched, 60u);
  EXPECT_LT(shifted.translation_m.rmse, 1e-9);
}

TEST(Ate, FewerThanThreePairsNeedNoAlignment) {
  const Trajectory gt = smoothTrajectory(2);
  EXPECT_THROW(computeAte(gt, gt, ateWith(Alignment::kSE3)), InputError);
  EXPECT_THROW(computeAte(gt, gt, ateWith(Alignment::kSim3)), InputError);
  EXPECT_EQ(computeAte(gt, gt, ateWith(Alignment::kNone)).matched, 2u);
}

TEST(Ate, RejectsEmptyAndNonFiniteInput) {
  const Trajectory gt = smoothTrajectory(10);
  EXPECT_THROW(computeAte(gt, {}), InputError);
  Trajectory bad = gt;
  bad[4].T_world_camera.translation().x() = std::nan("");
  EXPECT_THROW(computeAte(gt, bad), InputError);
}

TEST(Ate, JsonCarriesSummaryAndTransform) {
  const Trajectory gt = smoothTrajectory(40);
  const nlohmann::json j =
      computeAte(gt, transformed(gt, someRigidTransform(), 2.0), ateWith(Alignment::kSim3));
  EXPECT_EQ(j["metric"], "ate");
  EXPECT_EQ(j["alignment"], "sim3");
  EXPECT_EQ(j["matched"], 40);
  EXPECT_NEAR(j["transform"]["scale"].get<double>(), 0.5, 1e-10);
  EXPECT_EQ(j["transform"]["T_gt_est"].size(), 16u);
  EXPECT_LT(j["translation_m"]["rmse"].get<double>(), 1e-9);
  EXPECT_DOUBLE_EQ(j["max_time_diff_s"].get<double>(), 0.02);
}

/// Straight line along x at `speed` m/s; the estimate drifts by `drift` per frame and turns
/// `yaw_drift` rad per frame more than the ground truth.
std::pair<Trajectory, Trajectory> driftingPair(std::size_t n, double speed,
                                               const Eigen::Vector3d& drift, double yaw_drift) {
  Trajectory gt, est;
  for (std::size_t i = 0; i < n; ++i) {
    const double k = static_cast<double>(i);
    StampedPose q;
    q.timestamp_s = k / 30.0;
    q.T_world_camera.linear() = expSO3(Eigen::Vector3d(0, 0, 0.01 * k));
    q.T_world_camera.translation() = Eigen::Vector3d(speed * k / 30.0, 0, 0);
    StampedPose p = q;
    p.T_world_camera.linear() = expSO3(Eigen::Vector3d(0, 0, (0.01 + yaw_drift) * k));
    p.T_world_camera.translation() += k * drift;
    gt.push_back(q);
    est.push_back(p);
  }
  return {gt, est};
}

TEST(Rpe, TrajectoryAgainstItselfIsZero) {
  const Trajectory gt = smoothTrajectory(100);
  const RpeResult r = computeRpe(gt, gt);
  EXPECT_EQ(r.translation_m.count, 99u);
  EXPECT_LT(r.translation_m.max, 1e-12);
  EXPECT_LT(r.rotation_deg.max, 1e-6);
}

TEST(Rpe, ConstantTranslationDriftPerFrame) {
  // E_ij = [I, R_ij^T R_i^T (j - i) d]: its translation has norm (j - i)|d| for every pair.
  const Eigen::Vector3d d(0.003, -0.004, 0.0);  // 5 mm per frame
  const auto [gt, est] = driftingPair(200, 1.0, d, 0.0);
  const RpeResult r1 = computeRpe(gt, est);
  EXPECT_EQ(r1.translation_m.count, 199u);
  EXPECT_NEAR(r1.translation_m.rmse, 0.005, 1e-12);
  EXPECT_NEAR(r1.translation_m.min, 0.005, 1e-12);
  EXPECT_LT(r1.rotation_deg.max, 1e-6);

  RpeOptions o;
  o.delta = 10;
  EXPECT_NEAR(computeRpe(gt, est, o).translation_m.median, 0.05, 1e-12);
  // The ground truth moves 1 m/s at 30 Hz: 1 s and 1 m are both 30 frames.
  o.delta = 0.999;  // (i + 30) / 30 - i / 30 may round below 1 s
  o.delta_unit = DeltaUnit::kSeconds;
  const RpeResult rs = computeRpe(gt, est, o);
  EXPECT_EQ(rs.translation_m.count, 170u);
  EXPECT_NEAR(rs.translation_m.mean, 0.15, 1e-9);
  o.delta_unit = DeltaUnit::kMetres;  // path lengths are sums of 1/30 m steps: same edge
  EXPECT_NEAR(computeRpe(gt, est, o).translation_m.max, 0.15, 1e-9);
}

TEST(Rpe, ConstantRotationDriftPerFrame) {
  const double yaw_drift = 0.5 * M_PI / 180.0;
  const auto [gt, est] = driftingPair(100, 0.0, Eigen::Vector3d::Zero(), yaw_drift);
  const RpeResult r = computeRpe(gt, est);
  EXPECT_NEAR(r.rotation_deg.rmse, 0.5, 1e-9);
  EXPECT_NEAR(r.rotation_deg.max, 0.5, 1e-9);
  EXPECT_LT(r.translation_m.max, 1e-12);
}

TEST(Rpe, IsInvariantToRigidFrameAndSim3CorrectsScale) {
  const Trajectory gt = smoothTrajectory(90);
  EXPECT_LT(computeRpe(gt, transformed(gt, someRigidTransform())).translation_m.max, 1e-9);
  const Trajectory scaled = transformed(gt, someRigidTransform(), 3.0);
  EXPECT_GT(computeRpe(gt, scaled).translation_m.rmse, 0.01);
  RpeOptions o;
  o.alignment = Alignment::kSim3;
  const RpeResult r = computeRpe(gt, scaled, o);
  EXPECT_LT(r.translation_m.max, 1e-9);
  EXPECT_NEAR(r.transform.scale, 1.0 / 3.0, 1e-10);
}

TEST(Rpe, RejectsBadDelta) {
  const Trajectory gt = smoothTrajectory(20);
  RpeOptions o;
  for (double bad : {0.0, -1.0, 1.5}) {
    o.delta = bad;
    EXPECT_THROW(computeRpe(gt, gt, o), InputError) << bad;
  }
  o.delta = 20;  // no two frames 20 apart
  EXPECT_THROW(computeRpe(gt, gt, o), InputError);
  o.delta = 1.5;
  o.delta_unit = DeltaUnit::kSeconds;
  EXPECT_THROW(computeRpe(gt, gt, o), InputError);  // the trajectory lasts 0.63 s
  EXPECT_EQ(deltaUnitFromName("m"), DeltaUnit::kMetres);
  EXPECT_THROW(deltaUnitFromName("furlongs"), ConfigError);
}

TEST(Rpe, JsonNamesDeltaAndUnit) {
  const Trajectory gt = smoothTrajectory(20);
  const nlohmann::json j = computeRpe(gt, gt);
  EXPECT_EQ(j["metric"], "rpe");
  EXPECT_EQ(j["delta_unit"], "frames");
  EXPECT_EQ(j["translation_m"]["count"], 19);
  EXPECT_EQ(j["alignment"], "none");
}

}  // namespace
}  // namespace mapfuse::eval
