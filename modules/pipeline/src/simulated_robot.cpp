#include "mapfuse/pipeline/simulated_robot.hpp"

#include <yaml-cpp/yaml.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse {

StageSpec simulatedGrabber(const Config& cfg, const std::filesystem::path& robot_folder,
                           const std::string& what) {
  YAML::Node n;
  n["type"] = "tum";
  n["params"]["path"] = robot_folder.string();
  const std::filesystem::path scene = robot_folder.parent_path() / "scene.yaml";
  if (std::filesystem::exists(scene)) {
    YAML::Node camera;
    try {
      camera = YAML::LoadFile(scene.string())["camera"];
    } catch (const YAML::Exception& e) {
      throw InputError(scene.string() + ": cannot read the rendering's scene (" + e.msg + ")");
    }
    if (camera && camera.IsMap()) {
      n["params"]["camera"] = "custom";
      for (const char* key : {"fx", "fy", "cx", "cy", "width", "height"})
        if (camera[key]) n["params"][key] = camera[key];
    }
  }
  return parseStageSpec(cfg, n, what);
}

}  // namespace mapfuse
