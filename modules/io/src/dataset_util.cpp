#include "dataset_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/io/image_io.hpp"
#include "text_parse.hpp"

namespace mapfuse::io::detail {

namespace fs = std::filesystem;

void requireFolder(const std::string& path, const char* what) {
  std::error_code ec;
  if (path.empty()) throw IoError(std::string(what) + " folder is not set (parameter 'path')");
  if (!fs::exists(path, ec))
    throw IoError(std::string(what) + " folder '" + path + "' does not exist");
  if (!fs::is_directory(path, ec))
    throw IoError(std::string(what) + " folder '" + path + "' is not a folder");
}

std::vector<std::string> listFiles(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.is_regular_file()) out.push_back(entry.path().filename().string());
  if (ec) throw IoError("cannot list folder '" + dir + "': " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<double> readNumbers(const std::string& path) {
  std::string text;
  try {
    text = readFile(path);
  } catch (const IoError&) {
    throw IoError("cannot read '" + path + "': it does not exist or is not readable");
  }
  std::vector<double> out;
  forEachLine(text, [&](std::size_t line, std::string_view content) {
    for (auto f : splitFields(content)) out.push_back(parseDouble(f, path, line, "value"));
  });
  return out;
}

Eigen::Isometry3d parseRigid4x4(const std::vector<double>& v, const std::string& where) {
  if (v.size() != 16)
    throw IoError(where + " expected a 4x4 matrix (16 numbers), found " + std::to_string(v.size()));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<std::size_t>(r * 4 + c)];
  if (std::abs(m(3, 0)) > 1e-6 || std::abs(m(3, 1)) > 1e-6 || std::abs(m(3, 2)) > 1e-6 ||
      std::abs(m(3, 3) - 1.0) > 1e-6)
    throw IoError(where + " the last row of the 4x4 matrix is not (0 0 0 1)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = m;
  // 7-Scenes (KinectFusion) rotations are off SO(3) by up to ~4e-4 and files print ~7 digits:
  // accept small deviations and project onto SO(3).
  if (!isValidPose(T, 1e-2))
    throw IoError(where + " the 4x4 matrix is not a rigid transform (" + describePose(T) + ")");
  return orthonormalized(T);
}

void decodeImages(Frame& frame, const std::string& color_path, const std::string& depth_path,
                  double depth_units_per_m, ImageDecoder& decoder, StageTimes& times) {
  const ImageSize size = ImageSize::of(frame.intrinsics);
  {
    ScopedTimer t(times["depth_decode"]);
    frame.depth = decoder.readDepth(depth_path, depth_units_per_m, size);
  }
  if (!color_path.empty()) {
    ScopedTimer t(times["color_decode"]);
    const Intrinsics& k = frame.color_intrinsics ? *frame.color_intrinsics : frame.intrinsics;
    frame.color = decoder.readColor(color_path, ImageSize::of(k));
  }
  frame.source = depth_path;
}

}  // namespace mapfuse::io::detail
