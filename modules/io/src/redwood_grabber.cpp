#include "mapfuse/io/redwood.hpp"

#include <filesystem>

#include "dataset_util.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "text_parse.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

bool hasExtension(const std::string& name, std::initializer_list<const char*> exts) {
  std::string ext = fs::path(name).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* e : exts)
    if (ext == e) return true;
  return false;
}

std::vector<std::string> imagesIn(const std::string& dir, std::initializer_list<const char*> exts) {
  std::vector<std::string> out;
  for (const auto& name : detail::listFiles(dir))
    if (hasExtension(name, exts)) out.push_back((fs::path(dir) / name).string());
  return out;
}

}  // namespace

std::string RedwoodParams::validate() const {
  if (auto e = range.validate(); !e.empty()) return e;
  if (auto e = camera.validate(); !e.empty()) return e;
  if (!(depth_units_per_m > 0)) return "depth_units_per_m must be > 0";
  if (!(fps > 0)) return "fps must be > 0";
  return "";
}

std::map<std::int64_t, Eigen::Isometry3d> readOpen3dLog(const std::string& path) {
  std::string text;
  try {
    text = readFile(path);
  } catch (const IoError&) {
    throw IoError("cannot read trajectory '" + path + "': it does not exist or is not readable");
  }
  std::map<std::int64_t, Eigen::Isometry3d> out;
  std::int64_t frame = -1;
  std::size_t header_line = 0;
  std::vector<double> values;
  detail::forEachLine(text, [&](std::size_t line, std::string_view content) {
    const auto f = detail::splitFields(content);
    if (f.empty()) return;
    if (frame < 0) {
      if (f.size() != 3)
        throw IoError(detail::where(path, line) + "expected a header 'i j n', found " +
                      std::to_string(f.size()) + " values");
      frame = static_cast<std::int64_t>(detail::parseUnsigned(f[0], path, line, "frame index"));
      header_line = line;
      values.clear();
      return;
    }
    if (f.size() != 4)
      throw IoError(detail::where(path, line) + "expected a matrix row of 4 numbers, found " +
                    std::to_string(f.size()));
    for (auto v : f) values.push_back(detail::parseDouble(v, path, line, "matrix entry"));
    if (values.size() == 16) {
      out[frame] = detail::parseRigid4x4(values, detail::where(path, header_line));
      frame = -1;
    }
  });
  if (frame >= 0)
    throw IoError(detail::where(path, header_line) + "truncated: the 4x4 matrix of frame " +
                  std::to_string(frame) + " is incomplete");
  return out;
}

RedwoodGrabber::RedwoodGrabber(Params params) : p_(std::move(params)) {
  detail::requireFolder(p_.path, "Redwood");
  const std::string color_dir = (fs::path(p_.path) / "color").string();
  const std::string depth_dir = (fs::path(p_.path) / "depth").string();
  detail::requireFolder(depth_dir, "Redwood depth");
  depths_ = imagesIn(depth_dir, {".png"});
  if (depths_.empty())
    throw IoError("Redwood depth folder '" + depth_dir + "' holds no .png files");
  if (p_.load_color) {
    detail::requireFolder(color_dir, "Redwood colour");
    colors_ = imagesIn(color_dir, {".jpg", ".jpeg", ".png"});
    if (colors_.size() != depths_.size())
      throw IoError("Redwood folder '" + p_.path + "': color/ has " +
                    std::to_string(colors_.size()) + " images but depth/ has " +
                    std::to_string(depths_.size()));
  }
  std::vector<std::int64_t> numbers(depths_.size());
  for (std::size_t i = 0; i < numbers.size(); ++i) numbers[i] = static_cast<std::int64_t>(i);
  selected_ = p_.range.select(numbers);
  if (selected_.empty())
    throw ConfigError("Redwood folder '" + p_.path + "' has " + std::to_string(depths_.size()) +
                      " frames; the range " + p_.range.str() + " selects none");

  if (p_.trajectory.empty()) {
    std::vector<std::string> logs;
    for (const auto& name : detail::listFiles(p_.path))
      if (hasExtension(name, {".log"})) logs.push_back((fs::path(p_.path) / name).string());
    if (logs.size() == 1) trajectory_path_ = logs.front();
  } else if (p_.trajectory != "none") {
    const fs::path t(p_.trajectory);
    trajectory_path_ = (t.is_absolute() ? t : fs::path(p_.path) / t).string();
  }
  if (!trajectory_path_.empty()) groundtruth_ = readOpen3dLog(trajectory_path_);
}

GrabResult RedwoodGrabber::doGrab() {
  GrabResult r;
  const std::optional<std::size_t> next = nextSelected();
  if (!next) return r;
  const std::size_t i = *next;
  Frame& f = r.frame;
  f.sequence = static_cast<std::int64_t>(i);
  f.timestamp_s = static_cast<double>(i) / p_.fps;
  f.intrinsics = p_.camera.intrinsics();
  detail::decodeImages(f, p_.load_color ? colors_[i] : std::string(), depths_[i],
                       p_.depth_units_per_m, decoder_, mutableTimes());
  if (auto it = groundtruth_.find(f.sequence); it != groundtruth_.end())
    f.T_world_camera_gt = it->second;
  r.status = GrabResult::Status::kOk;
  return r;
}

std::string RedwoodGrabber::doDescribe() const {
  return "Redwood folder " + p_.path + " (" + std::to_string(selected_.size()) + " of " +
         std::to_string(depths_.size()) + " frames, " +
         (trajectory_path_.empty() ? std::string("no ground truth")
                                   : "ground truth " + trajectory_path_) +
         ")";
}

}  // namespace mapfuse::io
