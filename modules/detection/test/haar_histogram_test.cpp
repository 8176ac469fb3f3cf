// Histogram verification, position from depth, and the haar_histogram plugin's parameters.
#include <cmath>

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/detection/builtins.hpp"
#include "mapfuse/detection/depth_position.hpp"
#include "mapfuse/detection/grey_histogram.hpp"
#include "mapfuse/detection/haar_histogram.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::detection {
namespace {

GrayImage ramp(int w, int h, int lo, int hi) {
  GrayImage g(w, h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      g.at(u, v) = static_cast<std::uint8_t>(lo + (hi - lo) * u / (w - 1));
  return g;
}

TEST(GreyHistogram, SimilarityOrdersByLikeness) {
  const GrayImage dark = ramp(40, 40, 10, 90), dark2 = ramp(40, 40, 15, 95),
                  light = ramp(40, 40, 160, 250);
  const auto a = greyHistogram(dark, 0, 0, 40, 40, 32), b = greyHistogram(dark2, 0, 0, 40, 40, 32),
             c = greyHistogram(light, 0, 0, 40, 40, 32);
  float sum = 0;
  for (float v : a.values) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  for (HistogramMethod m : {HistogramMethod::kCorrel, HistogramMethod::kChiSqr,
                            HistogramMethod::kIntersect, HistogramMethod::kBhattacharyya}) {
    SCOPED_TRACE(histogramMethodName(m));
    EXPECT_NEAR(histogramSimilarity(a, a, m), 1.0, 1e-6);
    EXPECT_GT(histogramSimilarity(a, b, m), histogramSimilarity(a, c, m));
  }
  EXPECT_NEAR(histogramSimilarity(a, c, HistogramMethod::kIntersect), 0.0, 1e-6);
}

TEST(GreyHistogram, TemplateRoundTripsAndTakesTheBestAppearance) {
  const std::vector<GrayImage> crops{ramp(20, 30, 10, 90), ramp(20, 30, 12, 92),
                                     ramp(20, 30, 160, 250)};
  const auto t = buildHistogramTemplate(crops, {1, 1, 2}, 16, 1.0, 0.98);
  ASSERT_EQ(t.templates.size(), 2u);
  test::TempDir dir;
  const std::string path = (dir / "t.yaml").string();
  saveHistogramTemplate(t, path);
  const auto u = loadHistogramTemplate(path);
  ASSERT_EQ(u.templates.size(), 2u);
  EXPECT_EQ(u.bins, 16);
  EXPECT_EQ(u.suggested_threshold.count("correl"), 1u);
  const auto light = greyHistogram(ramp(20, 30, 160, 250), 0, 0, 20, 30, 16);
  EXPECT_NEAR(u.similarity(light, HistogramMethod::kCorrel), 1.0, 1e-5);
  EXPECT_THROW(loadHistogramTemplate((dir / "missing.yaml").string()), IoError);
}

TEST(DepthPosition, RecoversTheBodyCentreBehindTheSurface) {
  // A robot whose front surface is at 2.0 m fills the middle of its box; the gaps show a wall at
  // 4.0 m, and a few pixels have no depth.
  const Intrinsics k = Intrinsics::kinectV1();
  DepthImage depth(640, 480, 4.0f);
  const int x = 300, y = 200, w = 60, h = 80;
  for (int v = y; v < y + h; ++v)
    for (int u = x; u < x + w; ++u) {
      const bool gap = (u - x) % 10 < 3;  // posts and plates: background seen through
      depth.at(u, v) = gap ? 4.0f : 2.0f + 0.01f * static_cast<float>((u + v) % 3 - 1);
      if ((u * 7 + v) % 13 == 0) depth.at(u, v) = 0.f;
    }
  DepthPositionParams p;
  const auto r = positionFromDepth(depth, k, x, y, w, h, p);
  ASSERT_TRUE(r.ok) << r.reason;
  const Eigen::Vector3d ray = k.backProject(x + 0.5 * (w - 1), y + 0.5 * (h - 1), 1.0).normalized();
  const Eigen::Vector3d expected =
      k.backProject(x + 0.5 * (w - 1), y + 0.5 * (h - 1), 2.0) + p.body_radius_m * ray;
  EXPECT_LT((r.position_camera - expected).norm(), 0.02);
  // Uncertainty: positive definite, larger along the ray than across at this range.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(r.covariance);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  EXPECT_GT(ray.dot(r.covariance * ray), 0.03 * 0.03);

  DepthImage empty(640, 480, 0.f);
  const auto none = positionFromDepth(empty, k, x, y, w, h, p);
  EXPECT_FALSE(none.ok);
  EXPECT_FALSE(none.reason.empty());
}

TEST(HaarHistogram, DefaultsAreTheMeasuredTradeOff) {
  // docs/detection.md "Speed": 2x reduced search image, 1.1 pyramid step, size-vs-depth check.
  const HaarHistogramParams p;
  EXPECT_EQ(p.downscale, 2);
  EXPECT_DOUBLE_EQ(p.scale_factor, 1.1);
  EXPECT_EQ(p.min_neighbors, 3);
  EXPECT_EQ(p.min_height_px, 48);
  EXPECT_TRUE(p.check_size);
  EXPECT_DOUBLE_EQ(p.min_size_ratio, 0.8);
  EXPECT_DOUBLE_EQ(p.max_size_ratio, 1.6);
  EXPECT_DOUBLE_EQ(p.min_similarity, 0.35);
  EXPECT_EQ(p.validate(), "");
  HaarHistogramParams q = p;
  q.downscale = 3;
  EXPECT_NE(q.validate(), "");
  q = p;
  q.max_size_ratio = 0.5;
  EXPECT_NE(q.validate(), "");
}

TEST(HaarHistogram, SizeRatioIsPinhole) {
  // 0.47 m at 2 m with fy 525 spans 123.4 px; the cascade's box with its margin is ~1.25 of it.
  EXPECT_NEAR(depthSizeRatio(123, 2.0, 525.0, 0.47), 0.997, 1e-3);
  EXPECT_NEAR(depthSizeRatio(154, 2.0, 525.0, 0.47), 1.248, 1e-3);
  // A 60 px box 4.5 m away would be a 1.1 m tall object: implausible.
  EXPECT_GT(depthSizeRatio(130, 4.5, 525.0, 0.47), 1.8);
}

TEST(HaarHistogram, ParamsAreValidatedByName) {
  PluginRegistry registry;
  registerBuiltins(registry);
  ASSERT_TRUE(registry.of<Detector>().has("haar_histogram"));
  const Config bad_method = Config::fromString("{histogram_method: cosine}", "p.yaml");
  StageSpec spec{"haar_histogram", bad_method.root(), bad_method.root()};
  try {
    registry.of<Detector>().create(bad_method, spec);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bhattacharyya"), std::string::npos) << e.what();
  }
  const Config bad_scale = Config::fromString("{scale_factor: 0.9}", "p.yaml");
  StageSpec spec2{"haar_histogram", bad_scale.root(), bad_scale.root()};
  EXPECT_THROW(registry.of<Detector>().create(bad_scale, spec2), ConfigError);
  const Config missing = Config::fromString("{cascade_path: /nonexistent/c.xml}", "p.yaml");
  StageSpec spec3{"haar_histogram", missing.root(), missing.root()};
  EXPECT_THROW(registry.of<Detector>().create(missing, spec3), IoError);
}

}  // namespace
}  // namespace mapfuse::detection
