#pragma once
// A simulated multi-robot scene as written in YAML (resources/sim/*.yaml, docs/simulator.md):
// a room with furniture, posters and lights, and robots with RGB-D cameras driving along
// waypoint paths. World frame: x, y horizontal, z up, metres; the floor is z = 0.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/core/params.hpp"

namespace mapfuse::sim {

/// Procedural texture kinds (texture.hpp); every surface of the scene has one.
enum class TextureKind { kPlain, kWood, kTiles, kCarpet, kBrick, kConcrete, kPoster };

inline const EnumTable<TextureKind>& textureKinds() {
  static const EnumTable<TextureKind> kTable{
      {"plain", TextureKind::kPlain},  {"wood", TextureKind::kWood},
      {"tiles", TextureKind::kTiles},  {"carpet", TextureKind::kCarpet},
      {"brick", TextureKind::kBrick},  {"concrete", TextureKind::kConcrete},
      {"poster", TextureKind::kPoster}};
  return kTable;
}

struct RoomParams {
  std::vector<double> size_m{8.0, 6.0};  ///< x extent, y extent; centred on the origin
  double height_m = 2.8;
  TextureKind floor = TextureKind::kWood;
  TextureKind walls = TextureKind::kConcrete;
  TextureKind ceiling = TextureKind::kPlain;
  std::vector<double> wall_color{0.85, 0.82, 0.75};
  std::vector<double> floor_color{0.75, 0.55, 0.35};

  template <class V>
  void visit(V& v) {
    v.param("size_m", size_m, "m", "Room extent along x and y; the room is centred on the origin.");
    v.param("height_m", height_m, "m", "Ceiling height.");
    v.choice("floor", floor, textureKinds(), "Floor texture.");
    v.choice("walls", walls, textureKinds(), "Wall texture.");
    v.choice("ceiling", ceiling, textureKinds(), "Ceiling texture.");
    v.param("wall_color", wall_color, "", "Wall tint, RGB in [0, 1].");
    v.param("floor_color", floor_color, "", "Floor tint, RGB in [0, 1].");
  }
  std::string validate() const;
};

enum class FurnitureType { kBox, kCylinder, kTable, kShelf };

struct FurnitureParams {
  FurnitureType type = FurnitureType::kBox;
  std::vector<double> center_m{0.0, 0.0};     ///< x, y of the footprint centre
  std::vector<double> size_m{0.5, 0.5, 0.5};  ///< x, y, z before yaw (cylinder: diameter = x)
  double yaw_deg = 0.0;
  TextureKind texture = TextureKind::kWood;
  std::vector<double> color{0.7, 0.5, 0.3};

  template <class V>
  void visit(V& v) {
    v.choice("type", type,
             EnumTable<FurnitureType>{{"box", FurnitureType::kBox},
                                      {"cylinder", FurnitureType::kCylinder},
                                      {"table", FurnitureType::kTable},
                                      {"shelf", FurnitureType::kShelf}},
             "Kind of furniture.");
    v.param("center_m", center_m, "m", "Footprint centre [x, y] on the floor.");
    v.param("size_m", size_m, "m", "Extent [x, y, z] before yaw; a cylinder's diameter is x.");
    v.param("yaw_deg", yaw_deg, "deg", "Rotation about the vertical axis.");
    v.choice("texture", texture, textureKinds(), "Surface texture.");
    v.param("color", color, "", "Tint, RGB in [0, 1].");
  }
  std::string validate() const;
};

/// Posters of random patterns hung on the walls at seeded positions (feature-rich landmarks).
struct PosterParams {
  int count = 10;
  double min_size_m = 0.5;
  double max_size_m = 1.1;
  double center_height_m = 1.3;

  template <class V>
  void visit(V& v) {
    v.param("count", count, "", "Number of posters placed on the walls (seeded).");
    v.param("min_size_m", min_size_m, "m", "Smallest poster side.");
    v.param("max_size_m", max_size_m, "m", "Largest poster side.");
    v.param("center_height_m", center_height_m, "m", "Mean height of a poster's centre.");
  }
  std::string validate() const;
};

struct LightParams {
  std::vector<double> position_m{0.0, 0.0, 2.5};
  double intensity = 0.6;

  template <class V>
  void visit(V& v) {
    v.param("position_m", position_m, "m", "Point light position [x, y, z].");
    v.param("intensity", intensity, "", "Light intensity in [0, 1].");
  }
  std::string validate() const;
};

/// The RGB-D camera of every robot: pinhole intrinsics (Kinect v1 by default), rate and mount.
struct CameraParams {
  double fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5;
  int width = 640, height = 480;
  double rate_hz = 30.0;
  double mount_height_m = 0.45;
  double mount_forward_m = 0.05;
  double tilt_deg = 0.0;
  double min_depth_m = 0.5;
  double max_depth_m = 4.5;

  template <class V>
  void visit(V& v) {
    v.param("fx", fx, "px", "Focal length along u (must equal fy).");
    v.param("fy", fy, "px", "Focal length along v.");
    v.param("cx", cx, "px", "Principal point u.");
    v.param("cy", cy, "px", "Principal point v.");
    v.param("width", width, "px", "Image width.");
    v.param("height", height, "px", "Image height.");
    v.param("rate_hz", rate_hz, "Hz", "Frame rate.");
    v.param("mount_height_m", mount_height_m, "m", "Optical centre above the floor.");
    v.param("mount_forward_m", mount_forward_m, "m", "Optical centre ahead of the base centre.");
    v.param("tilt_deg", tilt_deg, "deg", "Downward tilt of the optical axis.");
    v.param("min_depth_m", min_depth_m, "m", "No depth closer than this (Kinect v1: 0.5).");
    v.param("max_depth_m", max_depth_m, "m", "No depth farther than this (Kinect v1: 4.5).");
  }
  std::string validate() const;
  Intrinsics intrinsics() const { return {fx, fy, cx, cy, width, height}; }
};

/// Kinect-v1-like sensor noise (sensor_noise.hpp). `noise: false` in YAML turns it off.
struct NoiseParams {
  bool enabled = true;
  double axial_coeff = 1.4e-3;        ///< sigma_z = axial_coeff * z^2
  double baseline_focal_px_m = 39.4;  ///< b*f of the disparity (7.5 cm * 525 px)
  double disparity_step_px = 0.125;   ///< disparity quantisation (1/8 px)
  double grazing_angle_deg = 75.0;    ///< dropouts above this angle of incidence
  double edge_jump_m = 0.05;          ///< depth edge: neighbour difference above jump * z
  double edge_dropout = 0.6;          ///< probability of losing a depth-edge pixel
  double random_dropout = 0.005;      ///< probability of losing any pixel
  double color_sigma = 3.0;           ///< colour noise, 8-bit levels
  double blur_sigma_px = 0.7;         ///< Gaussian blur of the colour image

  template <class V>
  void visit(V& v) {
    v.param("enabled", enabled, "", "Apply noise (false: exact depth and colour).");
    v.param("axial_coeff", axial_coeff, "1/m", "Axial depth noise sigma = coeff * z^2.");
    v.param("baseline_focal_px_m", baseline_focal_px_m, "px*m",
            "Baseline times focal length of the disparity.");
    v.param("disparity_step_px", disparity_step_px, "px", "Disparity quantisation step.");
    v.param("grazing_angle_deg", grazing_angle_deg, "deg",
            "Angle of incidence above which depth drops out.");
    v.param("edge_jump_m", edge_jump_m, "m/m",
            "A depth edge is a neighbour difference above this times the depth.");
    v.param("edge_dropout", edge_dropout, "", "Probability that a depth-edge pixel drops out.");
    v.param("random_dropout", random_dropout, "", "Probability that any depth pixel drops out.");
    v.param("color_sigma", color_sigma, "levels", "Gaussian colour noise (8-bit levels).");
    v.param("blur_sigma_px", blur_sigma_px, "px", "Gaussian blur of the colour image (0: off).");
  }
  std::string validate() const;
};

struct RobotParams {
  std::string name = "robot";
  int id = 0;  ///< 0: its position in the list, counted from 1
  std::vector<double> color{0.2, 0.2, 0.2};
  TextureKind texture = TextureKind::kPlain;
  double speed_mps = 0.3;
  double turn_radius_m = 0.35;
  double start_delay_s = 0.0;
  bool tag = false;

  template <class V>
  void visit(V& v) {
    v.param("name", name, "", "Folder name of the robot's output.");
    v.param("id", id, "", "Robot id (0: position in the list, from 1).");
    v.param("color", color, "", "Colour of the base, RGB in [0, 1].");
    v.choice("texture", texture, textureKinds(), "Texture of the base.");
    v.param("speed_mps", speed_mps, "m/s", "Driving speed along the path.");
    v.param("turn_radius_m", turn_radius_m, "m", "Radius of the arcs that round the corners.");
    v.param("start_delay_s", start_delay_s, "s", "Time standing still before driving off.");
    v.param("tag", tag, "",
            "Wear an AprilTag tag36h11 with id = robot id on the back of the body (marker "
            "baseline of the robot detector); off: the model is unchanged.");
  }
  std::string validate() const;
};

struct RobotSpec {
  RobotParams params;
  std::vector<Eigen::Vector2d> waypoints;  ///< x, y in metres; at least two
};

struct Scene {
  std::uint64_t seed = 1;
  int frames = 0;  ///< 0: until the last robot reaches its final waypoint
  double layout_jitter_m = 0.0;
  RoomParams room;
  CameraParams camera;
  NoiseParams noise;
  PosterParams posters;
  std::vector<LightParams> lights;
  std::vector<FurnitureParams> furniture;
  std::vector<RobotSpec> robots;

  /// Frames rendered per robot (resolves frames = 0 from the paths).
  int frameCount() const;
};

/// Parses a scene (strict: unknown keys and wrong types throw ConfigError with file:line).
Scene parseScene(const Config& cfg);
/// Config::load + parseScene; `overrides` are --set key=value strings (e.g. seed=3).
Scene loadScene(const std::string& path, const std::vector<std::string>& overrides = {});
/// The resolved scene (every default written out), loadable again by parseScene.
YAML::Node sceneToYaml(const Scene& scene);

}  // namespace mapfuse::sim
