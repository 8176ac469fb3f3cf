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

namespace {

GrayImage toGrey(const ColorImage& c) {
  const cv::Mat rgb(c.height(), c.width(), CV_8UC3, const_cast<std::uint8_t*>(c.data()));
  GrayImage grey(c.width(), c.height());
  cv::Mat g(grey.height(), grey.width(), CV_8UC1, grey.data());
  cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
  return grey;
}

/// The cascade's boxes (in full-image pixels) and each one's neighbour count.
struct CascadeHits {
  std::vector<cv::Rect> boxes;
  std::vector<int> neighbours;
};

/// The cascade may run on a 2x reduced image: OpenCV's search at scale s of the full image is
/// the search at s/2 of the reduced one, and at scales <= 2 OpenCV steps windows by 2 px, so the
/// reduced image is searched on a 4 px grid of the full image there (docs/detection.md).
CascadeHits runCascade(GrayImage& grey, cv::CascadeClassifier& cascade, std::mutex& mutex,
                       const cv::Size& win, const HaarHistogramParams& p) {
  const cv::Mat g(grey.height(), grey.width(), CV_8UC1, grey.data());
  const int ds = p.downscale;
  cv::Mat search = g;
  if (ds > 1) cv::resize(g, search, cv::Size(g.cols / ds, g.rows / ds), 0, 0, cv::INTER_AREA);
  const auto sizeFor = [&](int full_height_px) {
    const int h = std::max(win.height, full_height_px / ds);
    return cv::Size(std::max(1, h * win.width / win.height), h);
  };
  const cv::Size min_size = sizeFor(p.min_height_px);
  const cv::Size max_size = p.max_height_px > 0 ? sizeFor(p.max_height_px) : cv::Size();
  CascadeHits hits;
  {
    std::lock_guard<std::mutex> lock(mutex);
    cascade.detectMultiScale(search, hits.boxes, hits.neighbours, p.scale_factor, p.min_neighbors,
                             0, min_size, max_size);
  }
  if (ds > 1)
    for (auto& b : hits.boxes) b = cv::Rect(b.x * ds, b.y * ds, b.width * ds, b.height * ds);
  return hits;
}

struct Scored {
  cv::Rect box;
  double similarity;
  int neighbours;
  DepthPosition position;
};

/// The candidates that pass the grey-histogram check and, with check_size, the depth size
/// check; each one refused counts in `rejected`.
std::vector<Scored> verifyCandidates(const CascadeHits& hits, const GrayImage& grey,
                                     const Frame& frame, const HistogramTemplate& t,
                                     const HaarHistogramParams& p, std::size_t& rejected) {
  std::vector<Scored> scored;
  for (std::size_t i = 0; i < hits.boxes.size(); ++i) {
    const cv::Rect& b = hits.boxes[i];
    const GreyHistogram h =
        greyHistogram(grey, b.x, b.y, b.width, b.height, t.bins, t.central_fraction);
    const double s = t.similarity(h, p.histogram_method);
    if (p.verify_histogram && !(s > p.min_similarity)) {
      ++rejected;
      continue;
    }
    Scored c{b, s, i < hits.neighbours.size() ? hits.neighbours[i] : 0, {}};
    // The depth statistic is needed here only for the size check; otherwise only for the kept.
    if (p.check_size)
      c.position =
          positionFromDepth(frame.depth, frame.intrinsics, b.x, b.y, b.width, b.height, p.depth);
    if (p.check_size && c.position.ok) {
      // A robot robot_height_m tall whose centre is z away spans fy * H / z px (pinhole).
      const double ratio = depthSizeRatio(b.height, c.position.position_camera.z(),
                                          frame.intrinsics.fy, p.robot_height_m);
      if (!(ratio >= p.min_size_ratio && ratio <= p.max_size_ratio)) {
        ++rejected;
        continue;
      }
    }
    scored.push_back(std::move(c));
  }
  return scored;
}

/// Paper: the candidate with the largest similarity; without the check, the cascade's
/// strongest. At most max_detections, each with its position from depth where there is one.
std::vector<Detection> strongest(std::vector<Scored> scored, const Frame& frame,
                                 const HaarHistogramParams& p) {
  std::sort(scored.begin(), scored.end(), [&](const Scored& a, const Scored& b) {
    return p.verify_histogram ? a.similarity > b.similarity : a.neighbours > b.neighbours;
  });
  if (static_cast<int>(scored.size()) > p.max_detections)
    scored.resize(static_cast<std::size_t>(p.max_detections));
  std::vector<Detection> out;
  for (auto& s : scored) {
    if (!p.check_size)
      s.position = positionFromDepth(frame.depth, frame.intrinsics, s.box.x, s.box.y, s.box.width,
                                     s.box.height, p.depth);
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
    out.push_back(d);
  }
  return out;
}

}  // namespace

DetectionResult HaarHistogramDetector::doDetect(const Frame& frame) const {
  DetectionResult r;
  GrayImage grey = toGrey(frame.color);
  const CascadeHits hits = runCascade(grey, impl_->cascade, impl_->mutex, impl_->window, p_);
  r.candidates = hits.boxes.size();
  std::vector<Scored> scored =
      verifyCandidates(hits, grey, frame, impl_->histogram, p_, r.rejected);
  r.detections = strongest(std::move(scored), frame, p_);
  return r;
}

}  // namespace mapfuse::detection
