#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/openni2.hpp"
#include "mapfuse/io/redwood.hpp"
#include "mapfuse/io/seven_scenes.hpp"
#include "mapfuse/io/tum.hpp"
#include "mapfuse/test/support.hpp"
#include "test_helpers.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;
using testing::grabAll;
using testing::ioErrorOf;
using testing::makeGrabber;
using testing::writeText;

Eigen::Matrix4d readMatrix(const fs::path& p) {
  std::ifstream in(p);
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) in >> m(r, c);
  return m;
}

void expectDepthInMetres(const DepthImage& d, float lo, float hi) {
  std::size_t valid = 0;
  for (std::size_t i = 0; i < d.pixelCount(); ++i) {
    const float z = d.data()[i];
    if (z == 0) continue;
    ++valid;
    ASSERT_GE(z, lo);
    ASSERT_LE(z, hi);
  }
  EXPECT_GT(valid, d.pixelCount() / 3);
}

TEST(SevenScenes, FirstFiveFrames) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  auto g = makeGrabber("{type: seven_scenes, params: {path: '" + dir.string() +
                       "', first: 0, last: 4}}");
  ASSERT_EQ(g->size(), std::size_t{5});
  EXPECT_FALSE(g->isLive());
  EXPECT_NE(g->describe().find("0..4"), std::string::npos) << g->describe();
  g->setRobotId(2);
  const auto frames = grabAll(*g);
  ASSERT_EQ(frames.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    const Frame& f = frames[static_cast<std::size_t>(i)];
    EXPECT_EQ(f.robot_id, 2);
    EXPECT_EQ(f.sequence, i);
    EXPECT_DOUBLE_EQ(f.timestamp_s, i / 30.0);
    EXPECT_EQ(f.intrinsics.fx, 585.0);
    EXPECT_EQ(f.intrinsics.fy, 585.0);
    EXPECT_EQ(f.intrinsics.cx, 320.0);
    EXPECT_EQ(f.intrinsics.cy, 240.0);
    ASSERT_TRUE(f.color_intrinsics.has_value());
    EXPECT_EQ(f.color_intrinsics->fx, 585.0);
    EXPECT_EQ(f.depth.width(), 640);
    EXPECT_EQ(f.color.width(), 640);
    expectDepthInMetres(f.depth, 0.2f, 10.0f);
    ASSERT_TRUE(f.T_world_camera_gt.has_value());
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.pose.txt", i);
    // Translation as in the file; the printed rotations are off SO(3) by up to ~4e-4
    // (KinectFusion), so the grabber projects them onto SO(3): equal within 5e-4.
    const Eigen::Matrix4d file = readMatrix(dir / name);
    EXPECT_TRUE(f.T_world_camera_gt->translation().isApprox(file.block<3, 1>(0, 3), 1e-12));
    EXPECT_LT((f.T_world_camera_gt->matrix() - file).cwiseAbs().maxCoeff(), 5e-4);
    EXPECT_TRUE(isValidPose(*f.T_world_camera_gt, 1e-9));
    EXPECT_NE(f.source.find("depth.png"), std::string::npos);
  }
  // Consecutive frames at 30 Hz move little.
  EXPECT_LT(
      (frames[1].T_world_camera_gt->translation() - frames[0].T_world_camera_gt->translation())
          .norm(),
      0.05);
  EXPECT_EQ(g->grab().status, GrabResult::Status::kEnd);
  EXPECT_EQ(g->times().all().at("depth_decode").count(), 5u);
  EXPECT_EQ(g->times().all().at("grab").count(), 7u);  // 5 frames and two kEnd
}

TEST(SevenScenes, ColourCameraIntrinsics) {
  // 7-Scenes gives the depth camera's pinhole only; the colour camera's is a parameter (Kinect v1's
  // colour camera: 525 px), each number defaulting to the depth camera's.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  auto g = makeGrabber("{type: seven_scenes, params: {path: '" + dir.string() +
                       "', first: 3, last: 3, color_fx: 525, color_fy: 526, color_cy: 239.5}}");
  const auto frames = grabAll(*g);
  ASSERT_EQ(frames.size(), 1u);
  const Frame& f = frames[0];
  EXPECT_EQ(f.intrinsics.fx, 585.0);  // depth unchanged
  ASSERT_TRUE(f.color_intrinsics.has_value());
  EXPECT_EQ(f.color_intrinsics->fx, 525.0);
  EXPECT_EQ(f.color_intrinsics->fy, 526.0);
  EXPECT_EQ(f.color_intrinsics->cx, 320.0);  // not given: the depth camera's
  EXPECT_EQ(f.color_intrinsics->cy, 239.5);
  try {
    (void)makeGrabber("{type: seven_scenes, params: {path: '" + dir.string() +
                      "', color_fx: -525}}");
    ADD_FAILURE() << "a negative colour focal length was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("color_fx"), std::string::npos) << e.what();
  }
}

TEST(SevenScenes, StrideAndDefaultRange) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  SevenScenesParams p;
  p.path = dir.string();
  EXPECT_EQ(SevenScenesGrabber(p).size(), std::size_t{1000});
  p.range.first = 10;
  p.range.last = 20;
  p.range.stride = 5;
  p.load_color = false;
  SevenScenesGrabber g(p);
  EXPECT_TRUE(g.intrinsicsFromFile());
  ASSERT_EQ(g.size(), std::size_t{3});
  const auto frames = grabAll(g);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].sequence, 10);
  EXPECT_EQ(frames[1].sequence, 15);
  EXPECT_EQ(frames[2].sequence, 20);
  EXPECT_TRUE(frames[0].color.empty());
}

TEST(SevenScenes, MissingFolderAndBadParams) {
  test::TempDir tmp;
  const std::string missing = (tmp / "nowhere").string();
  EXPECT_NE(ioErrorOf([&] {
              makeGrabber("{type: seven_scenes, params: {path: '" + missing + "'}}");
            }).find("'" + missing + "' does not exist"),
            std::string::npos);
  EXPECT_THROW(makeGrabber("{type: seven_scenes, params: {path: x, stride: 0}}"), ConfigError);
  EXPECT_THROW(makeGrabber("{type: seven_scenes, params: {path: x, first: 5, last: 2}}"),
               ConfigError);
  EXPECT_THROW(makeGrabber("{type: seven_scenes, params: {path: x, strid: 2}}"), ConfigError);
  // An empty folder has no frames.
  EXPECT_NE(ioErrorOf([&] {
              makeGrabber("{type: seven_scenes, params: {path: '" + tmp.path().string() + "'}}");
            }).find("no frame-"),
            std::string::npos);
}

TEST(SevenScenes, CorruptDepthNamesTheFile) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  test::TempDir tmp;
  for (const char* f : {"camera-intrinsics.txt", "frame-000000.color.jpg", "frame-000000.pose.txt",
                        "frame-000001.color.jpg", "frame-000001.depth.png"})
    fs::copy_file(dir / f, tmp / f);
  writeText(tmp / "frame-000000.depth.png", "garbage, not a PNG at all");
  auto g = makeGrabber("{type: seven_scenes, params: {path: '" + tmp.path().string() + "'}}");
  EXPECT_EQ(g->size(), std::size_t{2});
  const auto msg = ioErrorOf([&] { g->grab(); });
  EXPECT_NE(msg.find((tmp / "frame-000000.depth.png").string()), std::string::npos) << msg;
  // The next frame is fine and has no pose file (no ground truth).
  const auto r = g->grab();
  ASSERT_EQ(r.status, GrabResult::Status::kOk);
  EXPECT_FALSE(r.frame.T_world_camera_gt.has_value());
}

// The pose file as the grabber reads it, for tools that read one frame's pose without the grabber
// (bench gicp): a truncated or non-rigid matrix is an error naming the file, not "no pose".
TEST(SevenScenes, PoseFileIsCheckedAsTheGrabberChecksIt) {
  test::TempDir tmp;
  writeText(tmp / "ok.pose.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_NEAR(readSevenScenesPose((tmp / "ok.pose.txt").string()).translation().x(), 0.5, 1e-12);
  writeText(tmp / "short.pose.txt", "1 0 0 0.5\n0 1 0 0\n");
  EXPECT_NE(ioErrorOf([&] {
              readSevenScenesPose((tmp / "short.pose.txt").string());
            }).find("short.pose.txt: expected a 4x4 matrix"),
            std::string::npos);
  writeText(tmp / "scaled.pose.txt", "2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n");
  EXPECT_NE(ioErrorOf([&] {
              readSevenScenesPose((tmp / "scaled.pose.txt").string());
            }).find("not a rigid transform"),
            std::string::npos);
}

/// A TUM folder in a TempDir made of the single TUM frame of rgbd-single-frames, listed 3 times.
struct TumFolder {
  test::TempDir tmp;
  explicit TumFolder(const fs::path& other_formats, bool with_gt) {
    fs::create_directories(tmp / "rgb");
    fs::create_directories(tmp / "depth");
    const double t0 = 1305031102.0;
    std::string rgb = "# color images\n# file: 'x.bag'\n# timestamp filename\n";
    std::string depth = "# depth maps\n# file: 'x.bag'\n# timestamp filename\n";
    for (int i = 0; i < 3; ++i) {
      const std::string tc = std::to_string(t0 + i * 0.0333);
      const std::string td = std::to_string(t0 + i * 0.0333 + 0.005);
      fs::copy_file(other_formats / "TUM_color.png", tmp / ("rgb/" + tc + ".png"));
      fs::copy_file(other_formats / "TUM_depth.png", tmp / ("depth/" + td + ".png"));
      rgb += tc + " rgb/" + tc + ".png\n";
      depth += td + " depth/" + td + ".png\n";
    }
    // An unmatched colour image far away in time.
    rgb += std::to_string(t0 + 5.0) + " rgb/none.png\n";
    writeText(tmp / "rgb.txt", rgb);
    writeText(tmp / "depth.txt", depth);
    if (with_gt) {
      // 100 Hz ground truth moving +1 m/s along x.
      std::string gt = "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
      for (int k = 0; k < 20; ++k) {
        const double t = t0 - 0.01 + k * 0.01;
        gt += std::to_string(t) + " " + std::to_string(t - t0) + " 0 1.5 0 0 0 1\n";
      }
      writeText(tmp / "groundtruth.txt", gt);
    }
  }
};

TEST(Tum, AssemblesFolderAssociatesAndInterpolatesGroundTruth) {
  MAPFUSE_REQUIRE_DATA(other, "rgbd-single-frames/other_formats");
  TumFolder folder(other, true);
  auto g = makeGrabber("{type: tum, params: {path: '" + folder.tmp.path().string() + "'}}");
  ASSERT_EQ(g->size(), std::size_t{3});
  EXPECT_NE(g->describe().find("with ground truth"), std::string::npos);
  const auto frames = grabAll(*g);
  ASSERT_EQ(frames.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const Frame& f = frames[static_cast<std::size_t>(i)];
    EXPECT_NEAR(f.timestamp_s, 1305031102.0 + i * 0.0333 + 0.005, 1e-6);
    EXPECT_EQ(f.intrinsics.fx, 525.0);
    EXPECT_EQ(f.intrinsics.cx, 319.5);
    EXPECT_FALSE(f.color.empty());
    expectDepthInMetres(f.depth, 0.3f, 10.0f);  // at 1000 per metre it would reach 42 m
    ASSERT_TRUE(f.T_world_camera_gt.has_value());
    // Interpolated x equals time since t0.
    EXPECT_NEAR(f.T_world_camera_gt->translation().x(), i * 0.0333 + 0.005, 1e-5);
    EXPECT_NEAR(f.T_world_camera_gt->translation().z(), 1.5, 1e-9);
  }
}

TEST(Tum, ClockOffsetShiftsStampsNotGroundTruth) {
  MAPFUSE_REQUIRE_DATA(other, "rgbd-single-frames/other_formats");
  TumFolder folder(other, true);
  const std::string path = folder.tmp.path().string();
  const auto plain = grabAll(*makeGrabber("{type: tum, params: {path: '" + path + "'}}"));
  const auto shifted =
      grabAll(*makeGrabber("{type: tum, params: {path: '" + path + "', clock_offset_s: -2.5}}"));
  ASSERT_EQ(plain.size(), shifted.size());
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_DOUBLE_EQ(shifted[i].timestamp_s, plain[i].timestamp_s - 2.5);
    ASSERT_TRUE(plain[i].T_world_camera_gt && shifted[i].T_world_camera_gt);
    EXPECT_TRUE(plain[i].T_world_camera_gt->isApprox(*shifted[i].T_world_camera_gt, 0.0));
  }
}

TEST(Tum, AssociationsFileAndPresets) {
  MAPFUSE_REQUIRE_DATA(other, "rgbd-single-frames/other_formats");
  TumFolder folder(other, false);
  // associations.txt wins over rgb.txt/depth.txt: only the first pair listed.
  std::ifstream rgb(folder.tmp / "rgb.txt"), depth(folder.tmp / "depth.txt");
  std::string line, rgb_line, depth_line;
  while (std::getline(rgb, line))
    if (line[0] != '#') {
      rgb_line = line;
      break;
    }
  while (std::getline(depth, line))
    if (line[0] != '#') {
      depth_line = line;
      break;
    }
  writeText(folder.tmp / "associations.txt", rgb_line + " " + depth_line + "\n");
  auto g = makeGrabber("{type: tum, params: {path: '" + folder.tmp.path().string() +
                       "', camera: freiburg1}}");
  ASSERT_EQ(g->size(), std::size_t{1});
  const auto r = g->grab();
  ASSERT_EQ(r.status, GrabResult::Status::kOk);
  EXPECT_DOUBLE_EQ(r.frame.intrinsics.fx, 517.3);
  EXPECT_FALSE(r.frame.T_world_camera_gt.has_value());
  EXPECT_THROW(makeGrabber("{type: tum, params: {path: x, camera: freiburg9}}"), ConfigError);
  EXPECT_THROW(makeGrabber("{type: tum, params: {path: x, fx: 500}}"), ConfigError);
  EXPECT_DOUBLE_EQ(tumIntrinsics(TumCamera::kFreiburg3).fy, 539.2);
}

TEST(Tum, AssociationIsUniqueAndWithinTolerance) {
  const std::vector<std::pair<double, std::string>> rgb = {{0.00, "a"}, {0.03, "b"}, {0.10, "c"}};
  const std::vector<std::pair<double, std::string>> depth = {
      {0.01, "1"}, {0.015, "2"}, {0.031, "3"}, {0.5, "4"}};
  const auto a = associateByTimestamp(rgb, depth, 0.02);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].rgb, "a");  // 0.01-0.00 beats 0.015-0.00
  EXPECT_EQ(a[0].depth, "1");
  EXPECT_EQ(a[1].rgb, "b");
  EXPECT_EQ(a[1].depth, "3");
}

TEST(Tum, BadListLineNamesFileAndLine) {
  test::TempDir tmp;
  writeText(tmp / "depth.txt", "# comment\n1.0 depth/1.png\n2.0\n");
  writeText(tmp / "rgb.txt", "1.0 rgb/1.png\n");
  const auto msg =
      ioErrorOf([&] { makeGrabber("{type: tum, params: {path: '" + tmp.path().string() + "'}}"); });
  EXPECT_NE(msg.find((tmp / "depth.txt").string() + ":3:"), std::string::npos) << msg;
}

TEST(Tum, EightBitDepthIsAnError) {
  MAPFUSE_REQUIRE_DATA(other, "rgbd-single-frames/other_formats");
  TumFolder folder(other, false);
  // Replace the first depth map by an 8-bit PNG.
  std::string first;
  for (const auto& e : fs::directory_iterator(folder.tmp / "depth"))
    if (first.empty() || e.path().string() < first) first = e.path().string();
  fs::remove(first);
  writeColorImage(ColorImage(640, 480), first);
  auto g = makeGrabber("{type: tum, params: {path: '" + folder.tmp.path().string() + "'}}");
  const auto msg = ioErrorOf([&] { g->grab(); });
  EXPECT_NE(msg.find(first), std::string::npos) << msg;
  EXPECT_NE(msg.find("8-bit"), std::string::npos) << msg;
}

TEST(Redwood, SingleFramesWithLogTrajectory) {
  MAPFUSE_REQUIRE_DATA(dir, "rgbd-single-frames");
  auto g = makeGrabber("{type: redwood, params: {path: '" + dir.string() + "'}}");
  ASSERT_EQ(g->size(), std::size_t{5});
  EXPECT_NE(g->describe().find("odometry.log"), std::string::npos) << g->describe();
  const auto frames = grabAll(*g);
  ASSERT_EQ(frames.size(), 5u);
  for (const auto& f : frames) {
    EXPECT_EQ(f.intrinsics.fx, 525.0);
    EXPECT_EQ(f.intrinsics.cy, 239.5);
    EXPECT_EQ(f.color.width(), 640);
    expectDepthInMetres(f.depth, 0.1f, 10.0f);
    ASSERT_TRUE(f.T_world_camera_gt.has_value());
  }
  // odometry.log frame 0 is a pure translation (2, 2, -0.3); frame 1 has x = 1.99962.
  EXPECT_TRUE(frames[0].T_world_camera_gt->translation().isApprox(Eigen::Vector3d(2, 2, -0.3)));
  EXPECT_NEAR(frames[1].T_world_camera_gt->translation().x(), 1.99962, 1e-5);
  EXPECT_NEAR(frames[1].T_world_camera_gt->translation().z(), -0.300486, 1e-6);

  auto strided = makeGrabber("{type: redwood, params: {path: '" + dir.string() +
                             "', first: 1, stride: 2, trajectory: none}}");
  const auto two = grabAll(*strided);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].sequence, 1);
  EXPECT_EQ(two[1].sequence, 3);
  EXPECT_FALSE(two[0].T_world_camera_gt.has_value());
}

TEST(Redwood, TruncatedLogAndMissingDepthFolder) {
  test::TempDir tmp;
  fs::create_directories(tmp / "color");
  EXPECT_NE(ioErrorOf([&] {
              makeGrabber("{type: redwood, params: {path: '" + tmp.path().string() + "'}}");
            }).find((tmp / "depth").string()),
            std::string::npos);
  writeText(tmp / "t.log", "0 0 1\n1 0 0 0\n0 1 0 0\n");
  const auto msg = ioErrorOf([&] { readOpen3dLog((tmp / "t.log").string()); });
  EXPECT_NE(msg.find((tmp / "t.log").string() + ":1:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
}

TEST(OpenNI2, MissingRecordingIsAClearError) {
  test::TempDir tmp;
  const std::string oni = (tmp / "missing.oni").string();
  const auto msg = ioErrorOf([&] { makeGrabber("{type: openni2, params: {uri: '" + oni + "'}}"); });
  EXPECT_NE(msg.find(oni), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
}

TEST(OpenNI2, GarbageRecordingIsAnIoErrorNotACrash) {
  test::TempDir tmp;
  const std::string oni = (tmp / "garbage.oni").string();
  writeText(oni, "this is not an ONI recording");
  OpenNI2Params p;
  p.uri = oni;
  if (!openni2Available()) {
    EXPECT_THROW(OpenNI2Grabber{p}, UnavailableError);
    return;
  }
  try {
    OpenNI2Grabber g(p);
    ADD_FAILURE() << "opened a garbage recording";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(oni), std::string::npos) << e.what();
  } catch (const UnavailableError& e) {  // OpenNI2 installed without its file driver
    EXPECT_NE(std::string(e.what()).find("OpenNI2"), std::string::npos) << e.what();
  }
}

TEST(OpenNI2, UnknownDeviceIsUnavailableNotACrash) {
  try {
    makeGrabber("{type: openni2, params: {uri: 'no-such-device@0/0'}}");
    ADD_FAILURE() << "opened a device that does not exist";
  } catch (const UnavailableError& e) {
    EXPECT_NE(std::string(e.what()).find("OpenNI2"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\t'), std::string::npos) << e.what();
  }
}

TEST(Builtins, RegistersGrabbersAndExporters) {
  PluginRegistry registry;
  registerBuiltins(registry);
  EXPECT_EQ(
      registry.of<Grabber>().types(),
      (std::vector<std::string>{"openni2", "redwood", "rosbag", "rosbag2", "seven_scenes", "tum"}));
  EXPECT_TRUE(registry.of<Exporter>().has("ply"));
  EXPECT_TRUE(registry.of<Exporter>().has("pcd"));
  // Every parameter is documented.
  for (const auto& d : registry.describeAll())
    for (const auto& p : d.params) EXPECT_FALSE(p.doc.empty()) << d.type << "." << p.name;
}

}  // namespace
}  // namespace mapfuse::io
