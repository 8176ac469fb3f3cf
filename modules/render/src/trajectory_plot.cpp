#include "mapfuse/render/trajectory_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::render {
namespace {

/// Two horizontal axes (perpendicular to `up`): h1 along the path's longest extent, h2 = up x h1,
/// so the plot keeps the handedness of a view from above.
std::pair<Eigen::Vector3d, Eigen::Vector3d> horizontalAxes(const std::vector<Eigen::Vector3d>& pts,
                                                           const Eigen::Vector3d& up) {
  const Eigen::Vector3d any =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d a = up.cross(any).normalized(), b = up.cross(a);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += Eigen::Vector2d(p.dot(a), p.dot(b));
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector2d q = Eigen::Vector2d(p.dot(a), p.dot(b)) - mean;
    cov += q * q.transpose();
  }
  const Eigen::Vector2d major =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvectors().col(1);
  Eigen::Vector3d h1 = (major.x() * a + major.y() * b).normalized();
  if (h1.dot(Eigen::Vector3d::Ones()) < 0) h1 = -h1;  // the same scene renders the same way round
  return {h1, up.cross(h1)};
}

/// Blue (small error) through green and yellow to red (large): OpenCV's JET, sampled at e in [0,
/// 1].
cv::Scalar errorColour(double e) {
  cv::Mat1b v(1, 1, static_cast<unsigned char>(std::clamp(e, 0.0, 1.0) * 255.0 + 0.5));
  cv::Mat3b c;
  cv::applyColorMap(v, c, cv::COLORMAP_JET);
  const cv::Vec3b bgr = c(0, 0);
  return {double(bgr[0]), double(bgr[1]), double(bgr[2])};
}

std::string metres(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), v < 0.1 ? "%.3f m" : "%.2f m", v);
  return buf;
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale, int thickness = 1) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(20, 20, 20), thickness,
              cv::LINE_AA);
}

void checkPlotInput(const TrajectoryPlotData& data, const std::string& png_path,
                    const TrajectoryPlotOptions& options) {
  if (options.width_px < 200 || options.height_px < 200 || options.width_px > 8192 ||
      options.height_px > 8192)
    throw ConfigError("trajectory plot: size must be within 200..8192 px");
  if (data.estimate_m.empty() || data.estimate_m.size() != data.error_m.size())
    throw InputError("trajectory plot '" + png_path + "': " +
                     (data.estimate_m.empty() ? std::string("no matched poses to draw")
                                              : "one error per estimated pose is needed"));
  if (!data.up.allFinite() || data.up.norm() < 1e-9)
    throw InputError("trajectory plot '" + png_path + "': the up axis must be non-zero");
}

/// The view from above: plot area below the title, left of the colour bar; equal scale on both
/// axes.
struct PlotFrame {
  static constexpr int kTop = 60, kBottom = 40, kLeft = 30, kRight = 110;
  int W = 0, H = 0;
  Eigen::Vector3d h1, h2;
  Eigen::Vector2d extent, centre;
  double m_per_px = 1;

  PlotFrame(const std::vector<Eigen::Vector3d>& all, const Eigen::Vector3d& up, int width,
            int height)
      : W(width), H(height) {
    const auto axes = horizontalAxes(all, up);
    h1 = axes.first;
    h2 = axes.second;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
    for (const auto& p : all) {
      const Eigen::Vector2d q(p.dot(h1), p.dot(h2));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    extent = (hi - lo).cwiseMax(1e-3);
    m_per_px = std::max(extent.x() / (W - kLeft - kRight), extent.y() / (H - kTop - kBottom));
    centre = 0.5 * (lo + hi);
  }

  cv::Point toPx(const Eigen::Vector3d& p) const {
    const Eigen::Vector2d q(p.dot(h1), p.dot(h2));
    // h2 up the image (rows grow downwards).
    return cv::Point(static_cast<int>(std::lround(kLeft + 0.5 * (W - kLeft - kRight) +
                                                  (q.x() - centre.x()) / m_per_px)),
                     static_cast<int>(std::lround(kTop + 0.5 * (H - kTop - kBottom) -
                                                  (q.y() - centre.y()) / m_per_px)));
  }
};

/// Ground truth as a grey line under everything; the estimate with each segment in the colour
/// of its larger end's error.
void drawPaths(const TrajectoryPlotData& data, const PlotFrame& f, double max_error, cv::Mat& img,
               TrajectoryPlotLayout& layout) {
  for (std::size_t i = 1; i < data.ground_truth_m.size(); ++i)
    cv::line(img, f.toPx(data.ground_truth_m[i - 1]), f.toPx(data.ground_truth_m[i]),
             cv::Scalar(150, 150, 150), 2, cv::LINE_AA);
  for (std::size_t i = 0; i < data.estimate_m.size(); ++i) {
    const cv::Point p = f.toPx(data.estimate_m[i]);
    layout.estimate_px.emplace_back(p.x, p.y);
    const cv::Scalar c = errorColour(data.error_m[i] / max_error);
    if (i > 0) cv::line(img, f.toPx(data.estimate_m[i - 1]), p, c, 3, cv::LINE_AA);
    if (data.estimate_m.size() == 1) cv::circle(img, p, 4, c, cv::FILLED, cv::LINE_AA);
  }
}

/// Title, legend, scale bar, colour bar.
void drawLegend(const std::string& title, const PlotFrame& f, double max_error, cv::Mat& img) {
  const int W = f.W, H = f.H, left = PlotFrame::kLeft;
  text(img, title, {left, 35}, 0.75, 2);
  cv::line(img, {left, H - 18}, {left + 30, H - 18}, cv::Scalar(150, 150, 150), 2, cv::LINE_AA);
  text(img, "ground truth", {left + 38, H - 13}, 0.5);
  const double bar_m = std::pow(10.0, std::floor(std::log10(0.25 * f.extent.maxCoeff())));
  const int bar_px = static_cast<int>(std::lround(bar_m / f.m_per_px));
  const int bx = left + 170;
  cv::line(img, {bx, H - 18}, {bx + bar_px, H - 18}, cv::Scalar(20, 20, 20), 2);
  text(img, metres(bar_m), {bx + bar_px + 8, H - 13}, 0.5);
  const int cx = W - PlotFrame::kRight + 30, cy0 = PlotFrame::kTop + 20,
            cy1 = H - PlotFrame::kBottom - 20;
  for (int y = cy0; y <= cy1; ++y)
    cv::line(img, {cx, y}, {cx + 20, y},
             errorColour(1.0 - static_cast<double>(y - cy0) / std::max(1, cy1 - cy0)), 1);
  text(img, metres(max_error), {cx - 10, cy0 - 8}, 0.45);
  text(img, "0 m", {cx - 4, cy1 + 18}, 0.45);
  text(img, "error", {cx - 6, cy0 - 26}, 0.45);
}

}  // namespace

TrajectoryPlotLayout writeTrajectoryPlot(const TrajectoryPlotData& data,
                                         const std::string& png_path,
                                         const TrajectoryPlotOptions& options) {
  checkPlotInput(data, png_path, options);
  const Eigen::Vector3d up = data.up.normalized();
  std::vector<Eigen::Vector3d> all = data.ground_truth_m;
  all.insert(all.end(), data.estimate_m.begin(), data.estimate_m.end());
  for (const auto& p : all)
    if (!p.allFinite()) throw InputError("trajectory plot '" + png_path + "': a non-finite pose");
  const PlotFrame frame(all, up, options.width_px, options.height_px);
  cv::Mat img(frame.H, frame.W, CV_8UC3, cv::Scalar(255, 255, 255));
  TrajectoryPlotLayout layout;
  layout.metres_per_px = frame.m_per_px;
  const double max_error =
      options.max_error_m > 0
          ? options.max_error_m
          : std::max(1e-9, *std::max_element(data.error_m.begin(), data.error_m.end()));
  drawPaths(data, frame, max_error, img, layout);
  drawLegend(data.title, frame, max_error, img);

  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png))
    throw IoError("trajectory plot '" + png_path + "': PNG encoding failed");
  writeFileAtomically(png_path, std::string(png.begin(), png.end()));
  return layout;
}

}  // namespace mapfuse::render
