// Camera models: the file readers (ROS camera-info YAML, Open3D camera_intrinsic.json), the
// distortion model names, and undistortion against the forward model.
#include "mapfuse/io/camera_model.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"
#include "test_helpers.hpp"

namespace mapfuse::io {
namespace {

using testing::ioErrorOf;
using testing::writeText;

TEST(CameraModel, ReadsRosCameraInfoYaml) {
  test::TempDir dir;
  const auto path = dir / "kinect.yaml";
  writeText(path,
            "image_width: 640\nimage_height: 480\ncamera_name: rgb\n"
            "camera_matrix: {rows: 3, cols: 3, data: [517.3, 0, 318.6, 0, 516.5, 255.3, 0, 0, 1]}\n"
            "distortion_model: plumb_bob\n"
            "distortion_coefficients: {rows: 1, cols: 5, data: [0.2624, -0.9531, -0.0054, "
            "0.0026, 1.1633]}\n");
  const CameraModel m = readCameraModel(path.string());
  EXPECT_EQ(m.pinhole.fx, 517.3);
  EXPECT_EQ(m.pinhole.cy, 255.3);
  EXPECT_EQ(m.pinhole.width, 640);
  EXPECT_EQ(m.model, DistortionModel::kRadTan);
  ASSERT_EQ(m.coefficients.size(), 5u);
  EXPECT_EQ(m.coefficients[4], 1.1633);
  EXPECT_TRUE(m.distorted());
}

TEST(CameraModel, ReadsOpen3dIntrinsicJsonColumnMajor) {
  test::TempDir dir;
  const auto path = dir / "camera_intrinsic.json";
  writeText(path,
            R"({"width": 640, "height": 480, "intrinsic_matrix": [525.0, 0.0, 0.0, 0.0, 526.0, )"
            R"(0.0, 319.5, 239.5, 1.0]})");
  const CameraModel m = readCameraModel(path.string());
  EXPECT_EQ(m.pinhole.fx, 525.0);
  EXPECT_EQ(m.pinhole.fy, 526.0);
  EXPECT_EQ(m.pinhole.cx, 319.5);
  EXPECT_EQ(m.pinhole.cy, 239.5);
  EXPECT_FALSE(m.distorted());
}

TEST(CameraModel, UnknownModelAndWrongCoefficientCountAreNamed) {
  const double k[9] = {525, 0, 319.5, 0, 525, 239.5, 0, 0, 1};
  EXPECT_NE(ioErrorOf([&] {
              cameraModelFromRos("kannala", {0, 0, 0, 0}, k, 640, 480, "cam");
            }).find("cam: distortion model 'kannala' is unknown"),
            std::string::npos);
  EXPECT_NE(ioErrorOf([&] {
              cameraModelFromRos("equidistant", {0.1}, k, 640, 480, "cam");
            }).find("takes 4 coefficients, got 1"),
            std::string::npos);
  test::TempDir dir;
  writeText(dir / "bad.yaml", "image_width: 640\n");
  EXPECT_NE(ioErrorOf([&] { readCameraModel((dir / "bad.yaml").string()); }).find("bad.yaml"),
            std::string::npos);
}

/// A bright dot drawn where the forward model puts pixel (u, v) lands back at (u, v).
class Undistortion : public ::testing::TestWithParam<DistortionModel> {};

TEST_P(Undistortion, MovesEachPixelBackToItsPinholePlace) {
  CameraModel m;
  m.pinhole = {500, 500, 320, 240, 640, 480};
  m.model = GetParam();
  m.coefficients = GetParam() == DistortionModel::kRadTan
                       ? std::vector<double>{-0.25, 0.08, 0.001, -0.001, 0.0}
                       : std::vector<double>{0.05, -0.01, 0.002, 0.0};
  const Undistorter undistort(m);
  for (const auto& [u, v] : {std::pair<int, int>{100, 80}, {320, 240}, {560, 400}, {50, 430}}) {
    double ud, vd;
    distortPixel(m, u, v, &ud, &vd);
    DepthImage depth(640, 480);
    depth.at(static_cast<int>(std::lround(ud)), static_cast<int>(std::lround(vd))) = 2.0f;
    const DepthImage out = undistort.depth(depth, "test");
    double su = 0, sv = 0, n = 0;
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x)
        if (out.at(x, y) > 0) {
          EXPECT_EQ(out.at(x, y), 2.0f);  // nearest: never a blend
          su += x, sv += y, ++n;
        }
    ASSERT_GT(n, 0) << u << "," << v;
    EXPECT_NEAR(su / n, u, 1.0) << u << "," << v;
    EXPECT_NEAR(sv / n, v, 1.0) << u << "," << v;
  }
}

INSTANTIATE_TEST_SUITE_P(Models, Undistortion,
                         ::testing::Values(DistortionModel::kRadTan, DistortionModel::kEquidistant),
                         [](const auto& info) {
                           return info.param == DistortionModel::kRadTan ? "RadTan" : "Equidistant";
                         });

}  // namespace
}  // namespace mapfuse::io
