// Link verification on real 7-Scenes kitchen frames: ORB keypoints + fast_gicp, the links' gate.
#include "mapfuse/fusion/link_verifier.hpp"

#include <cmath>
#include <optional>

#include <gtest/gtest.h>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/registration/fast_gicp.hpp"
#include "mapfuse/registration/orb.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::fusion {
namespace {

Frame kitchenFrame(const std::filesystem::path& dir, int index) {
  io::SevenScenesParams p;
  p.path = dir.string();
  p.range.first = p.range.last = index;
  io::SevenScenesGrabber grabber(p);
  GrabResult g = grabber.grab();
  EXPECT_EQ(g.status, GrabResult::Status::kOk);
  return std::move(g.frame);
}

RegistrationGate linkGate() {  // the links' defaults (LinkExchangeParams)
  return RegistrationGate{30, 0.3, 0.025, 0.15, 6.0, false};
}

class LinkVerifierTest : public ::testing::Test {
 protected:
  void SetUp() override {
    kitchen_ = ::mapfuse::test::dataPath("7scenes-redkitchen");
    if (kitchen_.empty()) GTEST_SKIP() << "shared data '7scenes-redkitchen' not found";
    registration::OrbParams op;
    op.max_features = 600;
    orb_ = std::make_unique<registration::OrbRegistration>(op);
    registration::FastGicpParams gp;
    gp.cloud.voxel_m = 0.03;
    gp.cloud.pixel_stride = 3;
    gicp_ = std::make_unique<registration::FastGicpRefiner>(gp);
    own_ = kitchenFrame(kitchen_, 100);
    own_features_ = orb_->extract(own_);
    own_prepared_ = gicp_->prepare(own_);
  }
  /// Verifies frame `index` against frame 100 and counts how often its refiner frame is asked.
  LinkVerification verify(int index, const RegistrationGate& gate, int* peer_asked = nullptr) {
    const Frame peer = kitchenFrame(kitchen_, index);
    const FeatureSet pf = orb_->extract(peer);
    std::optional<RefinerFrame> prepared;
    const LinkVerifier v(*orb_, *gicp_, gate);
    return v.verify(
        own_features_, [&]() -> const RefinerFrame& { return own_prepared_; }, pf,
        [&]() -> const RefinerFrame& {
          if (peer_asked) ++*peer_asked;
          if (!prepared) prepared = gicp_->prepare(peer);
          return *prepared;
        });
  }
  std::filesystem::path kitchen_;
  std::unique_ptr<KeypointRegistration> orb_;
  std::unique_ptr<Refiner> gicp_;
  Frame own_;
  FeatureSet own_features_;
  RefinerFrame own_prepared_;
};

TEST_F(LinkVerifierTest, ANearbyFrameIsVerifiedWithTheTrueRelativePose) {
  const LinkVerification v = verify(110, linkGate());
  ASSERT_TRUE(v.accepted()) << v.reason;
  EXPECT_EQ(v.reason, "verified");
  EXPECT_GE(v.inliers, 30u);
  EXPECT_GE(v.fitness, 0.3);
  EXPECT_LE(v.rmse_m, 0.025);
  // Against the dataset's poses: within 3 cm and 1.5 degrees.
  const Frame peer = kitchenFrame(kitchen_, 110);
  ASSERT_TRUE(own_.T_world_camera_gt && peer.T_world_camera_gt);
  const Eigen::Isometry3d truth = own_.T_world_camera_gt->inverse() * *peer.T_world_camera_gt;
  const Eigen::Isometry3d err = truth.inverse() * v.T_own_peer;
  EXPECT_LT(err.translation().norm(), 0.03);
  EXPECT_LT(rotationAngle(err) * 180.0 / M_PI, 1.5);
  EXPECT_TRUE(v.information.allFinite());
  EXPECT_GT(v.information.determinant(), 0.0);
}

TEST_F(LinkVerifierTest, EachBoundOfTheGateRejectsWithItsReason) {
  RegistrationGate strict_inliers = linkGate();
  strict_inliers.min_inliers = 100000;
  int asked = 0;
  const LinkVerification few = verify(110, strict_inliers, &asked);
  EXPECT_EQ(few.verdict, GateVerdict::kTooFewInliers);
  EXPECT_EQ(few.reason.rfind("too few keypoint inliers (", 0), 0u) << few.reason;
  EXPECT_EQ(asked, 0) << "no refiner frame is prepared for a pair the keypoints reject";
  EXPECT_EQ(few.fitness, 0.0);

  RegistrationGate strict_overlap = linkGate();
  strict_overlap.max_rmse_m = 1e-6;
  const LinkVerification low = verify(110, strict_overlap);
  EXPECT_EQ(low.verdict, GateVerdict::kLowOverlap);
  EXPECT_EQ(low.reason.rfind("refiner fitness ", 0), 0u) << low.reason;
  EXPECT_GT(low.fitness, 0.0);

  RegistrationGate strict_correction = linkGate();
  strict_correction.max_correction_m = 1e-9;
  const LinkVerification far = verify(110, strict_correction);
  EXPECT_EQ(far.verdict, GateVerdict::kLargeCorrection);
  EXPECT_NE(far.reason.find("refined and keypoint transforms disagree"), std::string::npos);
}

TEST_F(LinkVerifierTest, AnUnrelatedViewFailsAtTheKeypoints) {
  // Frame 700 looks at another side of the kitchen than frame 100.
  const LinkVerification v = verify(700, linkGate());
  EXPECT_FALSE(v.accepted());
  EXPECT_EQ(v.verdict, GateVerdict::kTooFewInliers) << v.reason;
}

}  // namespace
}  // namespace mapfuse::fusion
