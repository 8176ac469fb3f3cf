#pragma once
// The grabber of a simulated robot: its rendering (`mapfuse simulate`, or an earlier `mapfuse
// run` in <out>/sim) read as a TUM folder, with the camera the scene was rendered with.
#include <filesystem>
#include <string>

#include "mapfuse/core/config.hpp"

namespace mapfuse {

/// A `tum` grabber for `robot_folder` (<rendering>/<robot name>). The intrinsics and image size
/// come from the rendering's scene.yaml (`camera:`), so a scene rendered at another size or
/// focal length is read as rendered; without that file, the TUM default (Kinect v1, 640x480).
/// `what` names the stage in errors ("robot1.grabber").
StageSpec simulatedGrabber(const Config& cfg, const std::filesystem::path& robot_folder,
                           const std::string& what);

}  // namespace mapfuse
