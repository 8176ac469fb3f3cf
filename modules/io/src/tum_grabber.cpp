#include "mapfuse/io/tum.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <tuple>

#include "dataset_util.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "text_parse.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

std::string join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

std::vector<TumAssociation> readAssociationsFile(const std::string& path) {
  std::vector<TumAssociation> out;
  detail::forEachLine(readFile(path), [&](std::size_t line, std::string_view content) {
    const auto f = detail::splitFields(content);
    if (f.empty() || f[0][0] == '#') return;
    if (f.size() != 4)
      throw IoError(detail::where(path, line) + "has " + std::to_string(f.size()) +
                    " values, expected 4 (t_rgb rgb_file t_depth depth_file)");
    TumAssociation a{detail::parseDouble(f[0], path, line, "first timestamp"),
                     detail::parseDouble(f[2], path, line, "second timestamp"), std::string(f[1]),
                     std::string(f[3])};
    // associate.py writes its first argument first; accept depth-first files too.
    if (a.rgb.rfind("depth", 0) == 0 && a.depth.rfind("rgb", 0) == 0) {
      std::swap(a.rgb, a.depth);
      std::swap(a.rgb_time_s, a.depth_time_s);
    }
    out.push_back(std::move(a));
  });
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.depth_time_s < b.depth_time_s; });
  return out;
}

}  // namespace

Intrinsics tumIntrinsics(TumCamera camera) {
  switch (camera) {
    case TumCamera::kFreiburg1:
      return {517.3, 516.5, 318.6, 255.3, 640, 480};
    case TumCamera::kFreiburg2:
      return {520.9, 521.0, 325.1, 249.7, 640, 480};
    case TumCamera::kFreiburg3:
      return {535.4, 539.2, 320.1, 247.6, 640, 480};
    case TumCamera::kKinectV1:
    case TumCamera::kCustom:
      break;
  }
  return Intrinsics::kinectV1();
}

std::string TumParams::validate() const {
  if (auto e = range.validate(); !e.empty()) return e;
  if (auto e = custom.validate(); !e.empty()) return e;
  const PinholeParams defaults;
  if (camera != TumCamera::kCustom &&
      std::tie(custom.fx, custom.fy, custom.cx, custom.cy, custom.width, custom.height) !=
          std::tie(defaults.fx, defaults.fy, defaults.cx, defaults.cy, defaults.width,
                   defaults.height))
    return "fx, fy, cx, cy, width, height are used only with camera: custom";
  if (!(max_time_diff_s > 0)) return "max_time_diff_s must be > 0";
  if (!(gt_max_gap_s >= 0)) return "gt_max_gap_s must be >= 0";
  if (!(depth_units_per_m > 0)) return "depth_units_per_m must be > 0";
  if (!std::isfinite(clock_offset_s)) return "clock_offset_s must be finite";
  return "";
}

std::vector<std::pair<double, std::string>> readTumFileList(const std::string& path) {
  std::string text;
  try {
    text = readFile(path);
  } catch (const IoError&) {
    throw IoError("cannot read TUM file list '" + path + "': it does not exist or is not readable");
  }
  std::vector<std::pair<double, std::string>> out;
  std::map<double, std::size_t> line_of;  // a repeated time makes the pairing ambiguous
  detail::forEachLine(text, [&](std::size_t line, std::string_view content) {
    const auto f = detail::splitFields(content);
    if (f.empty() || f[0][0] == '#') return;
    if (f.size() != 2)
      throw IoError(detail::where(path, line) + "has " + std::to_string(f.size()) +
                    " values, expected 2 (timestamp file)");
    const double t = detail::parseDouble(f[0], path, line, "timestamp");
    if (const auto [it, fresh] = line_of.emplace(t, line); !fresh)
      throw IoError(detail::where(path, line) + "timestamp " + std::string(f[0]) +
                    " repeats line " + std::to_string(it->second));
    out.emplace_back(t, std::string(f[1]));
  });
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<TumAssociation> associateByTimestamp(
    const std::vector<std::pair<double, std::string>>& rgb,
    const std::vector<std::pair<double, std::string>>& depth, double max_dt_s) {
  // Candidate pairs within max_dt_s (both lists sorted: a sliding window), closest accepted first.
  struct Candidate {
    double dt;
    std::size_t d, c;
  };
  std::vector<Candidate> candidates;
  std::size_t lo = 0;
  for (std::size_t d = 0; d < depth.size(); ++d) {
    const double t = depth[d].first;
    while (lo < rgb.size() && rgb[lo].first < t - max_dt_s) ++lo;
    for (std::size_t c = lo; c < rgb.size() && rgb[c].first <= t + max_dt_s; ++c)
      candidates.push_back({std::abs(rgb[c].first - t), d, c});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.dt, a.d, a.c) < std::tie(b.dt, b.d, b.c);
  });
  std::vector<bool> used_d(depth.size()), used_c(rgb.size());
  std::vector<TumAssociation> out;
  for (const auto& k : candidates) {
    if (used_d[k.d] || used_c[k.c]) continue;
    used_d[k.d] = used_c[k.c] = true;
    out.push_back({rgb[k.c].first, depth[k.d].first, rgb[k.c].second, depth[k.d].second});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.depth_time_s < b.depth_time_s; });
  return out;
}

std::optional<Eigen::Isometry3d> poseAtTime(const Trajectory& traj, double t, double max_gap_s,
                                            double max_dt_s) {
  if (traj.empty()) return std::nullopt;
  auto it = std::lower_bound(traj.begin(), traj.end(), t,
                             [](const StampedPose& p, double x) { return p.timestamp_s < x; });
  if (it != traj.end() && it != traj.begin()) {
    const StampedPose& a = *(it - 1);
    const StampedPose& b = *it;
    const double gap = b.timestamp_s - a.timestamp_s;
    if (gap > 0 && gap <= max_gap_s) {
      const double s = (t - a.timestamp_s) / gap;
      const Eigen::Quaterniond qa(a.T_world_camera.rotation()), qb(b.T_world_camera.rotation());
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = qa.slerp(s, qb).normalized().toRotationMatrix();
      T.translation() =
          (1 - s) * a.T_world_camera.translation() + s * b.T_world_camera.translation();
      return T;
    }
  }
  const StampedPose* nearest = nullptr;
  if (it != traj.end()) nearest = &*it;
  if (it != traj.begin() && (!nearest || t - (it - 1)->timestamp_s < nearest->timestamp_s - t))
    nearest = &*(it - 1);
  if (nearest && std::abs(nearest->timestamp_s - t) <= max_dt_s) return nearest->T_world_camera;
  return std::nullopt;
}

TumGrabber::TumGrabber(Params params) : p_(std::move(params)) {
  detail::requireFolder(p_.path, "TUM RGB-D");
  intrinsics_ = p_.camera == TumCamera::kCustom ? p_.custom.intrinsics() : tumIntrinsics(p_.camera);
  const std::string assoc = join(p_.path, "associations.txt");
  if (fs::exists(assoc)) {
    all_ = readAssociationsFile(assoc);
    from_associations_file_ = true;
  } else {
    const std::string rgb_txt = join(p_.path, "rgb.txt"), depth_txt = join(p_.path, "depth.txt");
    if (!fs::exists(depth_txt))
      throw IoError("TUM RGB-D folder '" + p_.path +
                    "' has neither associations.txt nor depth.txt");
    const auto depth = readTumFileList(depth_txt);
    if (p_.load_color) {
      all_ = associateByTimestamp(readTumFileList(rgb_txt), depth, p_.max_time_diff_s);
    } else {
      for (const auto& [t, file] : depth) all_.push_back({t, t, "", file});
    }
  }
  if (all_.empty())
    throw IoError("TUM RGB-D folder '" + p_.path + "': no colour/depth pairs within " +
                  std::to_string(p_.max_time_diff_s) + " s");
  std::vector<std::int64_t> positions(all_.size());
  for (std::size_t i = 0; i < positions.size(); ++i) positions[i] = static_cast<std::int64_t>(i);
  selected_ = p_.range.select(positions);
  if (selected_.empty())
    throw ConfigError("TUM RGB-D folder '" + p_.path + "' has " + std::to_string(all_.size()) +
                      " frames; the range " + p_.range.str() + " selects none");
  const std::string gt = join(p_.path, "groundtruth.txt");
  if (fs::exists(gt)) {
    groundtruth_ = readTumTrajectory(gt);
    std::sort(groundtruth_.begin(), groundtruth_.end(),
              [](const auto& a, const auto& b) { return a.timestamp_s < b.timestamp_s; });
    for (std::size_t i = 1; i < groundtruth_.size(); ++i)
      if (groundtruth_[i].timestamp_s == groundtruth_[i - 1].timestamp_s)
        throw IoError(gt + ": timestamp " + detail::formatDouble(groundtruth_[i].timestamp_s) +
                      " appears twice (two poses for one time)");
  }
}

GrabResult TumGrabber::doGrab() {
  GrabResult r;
  const std::optional<std::size_t> next = nextSelected();
  if (!next) return r;
  const std::size_t pos = *next;
  const TumAssociation& a = all_[pos];
  Frame& f = r.frame;
  f.sequence = static_cast<std::int64_t>(pos);
  f.timestamp_s = a.depth_time_s + p_.clock_offset_s;
  f.intrinsics = intrinsics_;
  detail::decodeImages(f, p_.load_color && !a.rgb.empty() ? join(p_.path, a.rgb) : std::string(),
                       join(p_.path, a.depth), p_.depth_units_per_m, decoder_, mutableTimes());
  f.T_world_camera_gt =
      poseAtTime(groundtruth_, a.depth_time_s, p_.gt_max_gap_s, p_.max_time_diff_s);
  r.status = GrabResult::Status::kOk;
  return r;
}

std::string TumGrabber::doDescribe() const {
  return "TUM RGB-D folder " + p_.path + " (" + std::to_string(selected_.size()) + " of " +
         std::to_string(all_.size()) + " frames, " +
         (from_associations_file_ ? "associations.txt" : "associated by timestamp") +
         (groundtruth_.empty() ? ", no ground truth" : ", with ground truth") + ")";
}

}  // namespace mapfuse::io
