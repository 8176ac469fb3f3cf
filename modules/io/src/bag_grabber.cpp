// The bag grabbers' shared logic (mapfuse/io/bag.hpp): topics checked, intrinsics from
// CameraInfo, colour/depth paired by header stamp, ground truth from a pose topic or tf.
#include <algorithm>
#include <cmath>
#include <set>

#include "bag_reader.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/io/bag.hpp"
#include "mapfuse/io/camera_model.hpp"
#include "mapfuse/io/tum.hpp"

namespace mapfuse::io {
namespace detail {
namespace {

std::string stripSlash(const std::string& frame) {
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

const char* const kImage = "sensor_msgs/Image";
const char* const kCompressed = "sensor_msgs/CompressedImage";
const char* const kCameraInfo = "sensor_msgs/CameraInfo";
const char* const kTf = "tf2_msgs/TFMessage";
const char* const kPose = "geometry_msgs/PoseStamped";
const char* const kOdometry = "nav_msgs/Odometry";

std::string topicList(const std::map<std::string, std::string>& topics) {
  std::string s;
  for (const auto& [name, type] : topics) s += (s.empty() ? "" : ", ") + name + " (" + type + ")";
  return s.empty() ? "none" : s;
}

/// The type of `topic`; IoError naming the recording, the topic and its topics otherwise.
const std::string& requireTopic(BagReader& r, const std::string& topic, const char* role,
                                std::initializer_list<const char*> types) {
  const auto it = r.topics().find(topic);
  if (it == r.topics().end())
    throw IoError("recording '" + r.path() + "' has no " + role + " topic '" + topic +
                  "' (its topics: " + topicList(r.topics()) + ")");
  std::string valid;
  for (const char* t : types) {
    if (it->second == t) return it->second;
    valid += (valid.empty() ? "" : " or ") + std::string(t);
  }
  throw IoError("recording '" + r.path() + "': " + role + " topic '" + topic + "' holds " +
                it->second + ", expected " + valid);
}

bool hasTopic(BagReader& r, const std::string& topic) {
  return !topic.empty() && r.topics().count(topic) != 0;
}

CameraModel modelOf(const BagCameraInfo& c, const std::string& where) {
  return cameraModelFromRos(c.distortion_model, c.d, c.k, static_cast<int>(c.width),
                            static_cast<int>(c.height), where);
}

bool sameIntrinsics(const Intrinsics& a, const Intrinsics& b) {
  return a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy && a.width == b.width &&
         a.height == b.height;
}

}  // namespace

/// The tf tree of a recording: per child frame its parent and the timed T_parent_child.
class TfTree {
 public:
  void add(const BagTransform& t, const std::string& where) {
    const std::string child = stripSlash(t.child), parent = stripSlash(t.parent);
    auto [it, fresh] = edges_.try_emplace(child);
    if (!fresh && it->second.parent != parent)
      throw IoError(where + ": frame '" + child + "' has two parents, '" + it->second.parent +
                    "' and '" + parent + "'");
    it->second.parent = parent;
    it->second.is_static = it->second.is_static || t.is_static;
    it->second.samples.push_back({t.stamp_s, t.T_parent_child});
  }
  void sort() {
    for (auto& [child, e] : edges_)
      std::stable_sort(e.samples.begin(), e.samples.end(),
                       [](const auto& a, const auto& b) { return a.timestamp_s < b.timestamp_s; });
  }
  bool knows(const std::string& frame) const {
    if (edges_.count(frame)) return true;
    for (const auto& [child, e] : edges_)
      if (e.parent == frame) return true;
    return false;
  }
  std::string root(std::string frame) const {
    for (int depth = 0; depth < 64; ++depth) {
      const auto it = edges_.find(frame);
      if (it == edges_.end()) return frame;
      frame = it->second.parent;
    }
    return "";  // a cycle
  }
  std::string frames() const {
    std::set<std::string> all;
    for (const auto& [child, e] : edges_) all.insert(child), all.insert(e.parent);
    std::string s;
    for (const auto& f : all) s += (s.empty() ? "" : ", ") + f;
    return s;
  }
  /// T_parent_child at time t, composed through the common root; nullopt when an edge has no
  /// sample near t.
  std::optional<Eigen::Isometry3d> lookup(const std::string& parent, const std::string& child,
                                          double t, double max_gap_s, double max_dt_s) const {
    const auto a = toRoot(parent, t, max_gap_s, max_dt_s);
    const auto b = toRoot(child, t, max_gap_s, max_dt_s);
    if (!a || !b) return std::nullopt;
    return a->inverse() * *b;
  }

 private:
  struct Edge {
    std::string parent;
    bool is_static = false;
    Trajectory samples;
  };
  std::optional<Eigen::Isometry3d> toRoot(std::string frame, double t, double max_gap_s,
                                          double max_dt_s) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int depth = 0; depth < 64; ++depth) {
      const auto it = edges_.find(frame);
      if (it == edges_.end()) return T;
      const Edge& e = it->second;
      const auto T_edge = e.is_static
                              ? std::optional<Eigen::Isometry3d>(e.samples.back().T_world_camera)
                              : poseAtTime(e.samples, t, max_gap_s, max_dt_s);
      if (!T_edge) return std::nullopt;
      T = *T_edge * T;
      frame = e.parent;
    }
    return std::nullopt;
  }
  std::map<std::string, Edge> edges_;
};

struct BagIndex {
  struct Pair {
    BagImageRef depth;
    std::optional<BagImageRef> color;
  };
  Intrinsics intrinsics;
  std::optional<Intrinsics> color_intrinsics;
  Intrinsics depth_camera;  ///< of the recorded depth images (before registration)
  std::string intrinsics_from;
  std::vector<Pair> all;
  std::vector<std::size_t> selected;
  Trajectory poses;  ///< PoseStamped / Odometry ground truth
  std::optional<TfTree> tf;
  std::string gt_parent, gt_child;
  ImageDecoder decoder;
  /// Set when the camera's lens distortion is removed (undistort: true and a distorted model).
  std::optional<Undistorter> undistort_depth, undistort_color;
  std::string distortion;  ///< for describe()
  std::optional<DepthRegistration> registration;
};

}  // namespace detail

using detail::BagIndex;
using detail::BagReader;

std::string BagParams::validate() const {
  if (auto e = range.validate(); !e.empty()) return e;
  if (auto e = custom.validate(); !e.empty()) return e;
  if (depth_topic.empty()) return "depth_topic must be set";
  if (load_color && color_topic.empty()) return "color_topic must be set (or load_color: false)";
  if (!(max_time_diff_s > 0)) return "max_time_diff_s must be > 0";
  if (!(gt_max_gap_s >= 0)) return "gt_max_gap_s must be >= 0";
  if (!(depth_units_per_m > 0)) return "depth_units_per_m must be > 0";
  if (!gt_topic.empty() && gt_parent_frame.empty()) return "gt_parent_frame must be set";
  if (!std::isfinite(clock_offset_s)) return "clock_offset_s must be finite";
  if (camera == BagCamera::kFile && camera_file.empty()) return "camera: file needs camera_file";
  if (registration.enabled) {
    if (auto e = registration.validate(); !e.empty()) return e;
    if (camera == BagCamera::kCustom)
      return "registration needs the depth camera's intrinsics: camera: camera_info (both "
             "CameraInfo topics) or camera: file with registration.depth_camera_file";
    if (camera == BagCamera::kFile && registration.depth_camera_file.empty())
      return "registration with camera: file needs registration.depth_camera_file";
    if (!load_color) return "registration needs the colour camera (load_color: true)";
  }
  return "";
}

namespace {

void useModels(const BagParams& p, BagIndex& x, const CameraModel& depth,
               const std::optional<CameraModel>& color) {
  x.intrinsics = depth.pinhole;
  x.depth_camera = depth.pinhole;
  if (p.registration.enabled) {
    // Both images end up in the colour camera: undistort each with its own model, then reproject
    // the depth (depth_registration.hpp).
    x.intrinsics = color->pinhole;
    x.registration.emplace(depth.pinhole, color->pinhole, p.registration.transform());
    x.distortion = "depth " + depth.describe() + ", colour " + color->describe() +
                   ", depth registered to colour";
    if (!p.undistort) {
      if (depth.distorted() || color->distorted()) x.distortion += " (not undistorted)";
      return;
    }
    if (depth.distorted()) x.undistort_depth.emplace(depth);
    if (color->distorted()) x.undistort_color.emplace(*color);
    return;
  }
  if (color && !detail::sameIntrinsics(depth.pinhole, color->pinhole))
    x.color_intrinsics = color->pinhole;
  x.distortion = depth.describe();
  if (!p.undistort) {
    if (depth.distorted()) x.distortion += " (not removed: undistort false)";
    return;
  }
  // Without a colour model the images are registered: the depth camera's model is both's.
  const CameraModel& c = color ? *color : depth;
  if (depth.distorted()) x.undistort_depth.emplace(depth);
  if (c.distorted()) x.undistort_color.emplace(c);
  if (!depth.distorted() && c.distorted()) x.distortion = c.describe();
}

void loadIntrinsics(BagReader& r, const BagParams& p, BagIndex& x) {
  if (p.camera == BagCamera::kCustom) {
    x.intrinsics = p.custom.intrinsics();
    x.depth_camera = x.intrinsics;
    x.intrinsics_from = "custom intrinsics";
    return;
  }
  if (p.camera == BagCamera::kFile) {
    const CameraModel m = readCameraModel(p.camera_file);
    x.intrinsics_from = "camera " + p.camera_file;
    if (p.registration.enabled) {
      x.intrinsics_from += ", depth camera " + p.registration.depth_camera_file;
      useModels(p, x, readCameraModel(p.registration.depth_camera_file), m);
      return;
    }
    useModels(p, x, m, std::nullopt);
    return;
  }
  const auto info = [&](const std::string& topic) -> std::optional<CameraModel> {
    if (!detail::hasTopic(r, topic)) return std::nullopt;
    detail::requireTopic(r, topic, "camera info", {detail::kCameraInfo});
    const auto c = r.firstCameraInfo(topic);
    if (!c) return std::nullopt;
    return detail::modelOf(*c, "recording '" + r.path() + "' topic '" + topic + "'");
  };
  const auto depth = info(p.depth_info_topic);
  const auto color = p.load_color ? info(p.color_info_topic) : std::nullopt;
  if (!depth && !color)
    throw IoError("recording '" + r.path() + "' has no CameraInfo on '" + p.depth_info_topic +
                  "' or '" + p.color_info_topic +
                  "' (its topics: " + detail::topicList(r.topics()) +
                  "); name the topics or set camera: custom with fx, fy, cx, cy");
  if (p.registration.enabled && (!depth || !color))
    throw IoError("recording '" + r.path() +
                  "': registration needs both cameras' CameraInfo, but '" +
                  (depth ? p.color_info_topic : p.depth_info_topic) +
                  "' is missing (its topics: " + detail::topicList(r.topics()) + ")");
  x.intrinsics_from = "intrinsics from " + (depth ? p.depth_info_topic : p.color_info_topic);
  if (p.registration.enabled) x.intrinsics_from += " and " + p.color_info_topic;
  useModels(p, x, depth ? *depth : *color, depth ? color : std::nullopt);
}

void pairImages(BagReader& r, const BagParams& p, BagIndex& x) {
  const auto depth = r.imageRefs(p.depth_topic);
  std::vector<std::pair<double, std::string>> d, c;
  for (std::size_t i = 0; i < depth.size(); ++i)
    d.emplace_back(depth[i].stamp_s, std::to_string(i));
  std::vector<detail::BagImageRef> color;
  if (p.load_color) {
    color = r.imageRefs(p.color_topic);
    for (std::size_t i = 0; i < color.size(); ++i)
      c.emplace_back(color[i].stamp_s, std::to_string(i));
    std::sort(c.begin(), c.end());
  }
  std::sort(d.begin(), d.end());
  if (p.load_color) {
    for (const auto& a : associateByTimestamp(c, d, p.max_time_diff_s))
      x.all.push_back({depth[std::stoul(a.depth)], color[std::stoul(a.rgb)]});
  } else {
    for (const auto& [t, i] : d) x.all.push_back({depth[std::stoul(i)], std::nullopt});
  }
  if (x.all.empty())
    throw IoError("recording '" + r.path() + "': no frames: " + std::to_string(depth.size()) +
                  " depth images on '" + p.depth_topic + "'" +
                  (p.load_color ? ", " + std::to_string(color.size()) + " colour images on '" +
                                      p.color_topic + "', none within " +
                                      std::to_string(p.max_time_diff_s) + " s of each other"
                                : std::string()));
}

void loadGroundTruth(BagReader& r, const BagParams& p, BagIndex& x) {
  if (p.gt_topic.empty()) return;
  const std::string& type = detail::requireTopic(r, p.gt_topic, "ground-truth",
                                                 {detail::kTf, detail::kPose, detail::kOdometry});
  const std::string where = "recording '" + r.path() + "' topic '" + p.gt_topic + "'";
  if (type != detail::kTf) {
    for (const auto& t : r.transforms(p.gt_topic)) x.poses.push_back({t.stamp_s, t.T_parent_child});
    std::stable_sort(x.poses.begin(), x.poses.end(),
                     [](const auto& a, const auto& b) { return a.timestamp_s < b.timestamp_s; });
    if (x.poses.empty()) throw IoError(where + " holds no poses");
    return;
  }
  detail::TfTree tree;
  for (const auto& t : r.transforms(p.gt_topic)) tree.add(t, where);
  if (p.gt_topic == "/tf" && detail::hasTopic(r, "/tf_static") &&
      r.topics().at("/tf_static") == detail::kTf)
    for (auto t : r.transforms("/tf_static")) t.is_static = true, tree.add(t, where);
  tree.sort();
  x.gt_parent = detail::stripSlash(p.gt_parent_frame);
  x.gt_child = detail::stripSlash(p.gt_child_frame);
  if (x.gt_child.empty()) {
    const auto& first = x.all.front();
    x.gt_child = detail::stripSlash(first.color ? r.readImage(p.color_topic, *first.color).frame_id
                                                : r.readImage(p.depth_topic, first.depth).frame_id);
  }
  for (const auto& f : {x.gt_parent, x.gt_child})
    if (!tree.knows(f))
      throw IoError(where + ": frame '" + f + "' is not in its tf tree (frames: " + tree.frames() +
                    ")");
  if (tree.root(x.gt_parent) != tree.root(x.gt_child) || tree.root(x.gt_child).empty())
    throw IoError(where + ": frames '" + x.gt_parent + "' and '" + x.gt_child +
                  "' are not connected in its tf tree");
  x.tf = std::move(tree);
}

}  // namespace

BagGrabber::BagGrabber(Params params, std::unique_ptr<BagReader> reader, const char* format)
    : p_(std::move(params)),
      format_(format),
      reader_(std::move(reader)),
      index_(std::make_unique<BagIndex>()) {
  BagReader& r = *reader_;
  detail::requireTopic(r, p_.depth_topic, "depth", {detail::kImage, detail::kCompressed});
  if (p_.load_color)
    detail::requireTopic(r, p_.color_topic, "colour", {detail::kImage, detail::kCompressed});
  loadIntrinsics(r, p_, *index_);
  pairImages(r, p_, *index_);
  std::vector<std::int64_t> positions(index_->all.size());
  for (std::size_t i = 0; i < positions.size(); ++i) positions[i] = static_cast<std::int64_t>(i);
  index_->selected = p_.range.select(positions);
  if (index_->selected.empty())
    throw ConfigError("recording '" + r.path() + "' has " + std::to_string(index_->all.size()) +
                      " frames; the range " + p_.range.str() + " selects none");
  loadGroundTruth(r, p_, *index_);
}

BagGrabber::~BagGrabber() = default;

const Intrinsics& BagGrabber::intrinsics() const {
  return index_->intrinsics;
}

bool BagGrabber::hasGroundTruth() const {
  return index_->tf.has_value() || !index_->poses.empty();
}

GrabResult BagGrabber::doGrab() {
  GrabResult r;
  BagIndex& x = *index_;
  if (next_ >= x.selected.size()) return r;
  const std::size_t pos = x.selected[next_++];
  const BagIndex::Pair& pair = x.all[pos];
  Frame& f = r.frame;
  f.sequence = static_cast<std::int64_t>(pos);
  const double stamp_s = pair.depth.stamp_s;  // the recording's clock, as its ground truth
  f.timestamp_s = stamp_s + p_.clock_offset_s;
  f.intrinsics = x.intrinsics;
  f.color_intrinsics = x.color_intrinsics;
  const auto source = [&](const std::string& topic, const detail::BagImageRef& ref) {
    return reader_->path() + ": topic " + topic + ", message " + std::to_string(ref.id);
  };
  f.source = source(p_.depth_topic, pair.depth);
  {
    ScopedTimer t(mutableTimes()["depth_decode"]);
    const auto m = reader_->readImage(p_.depth_topic, pair.depth);
    f.depth = detail::bagDepthImage(m, p_.depth_units_per_m, x.decoder,
                                    ImageSize::of(x.depth_camera), f.source);
    if (x.undistort_depth) f.depth = x.undistort_depth->depth(f.depth, f.source);
  }
  if (x.registration) {
    ScopedTimer t(mutableTimes()["depth_registration"]);
    f.depth = x.registration->apply(f.depth, f.source);
  }
  if (pair.color) {
    ScopedTimer t(mutableTimes()["color_decode"]);
    const auto m = reader_->readImage(p_.color_topic, *pair.color);
    const std::string where = source(p_.color_topic, *pair.color);
    f.color = detail::bagColorImage(
        m, x.decoder, ImageSize::of(f.color_intrinsics.value_or(f.intrinsics)), where);
    if (x.undistort_color) f.color = x.undistort_color->color(f.color, where);
  }
  if (x.tf)
    f.T_world_camera_gt =
        x.tf->lookup(x.gt_parent, x.gt_child, stamp_s, p_.gt_max_gap_s, p_.max_time_diff_s);
  else if (!x.poses.empty())
    f.T_world_camera_gt = poseAtTime(x.poses, stamp_s, p_.gt_max_gap_s, p_.max_time_diff_s);
  r.status = GrabResult::Status::kOk;
  return r;
}

std::optional<std::size_t> BagGrabber::doSize() const {
  return index_->selected.size();
}

std::string BagGrabber::doDescribe() const {
  const BagIndex& x = *index_;
  std::string gt = ", no ground truth";
  if (x.tf) gt = ", ground truth tf " + x.gt_parent + " -> " + x.gt_child;
  if (!x.poses.empty()) gt = ", ground truth " + p_.gt_topic;
  return format_ + " " + p_.path + " (" + std::to_string(x.selected.size()) + " of " +
         std::to_string(x.all.size()) + " frames, " + x.intrinsics_from + ", " +
         (x.undistort_depth || x.undistort_color ? "undistorted " : "") + x.distortion + gt + ")";
}

}  // namespace mapfuse::io
