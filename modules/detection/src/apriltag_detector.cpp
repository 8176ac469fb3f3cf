#include "mapfuse/detection/apriltag_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <mutex>

#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>

#include "mapfuse/detection/training_data.hpp"

namespace mapfuse::detection {

std::string AprilTagParams::validate() const {
  if (!(tag_size_m > 0)) return "tag_size_m must be > 0";
  if (!(body_radius_m > 0 && body_height_m > 0))
    return "body_radius_m and body_height_m must be > 0";
  if (!(quad_decimate >= 1)) return "quad_decimate must be >= 1";
  if (!(quad_sigma >= 0)) return "quad_sigma must be >= 0";
  if (max_hamming < 0 || max_hamming > 2) return "max_hamming must be 0, 1 or 2";
  if (!(position_sigma_m > 0)) return "position_sigma_m must be > 0";
  if (max_detections < 0) return "max_detections must be >= 0";
  return "";
}

struct AprilTagDetector::Impl {
  std::mutex mutex;  // apriltag_detector_t keeps per-call state
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) tag36h11_destroy(family);
  }
};

AprilTagDetector::AprilTagDetector(Params params)
    : p_(std::move(params)), impl_(std::make_unique<Impl>()) {
  impl_->family = tag36h11_create();
  impl_->detector = apriltag_detector_create();
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, p_.max_hamming);
  apriltag_detector_t* d = impl_->detector;
  d->nthreads = 1;  // no hidden threads: several robot pipelines share the process
  d->quad_decimate = static_cast<float>(p_.quad_decimate);
  d->quad_sigma = static_cast<float>(p_.quad_sigma);
  d->refine_edges = p_.refine_edges;
  d->decode_sharpening = p_.decode_sharpening;
}

AprilTagDetector::~AprilTagDetector() = default;

namespace {

/// T_robot_tag: the tag on the robot's back (see the header for the axes).
Eigen::Isometry3d robotFromTag(const AprilTagParams& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = -Eigen::Vector3d::UnitY();
  T.linear().col(1) = -Eigen::Vector3d::UnitZ();
  T.linear().col(2) = Eigen::Vector3d::UnitX();
  T.translation() = Eigen::Vector3d(p.tag_x_m, 0, p.tag_z_m);
  return T;
}

/// The image box of the robot's bounding cylinder (its circumscribed box's 8 corners), clipped.
void robotBox(const Eigen::Isometry3d& T_camera_robot, const Intrinsics& k, const AprilTagParams& p,
              Detection& d) {
  double u0 = std::numeric_limits<double>::max(), v0 = u0, u1 = -u0, v1 = -u0;
  for (double x : {-p.body_radius_m, p.body_radius_m})
    for (double y : {-p.body_radius_m, p.body_radius_m})
      for (double z : {0.0, p.body_height_m}) {
        const Eigen::Vector3d c = T_camera_robot * Eigen::Vector3d(x, y, z);
        if (c.z() <= 0.05) continue;
        const Eigen::Vector2d uv = k.project(c);
        u0 = std::min(u0, uv.x());
        v0 = std::min(v0, uv.y());
        u1 = std::max(u1, uv.x());
        v1 = std::max(v1, uv.y());
      }
  u0 = std::clamp(u0, 0.0, k.width - 1.0);
  u1 = std::clamp(u1, 0.0, k.width - 1.0);
  v0 = std::clamp(v0, 0.0, k.height - 1.0);
  v1 = std::clamp(v1, 0.0, k.height - 1.0);
  d.x = static_cast<int>(std::floor(u0));
  d.y = static_cast<int>(std::floor(v0));
  d.width = std::max(1, static_cast<int>(std::ceil(u1)) - d.x + 1);
  d.height = std::max(1, static_cast<int>(std::ceil(v1)) - d.y + 1);
}

}  // namespace

DetectionResult AprilTagDetector::doDetect(const Frame& frame) const {
  DetectionResult r;
  GrayImage grey = toGrey(frame.color);
  image_u8_t im{grey.width(), grey.height(), grey.width(), grey.data()};
  const Intrinsics& k = frame.intrinsics;
  const Eigen::Isometry3d T_tag_robot = robotFromTag(p_).inverse();
  std::lock_guard<std::mutex> lock(impl_->mutex);
  zarray_t* found = apriltag_detector_detect(impl_->detector, &im);
  r.candidates = static_cast<std::size_t>(zarray_size(found));
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(found, i, &det);
    if (det->decision_margin < p_.min_decision_margin) {
      ++r.rejected;
      continue;
    }
    apriltag_detection_info_t info{det, p_.tag_size_m, k.fx, k.fy, k.cx, k.cy};
    apriltag_pose_t pose{nullptr, nullptr};
    estimate_tag_pose(&info, &pose);
    Eigen::Isometry3d T_camera_tag = Eigen::Isometry3d::Identity();
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) T_camera_tag.linear()(a, b) = MATD_EL(pose.R, a, b);
      T_camera_tag.translation()(a) = MATD_EL(pose.t, a, 0);
    }
    // Debian's libapriltag does not export matd_destroy; a matd_t is one calloc'd block (header
    // and data), which is all matd_destroy frees.
    std::free(pose.R);
    std::free(pose.t);
    Detection d;
    d.robot_id = det->id;
    d.score = det->decision_margin;
    d.T_camera_robot = T_camera_tag * T_tag_robot;
    d.has_position = true;
    d.position_camera = *d.T_camera_robot * Eigen::Vector3d(0, 0, p_.body_centre_z_m);
    const double z = d.position_camera.norm();
    const double s = p_.position_sigma_m * z * z;
    d.position_covariance = Eigen::Matrix3d::Identity() * s * s;
    robotBox(*d.T_camera_robot, k, p_, d);
    r.detections.push_back(d);
  }
  apriltag_detections_destroy(found);
  std::sort(r.detections.begin(), r.detections.end(),
            [](const Detection& a, const Detection& b) { return a.score > b.score; });
  if (p_.max_detections > 0 && static_cast<int>(r.detections.size()) > p_.max_detections)
    r.detections.resize(static_cast<std::size_t>(p_.max_detections));
  return r;
}

}  // namespace mapfuse::detection
