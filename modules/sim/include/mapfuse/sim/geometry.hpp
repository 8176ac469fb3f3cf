#pragma once
// Triangle meshes of the scene, grouped by material: the room, furniture and posters (world
// frame) and the TurtleBot-like robot model (robot base frame: origin on the floor under the
// base centre, x forward, z up). Texture coordinates are in metres / repeat length, so textures
// keep their physical size on every surface.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/sim/scene.hpp"

namespace mapfuse::sim {

struct Mesh {
  std::vector<Eigen::Vector3f> points, normals;
  std::vector<Eigen::Vector2f> tcoords;
  std::vector<std::array<int, 3>> triangles;

  /// A planar quad: corner `origin`, edges `du` and `dv` (normal du x dv), texture coordinates
  /// scaled by 1 / repeat_m (repeat_m = 0: the texture once over the quad).
  void addQuad(const Eigen::Vector3f& origin, const Eigen::Vector3f& du, const Eigen::Vector3f& dv,
               double repeat_m);
  /// An axis-aligned box (before `yaw` about z through its centre), faces pointing outwards.
  void addBox(const Eigen::Vector3f& center, const Eigen::Vector3f& size, double yaw_rad,
              double repeat_m);
  /// A vertical cylinder standing on z = z0, with both caps.
  void addCylinder(const Eigen::Vector2f& center, float radius, float z0, float height,
                   double repeat_m, int segments = 32);
  void append(const Mesh& other);
  bool empty() const { return triangles.empty(); }
};

struct Material {
  TextureKind texture = TextureKind::kPlain;
  std::array<double, 3> tint{0.8, 0.8, 0.8};
  std::uint64_t seed = 0;  ///< texture seed
  double ambient = 0.35, diffuse = 0.7, specular = 0.05;
  int tag36h11_id = -1;  ///< >= 0: the texture is this AprilTag (tag36h11) instead of `texture`
};

struct Surface {
  std::string name;  ///< "floor", "wall", "furniture 3", "poster 2", "robot base", ...
  Material material;
  Mesh mesh;
};

/// The scene with its seeded layout applied: furniture moved by up to layout_jitter_m (and then
/// layout_jitter_m = 0), so that writing and re-reading it gives the same geometry.
Scene resolveLayout(const Scene& scene);

/// Static geometry (room, furniture, posters) in world coordinates.
std::vector<Surface> buildStaticScene(const Scene& scene);

/// The robot model in its base frame (round base, stacked plates, posts, Kinect-like box).
std::vector<Surface> buildRobotModel(const RobotParams& robot, std::uint64_t seed);

/// Radius of the robot base, height of the model's top and of its bottom (the base's clearance
/// above the floor), metres.
inline constexpr double kRobotRadiusM = 0.175;
inline constexpr double kRobotHeightM = 0.47;
inline constexpr double kRobotBottomM = 0.012;

/// The tag of a robot with `tag: true`: a vertical tag36h11 panel on the back (facing -x) just
/// outside the plates, its centre at kTagCentreInBase in the base frame. The panel shows the
/// whole 10x10-cell tag image (white border included); the black square AprilTag measures
/// (kTagSizeM, the `tagsize` of apriltag's pose estimate) is 8 of those cells. The camera sits at
/// 0.45 m looking level, so the top plate (0.38 m) is seen edge-on and cannot carry the tag.
inline constexpr double kTagPanelM = 0.20;
inline constexpr double kTagSizeM = kTagPanelM * 8.0 / 10.0;
inline constexpr double kTagCentreXM = -0.177, kTagCentreZM = 0.24;

/// Writes the union of `surfaces` as a binary PLY triangle mesh (vertex colour = material tint),
/// atomically. Throws IoError.
void writeMeshPly(const std::vector<Surface>& surfaces, const std::string& path);

}  // namespace mapfuse::sim
