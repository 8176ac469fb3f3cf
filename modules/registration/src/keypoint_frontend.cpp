#include "keypoint_frontend.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/timing.hpp"
#include "mapfuse/registration/ransac.hpp"
#include "mapfuse/registration/reprojection.hpp"

namespace mapfuse::registration {

std::string KeypointFrontEndParams::validate() const {
  if (color_to_depth_offset_px.size() != 2)
    return "color_to_depth_offset_px must have two numbers [du, dv]";
  if (depth_window_px < 0 || depth_window_px > 5) return "depth_window_px must be in 0..5";
  if (!(depth_edge_max_m > 0)) return "depth_edge_max_m must be > 0";
  if (!(depth_edge_noise_sigmas >= 0)) return "depth_edge_noise_sigmas must be >= 0";
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    return "need 0 <= min_depth_m < max_depth_m";
  if (min_features < 3) return "min_features must be >= 3";
  if (!(ratio > 0 && ratio <= 1)) return "ratio must be in (0, 1]";
  if (prior_gate_m < 0) return "prior_gate_m must be >= 0";
  if (!(feature_pixel_sigma_px > 0)) return "feature_pixel_sigma_px must be > 0";
  if (!(feature_depth_noise > 0 && feature_depth_noise < 1))
    return "feature_depth_noise must be in (0, 1)";
  return ransac.validate();
}

namespace detail {
namespace {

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
  const float span = *hi - *lo;
  std::nth_element(values, values + n / 2, values + n);
  const float z = values[n / 2];
  // A depth edge is a span the sensor's noise cannot explain: n readings of one surface
  // spread over ~3 sigma (9 samples), and sigma grows with z^2.
  const double noise_span = p.depth_edge_noise_sigmas * p.feature_depth_noise * z * z;
  if (span > std::max(p.depth_edge_max_m, noise_span)) return 0.f;
  return z;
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

cv::Mat depthDetectionMask(const Frame& frame, const KeypointFrontEndParams& p) {
  if (!p.detect_with_depth_only || frame.depth.empty() || frame.color.empty()) return {};
  const Intrinsics& K = frame.intrinsics;
  const double du = p.color_to_depth_offset_px[0], dv = p.color_to_depth_offset_px[1];
  const int width = frame.color.width(), height = frame.color.height();
  // Colour column / row -> depth column / row (the mapping is separable in u and v).
  std::vector<int> du_of(static_cast<std::size_t>(width)), dv_of(static_cast<std::size_t>(height));
  for (int u = 0; u < width; ++u) {
    double x = u;
    if (frame.color_intrinsics)
      x = (x - frame.color_intrinsics->cx) / frame.color_intrinsics->fx * K.fx + K.cx;
    du_of[static_cast<std::size_t>(u)] = static_cast<int>(std::lround(x + du));
  }
  for (int v = 0; v < height; ++v) {
    double y = v;
    if (frame.color_intrinsics)
      y = (y - frame.color_intrinsics->cy) / frame.color_intrinsics->fy * K.fy + K.cy;
    dv_of[static_cast<std::size_t>(v)] = static_cast<int>(std::lround(y + dv));
  }
  cv::Mat mask(height, width, CV_8U, cv::Scalar(0));
  for (int v = 0; v < height; ++v) {
    const int y = dv_of[static_cast<std::size_t>(v)];
    if (y < 0 || y >= frame.depth.height()) continue;
    auto* row = mask.ptr<std::uint8_t>(v);
    for (int u = 0; u < width; ++u) {
      const int x = du_of[static_cast<std::size_t>(u)];
      if (x < 0 || x >= frame.depth.width()) continue;
      const float z = frame.depth.at(x, y);
      if (z >= p.min_depth_m && z <= p.max_depth_m) row[u] = 255;
    }
  }
  return mask;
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
  out.fx = K.fx;
  out.fy = K.fy;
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

/// Descriptors as 64-bit words (zero-padded to whole words), so the kernel reads aligned words.
std::vector<std::uint64_t> packWords(const std::uint8_t* rows, std::size_t n, int bytes,
                                     int words) {
  std::vector<std::uint64_t> out(n * static_cast<std::size_t>(words), 0);
  for (std::size_t i = 0; i < n; ++i)
    std::memcpy(out.data() + i * static_cast<std::size_t>(words),
                rows + i * static_cast<std::size_t>(bytes), static_cast<std::size_t>(bytes));
  return out;
}

template <int kWords>
inline int hamming(const std::uint64_t* a, const std::uint64_t* b, int words) {
  int d = 0;
  if constexpr (kWords > 0) {
    for (int w = 0; w < kWords; ++w) d += __builtin_popcountll(a[w] ^ b[w]);
  } else {
    for (int w = 0; w < words; ++w) d += __builtin_popcountll(a[w] ^ b[w]);
  }
  return d;
}

template <int kWords>
inline void knn2Rows(const std::uint64_t* s, std::size_t ns, const std::uint64_t* t, std::size_t nt,
                     int words, HammingMatch* out) {
  const auto stride = static_cast<std::size_t>(words);
  for (std::size_t i = 0; i < ns; ++i) {
    const std::uint64_t* a = s + i * stride;
    int b0 = -1, b1 = -1, d0 = 1 << 30, d1 = 1 << 30;
    for (std::size_t j = 0; j < nt; ++j) {
      const int d = hamming<kWords>(a, t + j * stride, words);
      if (d < d1) {  // strict: on ties the lower index stays (cv::BFMatcher does the same)
        if (d < d0) {
          b1 = b0, d1 = d0;
          b0 = static_cast<int>(j), d0 = d;
        } else {
          b1 = static_cast<int>(j), d1 = d;
        }
      }
    }
    out[i] = {b0, b1, b0 >= 0 ? d0 : 0, b1 >= 0 ? d1 : 0};
  }
}

void knn2Generic(const std::uint64_t* s, std::size_t ns, const std::uint64_t* t, std::size_t nt,
                 int words, HammingMatch* out) {
  if (words == 4) return knn2Rows<4>(s, ns, t, nt, words, out);  // ORB: 32 bytes
  knn2Rows<0>(s, ns, t, nt, words, out);
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same loop compiled for the popcnt instruction (the x86-64 baseline has none, and the
// generic __builtin_popcountll is several times slower); chosen at run time.
__attribute__((target("popcnt"))) void knn2Popcnt(const std::uint64_t* s, std::size_t ns,
                                                  const std::uint64_t* t, std::size_t nt, int words,
                                                  HammingMatch* out) {
  if (words == 4) return knn2Rows<4>(s, ns, t, nt, words, out);
  knn2Rows<0>(s, ns, t, nt, words, out);
}
#endif

}  // namespace

std::vector<HammingMatch> hammingKnn2(const std::uint8_t* source, std::size_t source_rows,
                                      const std::uint8_t* target, std::size_t target_rows,
                                      int bytes) {
  std::vector<HammingMatch> out(source_rows);
  if (source_rows == 0 || target_rows == 0 || bytes <= 0) return out;
  const int words = (bytes + 7) / 8;
  const std::vector<std::uint64_t> s = packWords(source, source_rows, bytes, words);
  const std::vector<std::uint64_t> t = packWords(target, target_rows, bytes, words);
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has_popcnt = __builtin_cpu_supports("popcnt");
  if (has_popcnt) {
    knn2Popcnt(s.data(), source_rows, t.data(), target_rows, words, out.data());
    return out;
  }
#endif
  knn2Generic(s.data(), source_rows, t.data(), target_rows, words, out.data());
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
  if (p.matcher == MatcherKind::kBruteForce && target.kind == DescriptorKind::kBinary) {
    // Exhaustive Hamming matching without OpenCV's per-pair dispatch: same matches, ~4x faster.
    const int bytes = target.descriptor_bytes;
    const auto fwd = hammingKnn2(source.descriptors.data(), source.size(),
                                 target.descriptors.data(), target.size(), bytes);
    std::vector<HammingMatch> rev;
    if (p.cross_check)
      rev = hammingKnn2(target.descriptors.data(), target.size(), source.descriptors.data(),
                        source.size(), bytes);
    std::vector<std::pair<int, int>> pairs;
    for (std::size_t i = 0; i < fwd.size(); ++i) {
      const HammingMatch& m = fwd[i];
      if (m.best < 0) continue;
      if (m.second >= 0 && p.ratio < 1.0 &&
          static_cast<double>(m.best_distance) >= p.ratio * m.second_distance)
        continue;
      if (p.cross_check && rev[static_cast<std::size_t>(m.best)].best != static_cast<int>(i))
        continue;
      pairs.emplace_back(static_cast<int>(i), m.best);
    }
    return pairs;
  }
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
  FeatureConstraints& f = r.features;
  f.fx = source.fx > 0 ? source.fx : target.fx;
  f.fy = source.fy > 0 ? source.fy : target.fy;
  f.pixel_sigma_px = p.feature_pixel_sigma_px;
  f.depth_noise = p.feature_depth_noise;
  f.pairs.reserve(ransac.inliers.size());
  for (int i : ransac.inliers) {
    const auto k = static_cast<std::size_t>(i);
    f.pairs.push_back({tp[k].cast<float>(), sp[k].cast<float>()});
  }
  Matrix6d feature_information;
  if (p.refit == RefitKind::kReprojection && f.fx > 0 && f.fy > 0 &&
      refineByReprojection(f, r.T_target_source, 10, &feature_information)) {
    r.information = feature_information;
  } else {
    r.information =
        pointInformation(sp, ransac.inliers, ransac.T_target_source, ransac.inlier_rmse_m);
  }
  r.time.ransac_ms = msSince(start);
  return r;
}

}  // namespace detail
}  // namespace mapfuse::registration
