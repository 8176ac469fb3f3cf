#pragma once
// One 640x480 input frame for the mapping benchmarks: frame 0 of 7-Scenes (with its ground-truth
// pose) when the shared data is present, else a synthetic slanted plane.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/frame.hpp"

namespace mapfuse::bench {

using mapfuse::Frame;

struct Input {
  Frame frame;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  std::string name;
};

inline std::filesystem::path dataDir() {
  if (const char* env = std::getenv("MAPFUSE_DATA"); env && *env) return env;
  return MAPFUSE_DEFAULT_DATA_DIR;
}

inline Input loadInput(int index = 0) {
  Input in;
  in.frame.intrinsics = mapfuse::Intrinsics{585.0, 585.0, 320.0, 240.0, 640, 480};
  in.frame.depth = mapfuse::DepthImage(640, 480);
  in.frame.color = mapfuse::ColorImage(640, 480, 128);
  const auto dir = dataDir() / "7scenes-redkitchen";
  char stem[32];
  std::snprintf(stem, sizeof(stem), "frame-%06d", index);
  const auto name = [&](const char* ext) { return std::string(stem) + ext; };
  const cv::Mat depth = cv::imread((dir / name(".depth.png")).string(), cv::IMREAD_UNCHANGED);
  const cv::Mat bgr = cv::imread((dir / name(".color.jpg")).string(), cv::IMREAD_COLOR);
  if (depth.type() == CV_16UC1 && bgr.type() == CV_8UC3 && depth.cols == 640 && depth.rows == 480) {
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const auto d = depth.at<std::uint16_t>(v, u);
        in.frame.depth.at(u, v) = (d == 0 || d == 65535) ? 0.0f : d * 0.001f;
        for (int k = 0; k < 3; ++k) in.frame.color.at(u, v, k) = bgr.at<cv::Vec3b>(v, u)[2 - k];
      }
    Eigen::Matrix4d M;
    std::ifstream pose(dir / name(".pose.txt"));
    for (int i = 0; i < 16; ++i) pose >> M(i / 4, i % 4);
    if (pose) in.T_world_camera = Eigen::Isometry3d(M);
    in.name = "7scenes-" + std::string(stem);
  } else {
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) in.frame.depth.at(u, v) = 1.0f + 0.003f * u;
    in.name = "synthetic-plane";
  }
  return in;
}

inline const Input& input() {
  static const Input in = loadInput();
  return in;
}

}  // namespace mapfuse::bench
