#include "mapfuse/fusion/body_carve.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mapfuse/core/camera_mount.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/tum.hpp"

namespace mapfuse::fusion {
namespace {

/// Pixel rectangle [u0, u1) x [v0, v1) holding the projection of the box's corners; the whole
/// image when a corner is not in front of the camera.
struct PixelRect {
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;
};

PixelRect projectedRect(const Eigen::Isometry3d& T_camera_base, const Eigen::Vector3d& lo,
                        const Eigen::Vector3d& hi, const Intrinsics& K) {
  const PixelRect whole{0, 0, K.width, K.height};
  double u_min = std::numeric_limits<double>::infinity(), v_min = u_min;
  double u_max = -u_min, v_max = -u_min;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                                 (c & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d p = T_camera_base * corner;
    if (!(p.z() > 1e-3)) return whole;
    const Eigen::Vector2d uv = K.project(p);
    u_min = std::min(u_min, uv.x());
    u_max = std::max(u_max, uv.x());
    v_min = std::min(v_min, uv.y());
    v_max = std::max(v_max, uv.y());
  }
  const auto clampTo = [](double x, int n) {
    return static_cast<int>(std::clamp(x, 0.0, static_cast<double>(n)));
  };
  return {clampTo(std::floor(u_min), K.width), clampTo(std::floor(v_min), K.height),
          clampTo(std::ceil(u_max) + 1, K.width), clampTo(std::ceil(v_max) + 1, K.height)};
}

}  // namespace

std::size_t carveBoxes(DepthImage& depth, const Intrinsics& K, const std::vector<PlacedBody>& boxes,
                       double margin_m, std::vector<std::uint32_t>* cleared_pixels) {
  if (depth.width() != K.width || depth.height() != K.height)
    throw InputError("carve: depth image is " + std::to_string(depth.width()) + "x" +
                     std::to_string(depth.height()) + ", intrinsics say " +
                     std::to_string(K.width) + "x" + std::to_string(K.height));
  std::size_t cleared = 0;
  const Eigen::Vector3d grow_lo(margin_m, margin_m, 0.0), grow_hi(margin_m, margin_m, margin_m);
  for (const PlacedBody& b : boxes) {
    const Eigen::Vector3d lo = b.min_m - grow_lo, hi = b.max_m + grow_hi;
    const PixelRect r = projectedRect(b.T_camera_base, lo, hi, K);
    const Eigen::Isometry3d T_base_camera = b.T_camera_base.inverse();
    const Eigen::Matrix3d R = T_base_camera.linear();
    const Eigen::Vector3d t = T_base_camera.translation();
    for (int v = r.v0; v < r.v1; ++v)
      for (int u = r.u0; u < r.u1; ++u) {
        float& d = depth.at(u, v);
        if (!(d > 0.0f) || !std::isfinite(d)) continue;
        const Eigen::Vector3d q = R * K.backProject(u, v, d) + t;
        if ((q.array() >= lo.array()).all() && (q.array() <= hi.array()).all()) {
          d = 0.0f;
          ++cleared;
          if (cleared_pixels)
            cleared_pixels->push_back(static_cast<std::uint32_t>(v) *
                                          static_cast<std::uint32_t>(depth.width()) +
                                      static_cast<std::uint32_t>(u));
        }
      }
  }
  return cleared;
}

std::string BodyCarveParams::validate() const {
  if (!(margin_m >= 0.0) || !std::isfinite(margin_m)) return "margin_m must be >= 0";
  if (!(max_gap_s >= 0.0) || !std::isfinite(max_gap_s)) return "max_gap_s must be >= 0";
  const bool any = !body_min_m.empty() || !body_max_m.empty() || !camera_m.empty();
  if (any && (body_min_m.size() != 3 || body_max_m.size() != 3 || camera_m.size() != 3))
    return "body_min_m, body_max_m and camera_m go together, three numbers each";
  for (std::size_t i = 0; i < body_min_m.size() && i < body_max_m.size(); ++i)
    if (!(body_min_m[i] < body_max_m[i]))
      return "body_min_m must be below body_max_m on every axis";
  if (!std::isfinite(camera_tilt_deg) || std::abs(camera_tilt_deg) >= 90.0)
    return "camera_tilt_deg must be in (-90, 90)";
  return "";
}

RobotBody BodyCarveParams::body() const {
  if (!hasBody() || body_max_m.size() != 3 || camera_m.size() != 3)
    throw ConfigError("carve: body_min_m, body_max_m and camera_m are needed for a body");
  RobotBody b;
  b.min_m = Eigen::Vector3d(body_min_m[0], body_min_m[1], body_min_m[2]);
  b.max_m = Eigen::Vector3d(body_max_m[0], body_max_m[1], body_max_m[2]);
  b.T_base_camera =
      forwardCameraOnBase(Eigen::Vector3d(camera_m[0], camera_m[1], camera_m[2]), camera_tilt_deg);
  return b;
}

namespace {

/// The bodies of the other robots of `robot`'s group at time `t_s`, in the camera of its keyframe
/// at fused pose T_world_camera.
std::vector<PlacedBody> placeBodies(int robot, double t_s, const Eigen::Isometry3d& T_world_camera,
                                    const FusionResult& fusion,
                                    const std::map<int, Trajectory>& trajectories,
                                    const std::map<int, RobotBody>& bodies,
                                    const BodyCarveParams& params) {
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  std::vector<PlacedBody> placed;
  for (const auto& [other, body] : bodies) {
    if (other == robot || !fusion.merged(other, robot)) continue;
    const auto traj = trajectories.find(other);
    if (traj == trajectories.end()) continue;
    const auto T_world_other =
        io::poseAtTime(traj->second, t_s, params.max_gap_s, params.max_gap_s);
    if (!T_world_other) continue;
    placed.push_back(
        {T_camera_world * *T_world_other * body.T_base_camera.inverse(), body.min_m, body.max_m});
  }
  return placed;
}

}  // namespace

BodyCarveStats carveRobotBodies(std::vector<RobotMap>& maps, const FusionResult& fusion,
                                const std::map<int, Trajectory>& trajectories,
                                const std::map<int, RobotBody>& bodies,
                                const BodyCarveParams& params) {
  if (const std::string why = params.validate(); !why.empty()) throw ConfigError("carve: " + why);
  BodyCarveStats stats;
  if (!params.enabled || bodies.empty()) return stats;
  const PoseGraph& g = fusion.graph;
  for (RobotMap& m : maps) {
    for (Keyframe& kf : m.keyframes) {
      if (kf.frame.depth.empty() || !g.hasNode({m.robot_id, kf.index})) continue;
      ++stats.keyframes;
      const std::vector<PlacedBody> placed =
          placeBodies(m.robot_id, kf.frame.timestamp_s, g.node({m.robot_id, kf.index}).T_world_node,
                      fusion, trajectories, bodies, params);
      stats.placements += placed.size();
      if (placed.empty()) continue;
      const std::size_t n =
          carveBoxes(kf.frame.depth, kf.frame.intrinsics, placed, params.margin_m);
      stats.pixels += n;
      stats.keyframes_carved += n > 0;
    }
  }
  return stats;
}

BodyCarveStats carveRobotBodies(const KeyframeImages& images, const std::vector<int>& robots,
                                const FusionResult& fusion,
                                const std::map<int, Trajectory>& trajectories,
                                const std::map<int, RobotBody>& bodies,
                                const BodyCarveParams& params, CarveMasks& masks) {
  if (const std::string why = params.validate(); !why.empty()) throw ConfigError("carve: " + why);
  BodyCarveStats stats;
  if (!params.enabled || bodies.empty()) return stats;
  const PoseGraph& g = fusion.graph;
  for (int robot : robots)
    for (std::int64_t index : images.withDepth(robot)) {
      const NodeId id{robot, index};
      if (!g.hasNode(id)) continue;
      ++stats.keyframes;
      std::shared_ptr<const Frame> frame = images.frame(id, ImageNeed::kDepth);
      const std::vector<PlacedBody> placed = placeBodies(
          robot, frame->timestamp_s, g.node(id).T_world_node, fusion, trajectories, bodies, params);
      stats.placements += placed.size();
      if (placed.empty()) continue;
      // Carved on a copy of the depth, kept as the pixels it cleared.
      DepthImage depth = frame->depth;
      const Intrinsics K = frame->intrinsics;
      frame.reset();
      std::vector<std::uint32_t> cleared;
      const std::size_t n = carveBoxes(depth, K, placed, params.margin_m, &cleared);
      stats.pixels += n;
      stats.keyframes_carved += n > 0;
      if (n > 0) {
        std::sort(cleared.begin(), cleared.end());
        masks[id] = std::move(cleared);
      }
    }
  return stats;
}

}  // namespace mapfuse::fusion
