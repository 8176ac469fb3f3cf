#include "keypoint_frontend.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/registration/ransac.hpp"

namespace mapfuse::registration {

std::string KeypointFrontEndParams::validate() const {
  if (color_to_depth_offset_px.size() != 2)
    return "color_to_depth_offset_px must have two numbers [du, dv]";
  if (depth_window_px < 0 || depth_window_px > 5) return "depth_window_px must be in 0..5";
  if (!(depth_edge_max_m > 0)) return "depth_edge_max_m must be > 0";
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    return "need 0 <= min_depth_m < max_depth_m";
  if (min_features < 3) return "min_features must be >= 3";
  if (!(ratio > 0 && ratio <= 1)) return "ratio must be in (0, 1]";
  if (prior_gate_m < 0) return "prior_gate_m must be >= 0";
  return ransac.validate();
}

namespace detail {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

/// Median depth of the window around (u, v), or 0 when too few pixels are valid or the window
/// straddles a depth edge (foreground and background mixed: the lifted point would float).
float windowDepth(const DepthImage& depth, int u, int v, const KeypointFrontEndParams& p) {
  const int w = p.depth_window_px;
  if (u - w < 0 || v - w < 0 || u + w >= depth.width() || v + w >= depth.height()) return 0.f;
  float values[121];
  int n = 0;
  for (int y = v - w; y <= v + w; ++y)
    for (int x = u - w; x <= u + w; ++x) {
      const float z = depth.at(x, y);
      if (z >= p.min_depth_m && z <= p.max_depth_m) values[n++] = z;
    }
  const int size = (2 * w + 1) * (2 * w + 1);
  if (n * 2 <= size) return 0.f;
  const auto [lo, hi] = std::minmax_element(values, values + n);
  if (*hi - *lo > p.depth_edge_max_m) return 0.f;
  std::nth_element(values, values + n / 2, values + n);
  return values[n / 2];
}

}  // namespace

cv::Mat grayImage(const ColorImage& color) {
  // cv::Mat wraps the RGB buffer without copying; cvtColor writes the grey copy.
  const cv::Mat rgb(color.height(), color.width(), CV_8UC3,
                    const_cast<std::uint8_t*>(color.data()));
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  return gray;
}

FeatureSet liftFeatures(const Frame& frame, const std::vector<cv::KeyPoint>& keypoints,
                        const cv::Mat& descriptors, const KeypointFrontEndParams& p,
                        const std::string& extractor) {
  FeatureSet out;
  out.extractor = extractor;
  out.detected = keypoints.size();
  const bool binary = descriptors.depth() == CV_8U;
  out.kind = binary ? DescriptorKind::kBinary : DescriptorKind::kFloat32;
  out.descriptor_bytes = static_cast<int>(descriptors.cols * descriptors.elemSize());
  const Intrinsics& K = frame.intrinsics;
  const double du = p.color_to_depth_offset_px[0], dv = p.color_to_depth_offset_px[1];
  out.pixels.reserve(keypoints.size());
  out.points.reserve(keypoints.size());
  out.descriptors.reserve(keypoints.size() * static_cast<std::size_t>(out.descriptor_bytes));
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    double u = keypoints[i].pt.x, v = keypoints[i].pt.y;
    if (frame.color_intrinsics) {  // colour pixel -> depth pixel through the two pinholes
      const Intrinsics& C = *frame.color_intrinsics;
      u = (u - C.cx) / C.fx * K.fx + K.cx;
      v = (v - C.cy) / C.fy * K.fy + K.cy;
    }
    u += du;
    v += dv;
    const float z = windowDepth(frame.depth, static_cast<int>(std::lround(u)),
                                static_cast<int>(std::lround(v)), p);
    if (z <= 0.f) continue;
    out.pixels.emplace_back(keypoints[i].pt.x, keypoints[i].pt.y);
    out.points.push_back(K.backProject(u, v, z).cast<float>());
    const std::uint8_t* row = descriptors.ptr<std::uint8_t>(static_cast<int>(i));
    out.descriptors.insert(out.descriptors.end(), row, row + out.descriptor_bytes);
  }
  out.status = static_cast<int>(out.points.size()) >= p.min_features
                   ? RegistrationStatus::kOk
                   : RegistrationStatus::kTooFewFeatures;
  return out;
}

namespace {

cv::Mat descriptorMat(const FeatureSet& f) {
  const int type = f.kind == DescriptorKind::kBinary ? CV_8U : CV_32F;
  const int cols = f.kind == DescriptorKind::kBinary ? f.descriptor_bytes : f.descriptor_bytes / 4;
  return cv::Mat(static_cast<int>(f.size()), cols, type,
                 const_cast<std::uint8_t*>(f.descriptors.data()));
}

cv::Ptr<cv::DescriptorMatcher> makeMatcher(DescriptorKind kind, MatcherKind matcher) {
  if (matcher == MatcherKind::kBruteForce)
    return cv::BFMatcher::create(kind == DescriptorKind::kBinary ? cv::NORM_HAMMING : cv::NORM_L2);
  if (kind == DescriptorKind::kBinary)
    return cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::LshIndexParams>(6, 12, 1));
  return cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::KDTreeIndexParams>(4),
                                            cv::makePtr<cv::flann::SearchParams>(32));
}

/// Source index -> target index pairs after the ratio test and (optionally) the mutual check.
std::vector<std::pair<int, int>> matchDescriptors(const FeatureSet& target,
                                                  const FeatureSet& source,
                                                  const KeypointFrontEndParams& p) {
  const cv::Mat t = descriptorMat(target), s = descriptorMat(source);
  auto matcher = makeMatcher(target.kind, p.matcher);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher->knnMatch(s, t, knn, 2);
  std::vector<int> back;
  if (p.cross_check) {
    std::vector<std::vector<cv::DMatch>> rev;
    makeMatcher(target.kind, p.matcher)->knnMatch(t, s, rev, 1);
    back.assign(target.size(), -1);
    for (const auto& m : rev)
      if (!m.empty()) back[static_cast<std::size_t>(m[0].queryIdx)] = m[0].trainIdx;
  }
  std::vector<std::pair<int, int>> pairs;
  for (const auto& m : knn) {
    if (m.empty()) continue;
    if (m.size() > 1 && p.ratio < 1.0 && m[0].distance >= p.ratio * m[1].distance) continue;
    if (p.cross_check && back[static_cast<std::size_t>(m[0].trainIdx)] != m[0].queryIdx) continue;
    pairs.emplace_back(m[0].queryIdx, m[0].trainIdx);
  }
  return pairs;
}

/// Point-to-point information of T at the inliers (right perturbation, translation first).
Matrix6d pointInformation(const std::vector<Eigen::Vector3d>& source,
                          const std::vector<int>& inliers, const Eigen::Isometry3d& T,
                          double rmse) {
  Matrix6d H = Matrix6d::Zero();
  const Eigen::Matrix3d R = T.linear();
  for (int i : inliers) {
    // r = T·Exp(δ)·p - q: dr/dρ = R, dr/dφ = -R [p]x.
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = R;
    J.rightCols<3>() = -R * skew(source[static_cast<std::size_t>(i)]);
    H.noalias() += J.transpose() * J;
  }
  // Per-axis variance from the 3D RMSE, at least (5 mm)^2: keypoint depth is not better.
  const double var = std::max(25e-6, rmse * rmse / 3.0);
  return H / var;
}

}  // namespace

RegistrationResult matchAndEstimate(const FeatureSet& target, const FeatureSet& source,
                                    const std::optional<Eigen::Isometry3d>& prior,
                                    const KeypointFrontEndParams& p) {
  RegistrationResult r;
  auto start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3d> tp, sp;
  for (const auto& [si, ti] : matchDescriptors(target, source, p)) {
    const Eigen::Vector3d s = source.points[static_cast<std::size_t>(si)].cast<double>();
    const Eigen::Vector3d t = target.points[static_cast<std::size_t>(ti)].cast<double>();
    if (prior && p.prior_gate_m > 0 && (t - *prior * s).norm() > p.prior_gate_m) continue;
    sp.push_back(s);
    tp.push_back(t);
  }
  r.matches = tp.size();
  r.time.matching_ms = msSince(start);
  if (static_cast<int>(r.matches) < p.ransac.min_inliers) {
    r.status = RegistrationStatus::kTooFewMatches;
    r.message =
        std::to_string(r.matches) + " matches, need " + std::to_string(p.ransac.min_inliers);
    return r;
  }
  start = std::chrono::steady_clock::now();
  const RansacOutcome ransac = ransacRigid(tp, sp, p.ransac);
  r.iterations = ransac.iterations;
  r.inliers = ransac.inliers.size();
  r.fitness = static_cast<double>(r.inliers) / static_cast<double>(r.matches);
  if (!ransac.ok) {
    r.status = RegistrationStatus::kRansacFailed;
    r.message = "best hypothesis had " + std::to_string(r.inliers) + " inliers of " +
                std::to_string(r.matches);
    r.time.ransac_ms = msSince(start);
    return r;
  }
  r.status = RegistrationStatus::kOk;
  r.converged = true;
  r.T_target_source = ransac.T_target_source;
  r.inlier_rmse_m = ransac.inlier_rmse_m;
  r.information =
      pointInformation(sp, ransac.inliers, ransac.T_target_source, ransac.inlier_rmse_m);
  r.time.ransac_ms = msSince(start);
  return r;
}

}  // namespace detail
}  // namespace mapfuse::registration
