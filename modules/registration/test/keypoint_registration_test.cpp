// Every registered keypoint_registration plugin, one parameterised fixture (STYLE §13).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "keypoint_frontend.hpp"
#include "mapfuse/registration/builtins.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/orb.hpp"
#include "mapfuse/test/support.hpp"
#include "test_frames.hpp"

namespace mapfuse {
namespace {

std::vector<std::string> keypointTypes() {
  PluginRegistry registry;
  registration::registerBuiltins(registry);
  return registry.of<KeypointRegistration>().types();
}

class KeypointPlugin : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { registration::registerBuiltins(registry_); }
  std::unique_ptr<KeypointRegistration> make() const {
    return registry_.of<KeypointRegistration>().create(GetParam());
  }
  PluginRegistry registry_;
};

TEST_P(KeypointPlugin, RecoversGroundTruthMotionBetweenRealFrames) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  ASSERT_FALSE(target.depth.empty());
  const auto reg = make();
  const RegistrationResult r = reg->registerFrames(target, source);
  ASSERT_TRUE(r.ok()) << toString(r.status) << ": " << r.message;
  const auto [dt, dr] =
      test::poseError(r.T_target_source, test::relativeGroundTruth(target, source));
  EXPECT_LT(dt, 0.03) << GetParam();
  EXPECT_LT(dr, 2.0) << GetParam();
  EXPECT_GE(r.inliers, 30u);
  EXPECT_GT(r.fitness, 0.2);
  EXPECT_LT(r.inlier_rmse_m, 0.03);
  EXPECT_GT(r.time.features_ms, 0.0);
  EXPECT_TRUE(r.information.allFinite());
  EXPECT_GT(r.information.determinant(), 0.0);
}

TEST_P(KeypointPlugin, LargerGapStillRegisters) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 110);
  const RegistrationResult r = make()->registerFrames(target, source);
  ASSERT_TRUE(r.ok()) << toString(r.status);
  const auto [dt, dr] =
      test::poseError(r.T_target_source, test::relativeGroundTruth(target, source));
  EXPECT_LT(dt, 0.05);
  EXPECT_LT(dr, 3.0);
}

TEST_P(KeypointPlugin, FeatureSetsAreReusableAndResultsDeterministic) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  const auto reg = make();
  const FeatureSet kf = reg->extract(target);
  const FeatureSet f1 = reg->extract(source), f2 = reg->extract(source);
  EXPECT_EQ(kf.extractor, GetParam());
  EXPECT_EQ(f1.descriptors, f2.descriptors);
  const RegistrationResult a = reg->match(kf, f1), b = reg->match(kf, f2);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix());
  EXPECT_EQ(a.inliers, b.inliers);
  // Matching a frame against itself gives the identity.
  const RegistrationResult self = reg->match(kf, kf);
  ASSERT_TRUE(self.ok());
  EXPECT_LT(test::poseError(self.T_target_source, Eigen::Isometry3d::Identity()).first, 1e-6);
}

TEST_P(KeypointPlugin, TexturelessFrameGivesStatusNotCrash) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame real = test::loadSevenScenes(dir, 100);
  Frame flat = real;
  flat.color = ColorImage(640, 480, 128);
  const auto reg = make();
  const FeatureSet f = reg->extract(flat);
  EXPECT_EQ(f.status, RegistrationStatus::kTooFewFeatures);
  const RegistrationResult r = reg->match(reg->extract(real), f);
  EXPECT_EQ(r.status, RegistrationStatus::kTooFewFeatures) << toString(r.status);
  EXPECT_FALSE(r.message.empty());
}

TEST_P(KeypointPlugin, MissingDepthOrColourGivesStatus) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame real = test::loadSevenScenes(dir, 100);
  Frame no_depth = real;
  no_depth.depth = DepthImage(640, 480, 0.f);
  const auto reg = make();
  EXPECT_EQ(reg->extract(no_depth).status, RegistrationStatus::kTooFewFeatures);
  no_depth.depth = DepthImage();
  EXPECT_EQ(reg->extract(no_depth).status, RegistrationStatus::kNoDepth);
  Frame no_color = real;
  no_color.color = ColorImage();
  EXPECT_EQ(reg->registerFrames(real, no_color).status, RegistrationStatus::kInvalidInput);
  Frame bad = real;
  bad.intrinsics.fx = 0;
  EXPECT_THROW(reg->extract(bad), InputError);
}

INSTANTIATE_TEST_SUITE_P(AllRegistered, KeypointPlugin, ::testing::ValuesIn(keypointTypes()),
                         [](const auto& info) { return info.param; });

TEST(KeypointRegistration, RegistersTheThreeOpenCvPlugins) {
  EXPECT_EQ(keypointTypes(), (std::vector<std::string>{"akaze", "orb", "sift"}));
}

TEST(KeypointRegistration, DefaultsArePinned) {
  const registration::OrbParams p;
  EXPECT_EQ(p.max_features, 1000);
  EXPECT_EQ(p.frontend.matcher, registration::MatcherKind::kBruteForce);
  EXPECT_FALSE(p.frontend.cross_check);  // the ratio test + RANSAC suffice; half the matching time
  EXPECT_DOUBLE_EQ(p.frontend.ransac.inlier_threshold_m, 0.03);
  EXPECT_EQ(p.frontend.refit, registration::RefitKind::kUmeyama);  // issue 3's refit: off
  EXPECT_EQ(p.validate(), "");
}

TEST(KeypointRegistration, MatcherIsChosenByNameAndUnknownNamesFail) {
  PluginRegistry registry;
  registration::registerBuiltins(registry);
  const Config cfg = Config::fromString("{type: orb, params: {matcher: flann}}");
  auto reg = registry.of<KeypointRegistration>().create(cfg, parseStageSpec(cfg, cfg.root(), "t"));
  ASSERT_NE(reg, nullptr);
  const Config bad = Config::fromString("{type: orb, params: {matcher: kdtree}}");
  EXPECT_THROW(
      registry.of<KeypointRegistration>().create(bad, parseStageSpec(bad, bad.root(), "t")),
      ConfigError);
}

TEST(KeypointRegistration, FlannMatcherAlsoRecoversMotion) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  for (const char* type : {"orb", "sift"}) {
    PluginRegistry registry;
    registration::registerBuiltins(registry);
    const Config cfg = Config::fromString(std::string("{type: ") + type +
                                          ", params: {matcher: flann, cross_check: true}}");
    auto reg =
        registry.of<KeypointRegistration>().create(cfg, parseStageSpec(cfg, cfg.root(), "t"));
    const RegistrationResult r = reg->registerFrames(target, source);
    ASSERT_TRUE(r.ok()) << type << ": " << toString(r.status);
    const auto [dt, dr] =
        test::poseError(r.T_target_source, test::relativeGroundTruth(target, source));
    EXPECT_LT(dt, 0.03) << type;
    EXPECT_LT(dr, 2.0) << type;
  }
}

TEST(KeypointRegistration, ReprojectionRefitRecoversMotionAndExportsTheInliers) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  registration::OrbParams p;
  const registration::OrbRegistration umeyama(p);
  p.frontend.refit = registration::RefitKind::kReprojection;
  const registration::OrbRegistration reprojection(p);
  const RegistrationResult a = umeyama.registerFrames(target, source);
  const RegistrationResult b = reprojection.registerFrames(target, source);
  ASSERT_TRUE(a.ok() && b.ok());
  // The same RANSAC inliers go out with either refit, in the depth camera with its focal length.
  EXPECT_EQ(a.features.pairs.size(), a.inliers);
  EXPECT_EQ(b.features.pairs.size(), b.inliers);
  EXPECT_DOUBLE_EQ(b.features.fx, target.intrinsics.fx);
  EXPECT_DOUBLE_EQ(b.features.depth_noise, p.frontend.feature_depth_noise);
  const auto [dt, dr] =
      test::poseError(b.T_target_source, test::relativeGroundTruth(target, source));
  EXPECT_LT(dt, 0.03);
  EXPECT_LT(dr, 2.0);
  EXPECT_FALSE(b.T_target_source.isApprox(a.T_target_source, 1e-9));  // the refit ran
  EXPECT_TRUE(b.information.allFinite());
  EXPECT_GT(b.information.determinant(), 0.0);
}

TEST(KeypointRegistration, ColourIntrinsicsMapKeypointsIntoTheDepthCamera) {
  // The bearing of a lifted keypoint is its colour pixel's ray: what the reprojection residuals
  // and every 3D estimate rest on (7-Scenes: colour focal ~525 px, depth 585 px).
  Frame f;
  f.intrinsics = {585.0, 585.0, 320.0, 240.0, 640, 480};
  f.color_intrinsics = f.intrinsics;
  f.depth = DepthImage(640, 480, 2.0f);
  f.color = ColorImage(640, 480, 100);
  const std::vector<cv::KeyPoint> keypoints = {cv::KeyPoint(425.0f, 345.0f, 7.0f)};
  const cv::Mat descriptors(1, 32, CV_8U, cv::Scalar(3));
  registration::KeypointFrontEndParams p;
  const FeatureSet same = registration::detail::liftFeatures(f, keypoints, descriptors, p, "orb");
  ASSERT_EQ(same.size(), 1u);
  EXPECT_NEAR(same.points[0].x() / same.points[0].z(), 105.0 / 585.0, 1e-6);
  f.color_intrinsics->fx = f.color_intrinsics->fy = 525.0;
  const FeatureSet mapped = registration::detail::liftFeatures(f, keypoints, descriptors, p, "orb");
  ASSERT_EQ(mapped.size(), 1u);
  EXPECT_NEAR(mapped.points[0].x() / mapped.points[0].z(), 105.0 / 525.0, 1e-6);
  EXPECT_NEAR(mapped.points[0].y() / mapped.points[0].z(), 105.0 / 525.0, 1e-6);
  EXPECT_FLOAT_EQ(mapped.pixels[0].x(), 425.0f);  // the colour pixel is kept as it was
  EXPECT_DOUBLE_EQ(mapped.fx, 585.0);             // residuals are in the depth camera
}

TEST(KeypointRegistration, DepthEdgeTestCanAllowForTheNoiseOfFarDepth) {
  // A flat wall 4 m away whose readings scatter like a Kinect's at that range (sigma
  // 1.6e-3 z^2 = 2.6 cm): the 3x3 window of every keypoint spans more than 4 cm, so the fixed
  // edge test drops them all, although no window straddles an edge. With the noise allowance
  // they are lifted; a real edge (1 m foreground in the window) is still refused.
  Frame f;
  f.intrinsics = {525.0, 525.0, 319.5, 239.5, 640, 480};
  f.depth = DepthImage(640, 480, 4.0f);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u)
      f.depth.at(u, v) = 4.0f + 0.025f * static_cast<float>((u + 2 * v) % 3 - 1);
  f.color = ColorImage(640, 480, 100);
  std::vector<cv::KeyPoint> keypoints;
  for (int i = 0; i < 20; ++i) keypoints.emplace_back(40.0f + 25.0f * i, 100.0f, 7.0f);
  for (int v = 299; v <= 301; ++v) f.depth.at(320, v) = 1.0f;  // a thin foreground post
  keypoints.emplace_back(321.0f, 300.0f, 7.0f);                // its window mixes 1 m and 4 m
  const cv::Mat descriptors(static_cast<int>(keypoints.size()), 32, CV_8U, cv::Scalar(3));
  registration::KeypointFrontEndParams p;
  p.min_features = 1;
  EXPECT_EQ(registration::detail::liftFeatures(f, keypoints, descriptors, p, "orb").size(), 0u);
  p.depth_edge_noise_sigmas = 5.0;  // 5 x 2.56 cm = 12.8 cm at 4 m
  const FeatureSet lifted = registration::detail::liftFeatures(f, keypoints, descriptors, p, "orb");
  EXPECT_EQ(lifted.size(), 20u);  // the wall, not the post's window
  for (const auto& q : lifted.points) EXPECT_NEAR(q.z(), 4.0f, 0.03f);
  p.depth_edge_noise_sigmas = -1.0;
  EXPECT_NE(p.validate(), "");
}

/// Blocks of 12 px, each `lo` or `hi` grey by a fixed pseudo-random pattern: corners everywhere.
void paintBlocks(ColorImage& c, int v0, int v1, std::uint8_t lo, std::uint8_t hi) {
  for (int v = v0; v < v1; ++v)
    for (int u = 0; u < c.width(); ++u) {
      const unsigned b =
          static_cast<unsigned>(u / 12) * 7919u + static_cast<unsigned>(v / 12) * 104729u;
      const std::uint8_t g = ((b * 2654435761u) >> 13) & 1u ? hi : lo;
      for (int ch = 0; ch < ColorImage::kChannels; ++ch) c.at(u, v, ch) = g;
    }
}

TEST(KeypointRegistration, KeypointsAreDetectedWhereTheDepthIs) {
  // The simulated office seen across the room: the strongest corners (posters on a wall 6 m
  // away) are beyond the sensor's range, the weaker ones (the floor) have depth. Detected over
  // the whole image, the 150 strongest keypoints are all on the far wall and none can be lifted:
  // too_few_features, and tracking falls back to geometry alone. Detected only where the depth
  // is, the budget goes to the floor.
  Frame f;
  f.intrinsics = {525.0, 525.0, 319.5, 239.5, 640, 480};
  f.color = ColorImage(640, 480, 0);
  paintBlocks(f.color, 0, 240, 0, 255);     // far wall: full contrast, no depth
  paintBlocks(f.color, 240, 480, 90, 150);  // floor: 60 grey levels, depth 2 m
  f.depth = DepthImage(640, 480, 0.0f);
  for (int v = 240; v < 480; ++v)
    for (int u = 0; u < 640; ++u) f.depth.at(u, v) = 2.0f;
  registration::OrbParams p;
  p.max_features = 150;
  p.frontend.detect_with_depth_only = false;
  const FeatureSet everywhere = registration::OrbRegistration(p).extract(f);
  EXPECT_EQ(everywhere.status, RegistrationStatus::kTooFewFeatures) << everywhere.size();
  p.frontend.detect_with_depth_only = true;
  const FeatureSet with_depth = registration::OrbRegistration(p).extract(f);
  ASSERT_EQ(with_depth.status, RegistrationStatus::kOk);
  EXPECT_GE(with_depth.size(), 50u);
  for (const auto& px : with_depth.pixels) EXPECT_GE(px.y(), 239.0f);
}

TEST(KeypointRegistration, LowContrastFramesAreDetectedAgainAtTheLowFastThreshold) {
  // Blocks 12 grey levels apart (the simulated office's walls up close): FAST at 20 finds no
  // corner, at 7 it does. A frame with enough keypoints at 20 is not detected again.
  Frame f;
  f.intrinsics = {525.0, 525.0, 319.5, 239.5, 640, 480};
  f.color = ColorImage(640, 480, 0);
  paintBlocks(f.color, 0, 480, 100, 112);
  f.depth = DepthImage(640, 480, 2.0f);
  registration::OrbParams p;
  p.max_features = 300;
  const FeatureSet at20 = registration::OrbRegistration(p).extract(f);
  EXPECT_EQ(at20.status, RegistrationStatus::kTooFewFeatures);
  p.low_fast_threshold = 7;
  const FeatureSet at7 = registration::OrbRegistration(p).extract(f);
  EXPECT_EQ(at7.status, RegistrationStatus::kOk);
  EXPECT_GE(at7.size(), 100u);
  paintBlocks(f.color, 0, 480, 0, 255);  // high contrast: the first detection is kept
  p.retry_below = 50;
  const FeatureSet strong = registration::OrbRegistration(p).extract(f);
  p.low_fast_threshold = 0;
  const FeatureSet strong_off = registration::OrbRegistration(p).extract(f);
  EXPECT_GE(strong.size(), 50u);
  EXPECT_EQ(strong.pixels, strong_off.pixels);
  p.low_fast_threshold = 20;
  EXPECT_NE(p.validate(), "");
}

TEST(KeypointRegistration, TheDetectionMaskFollowsTheColourToDepthMapping) {
  Frame f;
  f.intrinsics = {585.0, 585.0, 320.0, 240.0, 640, 480};
  f.color = ColorImage(640, 480, 100);
  f.depth = DepthImage(640, 480, 0.0f);
  f.depth.at(425, 345) = 2.0f;
  f.depth.at(600, 10) = 9.0f;  // beyond max_depth_m
  registration::KeypointFrontEndParams p;
  cv::Mat m = registration::detail::depthDetectionMask(f, p);
  ASSERT_EQ(m.rows, 480);
  ASSERT_EQ(m.cols, 640);
  EXPECT_EQ(cv::countNonZero(m), 1);
  EXPECT_EQ(m.at<std::uint8_t>(345, 425), 255);
  p.color_to_depth_offset_px = {5.0, -3.0};  // colour (420, 348) is depth (425, 345)
  m = registration::detail::depthDetectionMask(f, p);
  EXPECT_EQ(m.at<std::uint8_t>(348, 420), 255);
  EXPECT_EQ(cv::countNonZero(m), 1);
  p.color_to_depth_offset_px = {0.0, 0.0};
  f.color_intrinsics = Intrinsics{525.0, 525.0, 320.0, 240.0, 640, 480};
  m = registration::detail::depthDetectionMask(f, p);  // colour 105 * 525 / 585 + 320 px
  EXPECT_EQ(m.at<std::uint8_t>(334, 414), 255);
  p.detect_with_depth_only = false;
  EXPECT_TRUE(registration::detail::depthDetectionMask(f, p).empty());
}

TEST(KeypointRegistration, PriorGateDropsMatchesThatDisagree) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const Frame target = test::loadSevenScenes(dir, 100), source = test::loadSevenScenes(dir, 105);
  registration::OrbParams p;
  p.frontend.prior_gate_m = 0.05;
  const registration::OrbRegistration reg(p);
  const FeatureSet t = reg.extract(target), s = reg.extract(source);
  const RegistrationResult free = reg.match(t, s);
  const RegistrationResult gated = reg.match(t, s, test::relativeGroundTruth(target, source));
  ASSERT_TRUE(gated.ok());
  EXPECT_LT(gated.matches, free.matches);
  Eigen::Isometry3d wrong = Eigen::Isometry3d::Identity();
  wrong.translation() = Eigen::Vector3d(1.0, 0, 0);
  EXPECT_EQ(reg.match(t, s, wrong).status, RegistrationStatus::kTooFewMatches);
}

}  // namespace
}  // namespace mapfuse

namespace mapfuse {
namespace {

// The popcount matcher behind `matcher: bf` for binary descriptors gives what cv::BFMatcher
// gives: the same best target row and distances, ties to the lower row (ORB's 32 bytes and
// AKAZE's 61, which is not a whole number of words).
TEST(KeypointRegistration, HammingMatcherAgreesWithOpenCv) {
  for (const int bytes : {32, 61}) {
    cv::RNG rng(11);
    cv::Mat source(300, bytes, CV_8U), target(400, bytes, CV_8U);
    rng.fill(source, cv::RNG::UNIFORM, 0, 256);
    rng.fill(target, cv::RNG::UNIFORM, 0, 256);
    for (int i = 0; i < 50; ++i) source.row(i * 3).copyTo(target.row(i * 7));  // exact matches
    target.row(7).copyTo(target.row(8));                                       // a tie
    const auto ours = registration::detail::hammingKnn2(source.data, 300, target.data, 400, bytes);
    std::vector<std::vector<cv::DMatch>> knn;
    cv::BFMatcher(cv::NORM_HAMMING).knnMatch(source, target, knn, 2);
    ASSERT_EQ(ours.size(), knn.size());
    for (std::size_t i = 0; i < knn.size(); ++i) {
      ASSERT_EQ(knn[i].size(), 2u);
      EXPECT_EQ(ours[i].best, knn[i][0].trainIdx) << "row " << i << ", " << bytes << " bytes";
      EXPECT_EQ(ours[i].best_distance, static_cast<int>(knn[i][0].distance));
      EXPECT_EQ(ours[i].second_distance, static_cast<int>(knn[i][1].distance));
    }
  }
  EXPECT_TRUE(registration::detail::hammingKnn2(nullptr, 0, nullptr, 0, 32).empty());
}

}  // namespace
}  // namespace mapfuse
