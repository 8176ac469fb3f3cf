#include "mapfuse/mapping/mapper.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"

namespace mapfuse {

namespace {

std::string frameName(const Frame& frame) {
  std::string name =
      "frame " + std::to_string(frame.sequence) + " of robot " + std::to_string(frame.robot_id);
  if (!frame.source.empty()) name += " (" + frame.source + ")";
  return name;
}

}  // namespace

void Mapper::integrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
  // 7-Scenes poses (KinectFusion, single precision) are orthonormal only to ~4e-4; 1e-3 still
  // rejects garbage and NaNs. The pose is re-orthonormalised before use.
  if (!isValidPose(T_world_camera, 1e-3))
    throw InputError("mapper: invalid pose for " + frameName(frame) +
                     " (non-finite entries or a rotation that is not orthonormal)");
  if (frame.depth.empty()) throw InputError("mapper: " + frameName(frame) + " has no depth image");
  const std::string problem = frame.intrinsics.validate();
  if (!problem.empty())
    throw InputError("mapper: invalid intrinsics for " + frameName(frame) + ": " + problem);
  if (frame.intrinsics.width != frame.depth.width() ||
      frame.intrinsics.height != frame.depth.height())
    throw InputError("mapper: intrinsics of " + frameName(frame) + " are for " +
                     std::to_string(frame.intrinsics.width) + "x" +
                     std::to_string(frame.intrinsics.height) + " but the depth image is " +
                     std::to_string(frame.depth.width()) + "x" +
                     std::to_string(frame.depth.height()));
  ScopedTimer timer(times_["integrate"]);
  doIntegrate(frame, orthonormalized(T_world_camera));
}

void Mapper::deintegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) {
  if (!canDeintegrate())
    throw ConfigError(
        "mapper: this map kind cannot take a frame back out (only voxel, mean colour, can)");
  if (frame.depth.empty()) throw InputError("mapper: " + frameName(frame) + " has no depth image");
  ScopedTimer timer(times_["deintegrate"]);
  doDeintegrate(frame, orthonormalized(T_world_camera));
}

void Mapper::exportNative(const std::string& path) const {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const std::vector<std::string> formats = nativeFormats();
  if (std::find(formats.begin(), formats.end(), ext) == formats.end()) {
    std::string valid;
    for (const auto& f : formats) valid += (valid.empty() ? "" : ", ") + f;
    throw ConfigError("mapper: cannot export '" + path + "': " +
                      (formats.empty() ? std::string("this map kind has no native format")
                                       : "valid extensions are " + valid));
  }
  doExportNative(path, ext);
}

void Mapper::doExportNative(const std::string& path, const std::string& /*extension*/) const {
  throw ConfigError("mapper: cannot export '" + path + "': this map kind has no native format");
}

void Mapper::rebuild(const std::vector<Keyframe>& keyframes,
                     const std::function<Eigen::Isometry3d(const Keyframe&)>& T_world_keyframe) {
  reset();
  for (const Keyframe& kf : keyframes) integrate(kf.frame, T_world_keyframe(kf));
}

void Mapper::merge(const Mapper& other) {
  if (!canMerge(other))
    throw ConfigError(
        "mapper: cannot merge this map: only maps of the same kind with the same parameters, of "
        "a kind that merges (voxel, mean colour), and not a map into itself");
  doMerge(other);
}

}  // namespace mapfuse
