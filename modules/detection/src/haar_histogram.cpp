#include "mapfuse/detection/haar_histogram.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <mutex>

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "mapfuse/core/error.hpp"

namespace mapfuse::detection {

std::string detectorResourceDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("MAPFUSE_RESOURCE_DIR"); env && *env)
    return (fs::path(env) / "detector").string();
#ifdef MAPFUSE_DETECTOR_SOURCE_RESOURCES
  if (fs::exists(MAPFUSE_DETECTOR_SOURCE_RESOURCES)) return MAPFUSE_DETECTOR_SOURCE_RESOURCES;
#endif
#ifdef MAPFUSE_DETECTOR_INSTALL_RESOURCES
  return MAPFUSE_DETECTOR_INSTALL_RESOURCES;
#else
  return "resources/detector";
#endif
}

double depthSizeRatio(int box_height_px, double z_m, double fy_px, double robot_height_m) {
  return box_height_px * z_m / (fy_px * robot_height_m);
}

std::string HaarHistogramParams::validate() const {
  if (!(scale_factor > 1.0)) return "scale_factor must be > 1";
  if (min_neighbors < 0) return "min_neighbors must be >= 0";
  if (min_height_px < 1) return "min_height_px must be >= 1";
  if (max_height_px != 0 && max_height_px < min_height_px)
    return "max_height_px must be 0 or >= min_height_px";
  if (max_detections < 1) return "max_detections must be >= 1";
  if (downscale != 1 && downscale != 2) return "downscale must be 1 or 2";
  if (!(robot_height_m > 0)) return "robot_height_m must be > 0";
  if (!(min_size_ratio > 0 && max_size_ratio > min_size_ratio))
    return "need 0 < min_size_ratio < max_size_ratio";
  return depth.validate();
}

struct HaarHistogramDetector::Impl {
  mutable std::mutex mutex;  // cv::CascadeClassifier keeps per-call buffers
  mutable cv::CascadeClassifier cascade;
  HistogramTemplate histogram;
  cv::Size window;
};

HaarHistogramDetector::HaarHistogramDetector(Params params)
    : p_(std::move(params)), impl_(std::make_unique<Impl>()) {
  cascade_path_ =
      p_.cascade_path.empty() ? detectorResourceDir() + "/robot_haar.xml" : p_.cascade_path;
  if (p_.template_path.empty()) {
    std::string t = cascade_path_;
    if (t.size() > 4 && t.compare(t.size() - 4, 4, ".xml") == 0) t.resize(t.size() - 4);
    template_path_ = t + "_histogram.yaml";
  } else {
    template_path_ = p_.template_path;
  }
  if (!std::filesystem::exists(cascade_path_))
    throw IoError(cascade_path_ + ": cascade file not found (haar_histogram cascade_path)");
  bool loaded = false;
  try {
    loaded = impl_->cascade.load(cascade_path_);
  } catch (const cv::Exception& e) {
    throw IoError(cascade_path_ + ": not a readable OpenCV cascade: " + e.what());
  }
  if (!loaded || impl_->cascade.empty())
    throw IoError(cascade_path_ + ": not a readable OpenCV cascade");
  impl_->window = impl_->cascade.getOriginalWindowSize();
  impl_->histogram = loadHistogramTemplate(template_path_);
}

HaarHistogramDetector::~HaarHistogramDetector() = default;

DetectionResult HaarHistogramDetector::doDetect(const Frame& frame) const {
  DetectionResult r;
  const ColorImage& c = frame.color;
  const cv::Mat rgb(c.height(), c.width(), CV_8UC3, const_cast<std::uint8_t*>(c.data()));
  GrayImage grey(c.width(), c.height());
  cv::Mat g(grey.height(), grey.width(), CV_8UC1, grey.data());
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);

  // The cascade may run on a 2x reduced image: OpenCV's search at scale s of the full image is
  // the search at s/2 of the reduced one, and at scales <= 2 OpenCV steps windows by 2 px, so the
  // reduced image is searched on a 4 px grid of the full image there (docs/detection.md).
  const int ds = p_.downscale;
  cv::Mat search = g;
  if (ds > 1) cv::resize(g, search, cv::Size(g.cols / ds, g.rows / ds), 0, 0, cv::INTER_AREA);
  const cv::Size win = impl_->window;
  const auto sizeFor = [&](int full_height_px) {
    const int h = std::max(win.height, full_height_px / ds);
    return cv::Size(std::max(1, h * win.width / win.height), h);
  };
  const cv::Size min_size = sizeFor(p_.min_height_px);
  const cv::Size max_size = p_.max_height_px > 0 ? sizeFor(p_.max_height_px) : cv::Size();
  std::vector<cv::Rect> boxes;
  std::vector<int> neighbours;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->cascade.detectMultiScale(search, boxes, neighbours, p_.scale_factor, p_.min_neighbors, 0,
                                    min_size, max_size);
  }
  if (ds > 1)
    for (auto& b : boxes) b = cv::Rect(b.x * ds, b.y * ds, b.width * ds, b.height * ds);
  r.candidates = boxes.size();

  struct Scored {
    cv::Rect box;
    double similarity;
    int neighbours;
    DepthPosition position;
  };
  std::vector<Scored> scored;
  const HistogramTemplate& t = impl_->histogram;
  const auto positionOf = [&](const cv::Rect& b) {
    return positionFromDepth(frame.depth, frame.intrinsics, b.x, b.y, b.width, b.height, p_.depth);
  };
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const cv::Rect& b = boxes[i];
    const GreyHistogram h =
        greyHistogram(grey, b.x, b.y, b.width, b.height, t.bins, t.central_fraction);
    const double s = t.similarity(h, p_.histogram_method);
    if (p_.verify_histogram && !(s > p_.min_similarity)) {
      ++r.rejected;
      continue;
    }
    Scored c{b, s, i < neighbours.size() ? neighbours[i] : 0, {}};
    // The depth statistic is needed here only for the size check; otherwise only for the kept.
    if (p_.check_size) c.position = positionOf(b);
    if (p_.check_size && c.position.ok) {
      // A robot robot_height_m tall whose centre is z away spans fy * H / z px (pinhole).
      const double ratio = depthSizeRatio(b.height, c.position.position_camera.z(),
                                          frame.intrinsics.fy, p_.robot_height_m);
      if (!(ratio >= p_.min_size_ratio && ratio <= p_.max_size_ratio)) {
        ++r.rejected;
        continue;
      }
    }
    scored.push_back(std::move(c));
  }
  // Paper: the candidate with the largest similarity; without the check, the cascade's strongest.
  std::sort(scored.begin(), scored.end(), [&](const Scored& a, const Scored& b) {
    return p_.verify_histogram ? a.similarity > b.similarity : a.neighbours > b.neighbours;
  });
  if (static_cast<int>(scored.size()) > p_.max_detections)
    scored.resize(static_cast<std::size_t>(p_.max_detections));
  for (auto& s : scored) {
    if (!p_.check_size) s.position = positionOf(s.box);
    Detection d;
    d.x = s.box.x;
    d.y = s.box.y;
    d.width = s.box.width;
    d.height = s.box.height;
    d.score = s.similarity;
    if (s.position.ok) {
      d.has_position = true;
      d.position_camera = s.position.position_camera;
      d.position_covariance = s.position.covariance;
    }
    r.detections.push_back(d);
  }
  return r;
}

}  // namespace mapfuse::detection
