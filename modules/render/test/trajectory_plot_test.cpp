// The trajectory error plot: read back, checked for its size, the error colours along the
// estimate (blue where it is right, red where it is worst) and the grey ground truth.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/render/trajectory_plot.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::render {
namespace {

/// A 1 m circle in the x-y plane (up +z); the estimate drifts outwards to 20 cm at its end.
TrajectoryPlotData drifting() {
  TrajectoryPlotData d;
  const int n = 100;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n, e = 0.2 * i / (n - 1);
    d.ground_truth_m.emplace_back(std::cos(a), std::sin(a), 0.5);
    d.estimate_m.emplace_back((1 + e) * std::cos(a), (1 + e) * std::sin(a), 0.5);
    d.error_m.push_back(e);
  }
  d.title = "ATE 0.115 m (se3, 100 poses)";
  return d;
}

bool blueish(const cv::Vec3b& bgr) {
  return bgr[0] > 120 && bgr[2] < 80;
}
bool reddish(const cv::Vec3b& bgr) {
  return bgr[2] > 120 && bgr[0] < 80;
}
bool grey(const cv::Vec3b& bgr) {
  return bgr[0] == bgr[1] && bgr[1] == bgr[2] && bgr[0] > 100 && bgr[0] < 200;
}

/// Whether a pixel within `r` of `at` satisfies `pred`.
template <class Pred>
bool near(const cv::Mat3b& img, const Eigen::Vector2i& at, int r, Pred pred) {
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const int x = at.x() + dx, y = at.y() + dy;
      if (x >= 0 && y >= 0 && x < img.cols && y < img.rows && pred(img(y, x))) return true;
    }
  return false;
}

TEST(TrajectoryPlot, ColoursTheEstimateByItsError) {
  test::TempDir dir;
  const auto png = (dir / "ate.png").string();
  TrajectoryPlotOptions o;
  o.width_px = 640;
  o.height_px = 480;
  const TrajectoryPlotLayout layout = writeTrajectoryPlot(drifting(), png, o);
  const cv::Mat3b img = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 480);
  ASSERT_EQ(layout.estimate_px.size(), 100u);
  // The circle (2.4 m wide with the drift) fills the plot area: about 1.2 m over 200 px.
  EXPECT_GT(layout.metres_per_px, 0.004);
  EXPECT_LT(layout.metres_per_px, 0.008);
  EXPECT_TRUE(near(img, layout.estimate_px[2], 2, blueish)) << "small error not blue";
  EXPECT_TRUE(near(img, layout.estimate_px[98], 2, reddish)) << "large error not red";
  int coloured = 0, greys = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols - 120; ++x) {  // left of the colour bar
      coloured += blueish(img(y, x)) || reddish(img(y, x));
      greys += grey(img(y, x));
    }
  EXPECT_GT(coloured, 1000) << "the estimate is a line of ~1600 px";
  EXPECT_GT(greys, 500) << "the ground truth";
  // Pixels far from the trajectory stay white: the centre of the circle.
  const Eigen::Vector2i c = (layout.estimate_px[0] + layout.estimate_px[50]) / 2;
  EXPECT_EQ(img(c.y(), c.x()), cv::Vec3b(255, 255, 255));
}

TEST(TrajectoryPlot, RefusesEmptyOrMismatchedInput) {
  test::TempDir dir;
  TrajectoryPlotData d = drifting();
  d.error_m.pop_back();
  EXPECT_THROW(writeTrajectoryPlot(d, (dir / "a.png").string()), InputError);
  EXPECT_THROW(writeTrajectoryPlot(TrajectoryPlotData{}, (dir / "b.png").string()), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace mapfuse::render
