#pragma once
// Off-screen VTK rendering of the scene from a robot's camera: colour, metric depth (from the
// z-buffer), and for every other robot its visible pixels (a per-robot depth pass compared with
// the full render), bounding box and visible fraction. VTK stays inside src/.
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/sim/scene.hpp"

namespace mapfuse::sim {

/// Another robot as seen from a camera.
struct RobotInView {
  int robot_index = 0;            ///< position in Scene::robots
  bool in_view = false;           ///< at least min_visible_px pixels visible
  int visible_px = 0;             ///< pixels where this robot is the nearest surface
  int silhouette_px = 0;          ///< pixels it would cover inside the image without occluders
  double visible_fraction = 0.0;  ///< visible share of its whole silhouette (occlusion and
                                  ///< image borders both count)
  int u_min = -1, v_min = -1, u_max = -1, v_max = -1;  ///< box of the visible pixels, inclusive
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
};

struct RenderedView {
  ColorImage color;
  DepthImage depth;                 ///< exact metric depth along the optical axis, 0 where nothing
  GrayImage labels;                 ///< 0: static scene or nothing, i + 1: robot i
  std::vector<RobotInView> robots;  ///< every robot but the camera's own
};

class SceneRenderer {
 public:
  /// Builds the VTK scene. Throws UnavailableError without a display (run under xvfb-run -a).
  explicit SceneRenderer(const Scene& resolved_scene, int min_visible_px = 20);
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  /// Renders from robot `camera_robot`'s camera at T_world_camera, with every robot i at
  /// T_world_base[i] (the camera's own robot is not drawn).
  RenderedView render(int camera_robot, const Eigen::Isometry3d& T_world_camera,
                      const std::vector<Eigen::Isometry3d>& T_world_base);
  /// The same into `out`, whose images are reused when they have the camera's size (a frame's
  /// worth of fresh memory costs a page fault every 4 KiB).
  void render(int camera_robot, const Eigen::Isometry3d& T_world_camera,
              const std::vector<Eigen::Isometry3d>& T_world_base, RenderedView& out);

  /// Wall time of each render() call's steps in ms: "draw", "readback", "visibility".
  const StageTimes& times() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes a top view of the scene (ceiling removed) with every robot's path and its start pose,
/// as PNG, atomically. Throws UnavailableError without a display.
void writeTopView(const Scene& resolved_scene, const std::string& png_path, int width_px = 1200);

}  // namespace mapfuse::sim
