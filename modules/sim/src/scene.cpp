#include "mapfuse/sim/scene.hpp"

#include <algorithm>
#include <cmath>

#include "mapfuse/core/error.hpp"
#include "mapfuse/sim/path.hpp"

namespace mapfuse::sim {
namespace {

std::string checkColor(const std::vector<double>& c, const char* name) {
  if (c.size() != 3) return std::string(name) + " must have 3 values (RGB in [0, 1])";
  for (double x : c)
    if (!(x >= 0.0 && x <= 1.0)) return std::string(name) + " values must be in [0, 1]";
  return "";
}

bool allFinite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

/// parseParams, but tolerating the keys in `extra` (handled by the caller).
template <class P>
P parseStrict(const Config& cfg, const YAML::Node& node, const std::string& owner,
              const std::vector<std::string>& extra = {}) {
  if (node.IsDefined() && !node.IsNull() && !node.IsMap())
    throw ConfigError(cfg.where(node) + ": " + owner + " must be a map, got '" +
                      describeNode(node) + "'");
  P p;
  ParamReader reader(cfg, node, owner);
  p.visit(reader);
  std::vector<std::string> allowed = reader.knownKeys();
  allowed.insert(allowed.end(), extra.begin(), extra.end());
  if (node.IsDefined() && node.IsMap()) checkKeys(cfg, node, allowed, owner);
  if (const std::string problem = p.validate(); !problem.empty())
    throw ConfigError(cfg.where(node) + ": invalid " + owner + ": " + problem);
  return p;
}

template <class P>
std::vector<P> parseList(const Config& cfg, const YAML::Node& node, const std::string& owner) {
  std::vector<P> out;
  if (!node.IsDefined() || node.IsNull()) return out;
  if (!node.IsSequence())
    throw ConfigError(cfg.where(node) + ": " + owner + " must be a list, got '" +
                      describeNode(node) + "'");
  for (std::size_t i = 0; i < node.size(); ++i)
    out.push_back(parseStrict<P>(cfg, node[i], owner + " " + std::to_string(i)));
  return out;
}

std::vector<Eigen::Vector2d> parseWaypoints(const Config& cfg, const YAML::Node& node,
                                            const std::string& owner) {
  auto fail = [&](const YAML::Node& at, const std::string& what) {
    return ConfigError(cfg.where(at) + ": path of " + owner + " " + what);
  };
  if (!node.IsSequence()) throw fail(node, "must be a list of [x, y] waypoints");
  std::vector<Eigen::Vector2d> out;
  for (const auto& item : node) {
    if (!item.IsSequence() || item.size() != 2)
      throw fail(item, "has a waypoint that is not [x, y]");
    try {
      out.emplace_back(item[0].as<double>(), item[1].as<double>());
    } catch (const YAML::Exception&) {
      throw fail(item, "has a waypoint with a non-numeric coordinate");
    }
    if (!out.back().allFinite()) throw fail(item, "has a non-finite waypoint");
  }
  if (out.size() < 2) throw fail(node, "needs at least two waypoints");
  for (std::size_t i = 0; i + 1 < out.size(); ++i)
    if ((out[i + 1] - out[i]).norm() < 1e-6)
      throw fail(node[i + 1], "repeats waypoint " + std::to_string(i));
  return out;
}

YAML::Node vectorNode(const std::vector<double>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (double x : v) n.push_back(x);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

template <class P>
YAML::Node flowParams(const P& p) {
  YAML::Node n = paramsToYaml(p);
  for (auto kv : n)
    if (kv.second.IsSequence()) kv.second.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

}  // namespace

std::string RoomParams::validate() const {
  if (size_m.size() != 2 || !allFinite(size_m) || size_m[0] < 1.0 || size_m[1] < 1.0)
    return "size_m must be [x, y] with both at least 1 m";
  if (!(height_m >= 1.0 && height_m <= 20.0)) return "height_m must be in [1, 20]";
  if (auto e = checkColor(wall_color, "wall_color"); !e.empty()) return e;
  return checkColor(floor_color, "floor_color");
}

std::string FurnitureParams::validate() const {
  if (center_m.size() != 2 || !allFinite(center_m)) return "center_m must be [x, y]";
  if (size_m.size() != 3 || !allFinite(size_m)) return "size_m must be [x, y, z]";
  for (double s : size_m)
    if (!(s > 0.005)) return "size_m values must be > 5 mm";
  if (!std::isfinite(yaw_deg)) return "yaw_deg must be finite";
  return checkColor(color, "color");
}

std::string PosterParams::validate() const {
  if (count < 0 || count > 200) return "count must be in [0, 200]";
  if (!(min_size_m > 0.05 && max_size_m >= min_size_m && max_size_m < 5.0))
    return "poster sizes must satisfy 0.05 < min_size_m <= max_size_m < 5";
  if (!(center_height_m > 0)) return "center_height_m must be > 0";
  return "";
}

std::string LightParams::validate() const {
  if (position_m.size() != 3 || !allFinite(position_m)) return "position_m must be [x, y, z]";
  if (!(intensity >= 0.0 && intensity <= 1.0)) return "intensity must be in [0, 1]";
  return "";
}

std::string CameraParams::validate() const {
  if (auto e = intrinsics().validate(); !e.empty()) return e;
  // The VTK camera is set from a vertical view angle and a window centre, which gives square
  // pixels only.
  if (std::abs(fx - fy) > 1e-9 * fx) return "fx must equal fy (square pixels)";
  if (!(rate_hz > 0 && rate_hz <= 1000)) return "rate_hz must be in (0, 1000]";
  if (!(mount_height_m > 0.05 && mount_height_m < 3.0))
    return "mount_height_m must be in (0.05, 3)";
  if (!std::isfinite(mount_forward_m) || std::abs(mount_forward_m) > 0.5)
    return "mount_forward_m must be within [-0.5, 0.5]";
  if (!(std::abs(tilt_deg) < 80)) return "tilt_deg must be within (-80, 80)";
  if (!(min_depth_m > 0.05 && max_depth_m > min_depth_m && max_depth_m <= 13.0))
    return "depth range must satisfy 0.05 < min_depth_m < max_depth_m <= 13 (16-bit PNG at 5000/m)";
  return "";
}

std::string NoiseParams::validate() const {
  if (!(axial_coeff >= 0 && axial_coeff < 0.1)) return "axial_coeff must be in [0, 0.1)";
  if (!(baseline_focal_px_m > 0)) return "baseline_focal_px_m must be > 0";
  if (!(disparity_step_px >= 0)) return "disparity_step_px must be >= 0";
  if (!(grazing_angle_deg > 0 && grazing_angle_deg <= 90))
    return "grazing_angle_deg must be in (0, 90]";
  if (!(edge_jump_m > 0)) return "edge_jump_m must be > 0";
  for (double p : {edge_dropout, random_dropout})
    if (!(p >= 0 && p <= 1)) return "dropout probabilities must be in [0, 1]";
  if (!(color_sigma >= 0 && color_sigma < 100)) return "color_sigma must be in [0, 100)";
  if (!(blur_sigma_px >= 0 && blur_sigma_px <= 5)) return "blur_sigma_px must be in [0, 5]";
  return "";
}

std::string RobotParams::validate() const {
  if (name.empty() || name.find_first_of("/\\") != std::string::npos || name == "." || name == "..")
    return "name must be a non-empty folder name";
  if (id < 0) return "id must be >= 0";
  if (auto e = checkColor(color, "color"); !e.empty()) return e;
  if (!(speed_mps > 0 && speed_mps < 5)) return "speed_mps must be in (0, 5)";
  if (!(turn_radius_m > 0.01)) return "turn_radius_m must be > 0.01";
  if (!(start_delay_s >= 0)) return "start_delay_s must be >= 0";
  return "";
}

int Scene::frameCount() const {
  if (frames > 0) return frames;
  double duration = 0;
  for (const auto& r : robots)
    duration = std::max(duration, Path(r.waypoints, r.params.speed_mps, r.params.turn_radius_m,
                                       r.params.start_delay_s)
                                      .duration());
  return static_cast<int>(std::floor(duration * camera.rate_hz)) + 1;
}

Scene parseScene(const Config& cfg) {
  const YAML::Node& root = cfg.root();
  if (!root.IsMap()) throw ConfigError(cfg.file() + ": a scene must be a YAML map");
  checkKeys(cfg, root,
            {"seed", "frames", "layout_jitter_m", "room", "camera", "noise", "posters", "lights",
             "furniture", "robots"},
            "scene");
  Scene s;
  auto scalar = [&](const char* key, auto& value) {
    const YAML::Node n = root[key];
    if (!n.IsDefined() || n.IsNull()) return;
    using T = std::decay_t<decltype(value)>;
    try {
      if (!n.IsScalar()) throw YAML::Exception(YAML::Mark(), "not a scalar");
      value = n.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(cfg.where(n) + ": scene key '" + key + "' expects a number, got '" +
                        describeNode(n) + "'");
    }
  };
  scalar("seed", s.seed);
  scalar("frames", s.frames);
  scalar("layout_jitter_m", s.layout_jitter_m);
  if (s.frames < 0) throw ConfigError(cfg.where(root["frames"]) + ": frames must be >= 0");
  if (!(s.layout_jitter_m >= 0 && s.layout_jitter_m < 1.0))
    throw ConfigError(cfg.where(root["layout_jitter_m"]) + ": layout_jitter_m must be in [0, 1)");
  s.room = parseStrict<RoomParams>(cfg, root["room"], "room");
  s.camera = parseStrict<CameraParams>(cfg, root["camera"], "camera");
  // `noise: false` / `noise: true` as a shorthand for {enabled: ...}.
  const YAML::Node noise = root["noise"];
  if (noise.IsDefined() && noise.IsScalar()) {
    try {
      s.noise.enabled = noise.as<bool>();
    } catch (const YAML::Exception&) {
      throw ConfigError(cfg.where(noise) + ": noise must be true, false or a map, got '" +
                        describeNode(noise) + "'");
    }
  } else {
    s.noise = parseStrict<NoiseParams>(cfg, noise, "noise");
  }
  s.posters = parseStrict<PosterParams>(cfg, root["posters"], "posters");
  s.lights = parseList<LightParams>(cfg, root["lights"], "light");
  if (!root["lights"].IsDefined()) s.lights = {LightParams{{0.0, 0.0, s.room.height_m - 0.3}, 0.7}};
  s.furniture = parseList<FurnitureParams>(cfg, root["furniture"], "furniture");

  const YAML::Node robots = require(cfg, root, "robots", "scene");
  if (!robots.IsSequence() || robots.size() == 0)
    throw ConfigError(cfg.where(robots) + ": robots must be a non-empty list");
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const std::string owner = "robot " + std::to_string(i);
    RobotSpec r;
    r.params = parseStrict<RobotParams>(cfg, robots[i], owner, {"path"});
    if (r.params.id == 0) r.params.id = static_cast<int>(i) + 1;
    r.waypoints = parseWaypoints(cfg, require(cfg, robots[i], "path", owner), owner);
    for (const auto& other : s.robots) {
      if (other.params.name == r.params.name)
        throw ConfigError(cfg.where(robots[i]) + ": two robots are named '" + r.params.name + "'");
      if (other.params.id == r.params.id)
        throw ConfigError(cfg.where(robots[i]) + ": two robots have id " +
                          std::to_string(r.params.id));
    }
    const double hx = 0.5 * s.room.size_m[0], hy = 0.5 * s.room.size_m[1];
    for (const auto& w : r.waypoints)
      if (std::abs(w.x()) > hx - 0.2 || std::abs(w.y()) > hy - 0.2)
        throw ConfigError(cfg.where(robots[i]["path"]) + ": waypoint (" + std::to_string(w.x()) +
                          ", " + std::to_string(w.y()) + ") of " + r.params.name +
                          " is within 0.2 m of a wall or outside the room");
    s.robots.push_back(std::move(r));
  }
  return s;
}

Scene loadScene(const std::string& path, const std::vector<std::string>& overrides) {
  return parseScene(Config::load(path, overrides));
}

YAML::Node sceneToYaml(const Scene& s) {
  YAML::Node root(YAML::NodeType::Map);
  root["seed"] = s.seed;
  root["frames"] = s.frameCount();
  root["layout_jitter_m"] = s.layout_jitter_m;
  root["room"] = flowParams(s.room);
  root["camera"] = flowParams(s.camera);
  root["noise"] = flowParams(s.noise);
  root["posters"] = flowParams(s.posters);
  for (const auto& l : s.lights) root["lights"].push_back(flowParams(l));
  for (const auto& f : s.furniture) {
    YAML::Node n = flowParams(f);
    n.SetStyle(YAML::EmitterStyle::Flow);
    root["furniture"].push_back(n);
  }
  for (const auto& r : s.robots) {
    YAML::Node n = flowParams(r.params);
    if (!r.params.tag) n.remove("tag");  // scenes without tags are written as before
    YAML::Node path(YAML::NodeType::Sequence);
    for (const auto& w : r.waypoints) path.push_back(vectorNode({w.x(), w.y()}));
    path.SetStyle(YAML::EmitterStyle::Flow);
    n["path"] = path;
    root["robots"].push_back(n);
  }
  return root;
}

}  // namespace mapfuse::sim
