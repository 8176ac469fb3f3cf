#include "robot_bodies.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>

#include "mapfuse/core/camera_mount.hpp"
#include "mapfuse/core/params.hpp"
#if MAPFUSE_HAVE_SIM
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/motion.hpp"
#include "mapfuse/sim/scene.hpp"
#endif

namespace mapfuse {

CarveSetup carveSetup(const Config& cfg, const PipelineSpec& spec) {
  CarveSetup s;
  s.params = parseParams<fusion::BodyCarveParams>(cfg, spec.fusion.carve, "fusion.carve");
  if (!s.params.enabled) return s;
  std::vector<std::string> simulated;
#if MAPFUSE_HAVE_SIM
  fusion::RobotBody scene_body;
  if (spec.simulate.enabled()) {
    // Every robot of a scene is the same model on the same camera mount (sim/geometry.hpp).
    const sim::Scene scene = sim::loadScene(spec.simulate.scene, spec.simulate.sets);
    for (const auto& r : scene.robots) simulated.push_back(r.params.name);
    const double r = sim::kRobotRadiusM;
    scene_body.min_m = {-r, -r, sim::kRobotBottomM};
    scene_body.max_m = {r, r, sim::kRobotHeightM};
    scene_body.T_base_camera = sim::cameraToBase(scene.camera);
  }
#endif
  for (const RobotSpec& r : spec.robots) {
    const bool in_scene = (r.simulated || r.grabber.type.empty()) &&
                          std::find(simulated.begin(), simulated.end(), r.name) != simulated.end();
#if MAPFUSE_HAVE_SIM
    if (in_scene && !s.params.hasBody()) {
      s.bodies[r.id] = scene_body;
      continue;
    }
#endif
    (void)in_scene;
    if (s.params.hasBody()) s.bodies[r.id] = s.params.body();
  }
  return s;
}

nlohmann::json carveRobots(const Config& cfg, const PipelineSpec& spec,
                           const fusion::KeyframeImages& images, const std::vector<int>& robots,
                           const fusion::FusionResult& fused,
                           const std::map<int, Trajectory>& trajectories,
                           fusion::CarveMasks& masks) {
  const CarveSetup setup = carveSetup(cfg, spec);
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  const fusion::BodyCarveStats st = fusion::carveRobotBodies(images, robots, fused, trajectories,
                                                             setup.bodies, setup.params, masks);
  return {{"robots_with_body", setup.bodies.size()},
          {"margin_m", setup.params.margin_m},
          {"keyframes", st.keyframes},
          {"keyframes_carved", st.keyframes_carved},
          {"placements", st.placements},
          {"pixels", st.pixels},
          {"cpu_s", static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC},
          {"wall_ms",
           std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
               .count()}};
}

}  // namespace mapfuse
