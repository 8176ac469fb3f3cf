#include "mapfuse/pipeline/simulated_robot.hpp"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/pipeline/builtins.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {
namespace fs = std::filesystem;

/// A rendering as the simulator writes it: <dir>/scene.yaml and <dir>/robot1/ (TUM layout), one
/// frame of width x height.
void writeRendering(const fs::path& dir, int width, int height, bool with_scene) {
  const fs::path r = dir / "robot1";
  fs::create_directories(r / "rgb");
  fs::create_directories(r / "depth");
  io::writeColorImage(ColorImage(width, height, 120), (r / "rgb/1.000000.png").string());
  io::writeDepthPng(DepthImage(width, height, 2.0f), (r / "depth/1.000000.png").string(), 5000.0);
  std::ofstream(r / "rgb.txt") << "# timestamp filename\n1.000000 rgb/1.000000.png\n";
  std::ofstream(r / "depth.txt") << "# timestamp filename\n1.000000 depth/1.000000.png\n";
  if (with_scene)
    std::ofstream(dir / "scene.yaml") << "seed: 1\ncamera:\n  fx: 262.5\n  fy: 262.5\n  cx: 159.5\n"
                                         "  cy: 119.5\n  width: "
                                      << width << "\n  height: " << height << "\n  rate_hz: 10\n";
}

// A scene rendered at another size (`--set 'simulate.set=[camera.width=320,...]'`) was read with
// the TUM default camera and failed at the first frame ("depth image ... is 320x240 pixels,
// expected 640x480").
TEST(SimulatedRobot, IsReadWithTheCameraTheSceneWasRenderedWith) {
  test::TempDir dir;
  writeRendering(dir.path(), 320, 240, true);
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg = Config::fromString("robots: []\n", "p.yaml");
  const StageSpec spec = simulatedGrabber(cfg, dir.path() / "robot1", "robot1.grabber");
  EXPECT_EQ(spec.type, "tum");
  auto grabber = registry.of<Grabber>().create(cfg, spec);
  const GrabResult r = grabber->grab();
  ASSERT_EQ(r.status, GrabResult::Status::kOk);
  EXPECT_EQ(r.frame.depth.width(), 320);
  EXPECT_EQ(r.frame.intrinsics.width, 320);
  EXPECT_EQ(r.frame.intrinsics.height, 240);
  EXPECT_DOUBLE_EQ(r.frame.intrinsics.fx, 262.5);
  EXPECT_DOUBLE_EQ(r.frame.intrinsics.cy, 119.5);
}

TEST(SimulatedRobot, WithoutTheScenesDescriptionTheTumDefaultApplies) {
  test::TempDir dir;
  writeRendering(dir.path(), 640, 480, false);
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg = Config::fromString("robots: []\n", "p.yaml");
  auto grabber = registry.of<Grabber>().create(
      cfg, simulatedGrabber(cfg, dir.path() / "robot1", "robot1.grabber"));
  const GrabResult r = grabber->grab();
  ASSERT_EQ(r.status, GrabResult::Status::kOk);
  EXPECT_DOUBLE_EQ(r.frame.intrinsics.fx, 525.0);
  EXPECT_EQ(r.frame.intrinsics.width, 640);
}

TEST(SimulatedRobot, AnUnreadableSceneDescriptionIsAnInputErrorNamingIt) {
  test::TempDir dir;
  writeRendering(dir.path(), 320, 240, false);
  std::ofstream(dir.path() / "scene.yaml") << "camera: [unclosed\n";
  const Config cfg = Config::fromString("robots: []\n", "p.yaml");
  try {
    simulatedGrabber(cfg, dir.path() / "robot1", "robot1.grabber");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.yaml"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mapfuse
