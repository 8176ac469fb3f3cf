// Snapshots: option checks, up-axis choice, the no-display error, and (under a display, e.g.
// xvfb-run) a rendered PNG read back and checked for the map's and trajectory's colours.
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>
#include <vtkImageData.h>
#include <vtkPNGReader.h>
#include <vtkSmartPointer.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::render {
namespace {

/// A 2 m x 1.5 m red floor at z = 0 and a thin blue wall along its far edge.
PointCloudRGB floorAndWall() {
  PointCloudRGB map;
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j <= 150; ++j) {
      map.points.emplace_back(-1.0f + 0.01f * i, -0.75f + 0.01f * j, 0.0f);
      map.colors.push_back({220, 20, 20});
    }
  for (int i = 0; i <= 200; ++i)
    for (int k = 0; k <= 30; ++k) {
      map.points.emplace_back(-1.0f + 0.01f * i, 0.75f, 0.01f * k);
      map.colors.push_back({20, 20, 220});
    }
  return map;
}

/// A camera walking along x at 0.5 m height, looking along +y, image -y pointing up (+z).
TrajectoryOverlay walk(Rgb color) {
  TrajectoryOverlay t;
  t.color = color;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitX();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitY();
  for (int i = 0; i <= 20; ++i) {
    StampedPose p;
    p.timestamp_s = i;
    p.T_world_camera.linear() = R;
    p.T_world_camera.translation() = Eigen::Vector3d(-0.8 + 0.08 * i, -0.2 + 0.01 * (i % 3), 0.5);
    t.poses.push_back(p);
  }
  return t;
}

/// Sets or clears an environment variable for one scope and restores it afterwards.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value)
      setenv(name, value, 1);
    else
      unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_)
      setenv(name_, old_->c_str(), 1);
    else
      unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(Snapshot, ParsesViewsByName) {
  EXPECT_EQ(parseView("top"), View::kTop);
  EXPECT_EQ(parseView("perspective"), View::kPerspective);
  try {
    parseView("side");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("top, perspective"), std::string::npos);
  }
}

TEST(Snapshot, RejectsBadOptionsAndEmptyInput) {
  test::TempDir dir;
  SnapshotOptions bad;
  bad.width_px = 0;
  EXPECT_THROW(renderSnapshot(floorAndWall(), {}, bad, (dir / "a.png").string()), ConfigError);
  bad = SnapshotOptions{};
  bad.up = Eigen::Vector3d::Zero();
  EXPECT_THROW(renderSnapshot(floorAndWall(), {}, bad, (dir / "a.png").string()), ConfigError);
  EXPECT_THROW(renderSnapshot(PointCloudRGB{}, {}, SnapshotOptions{}, (dir / "a.png").string()),
               InputError);
}

TEST(Snapshot, UpAxisIsTheTrajectorysFlattestAxisSignedByTheCameras) {
  const auto map = floorAndWall();
  EXPECT_TRUE(
      resolveUpAxis(map, {walk({0, 255, 0})}, std::nullopt).isApprox(Eigen::Vector3d::UnitZ()));
  // 7-Scenes style: world y down, camera -y up.
  auto t = walk({0, 255, 0});
  const Eigen::Matrix3d flip = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (auto& p : t.poses) p.T_world_camera = Eigen::Isometry3d(flip) * p.T_world_camera;
  EXPECT_TRUE(resolveUpAxis(map, {t}, std::nullopt).isApprox(-Eigen::Vector3d::UnitZ()));
  // A loop in a plane tilted 20 degrees about x over a map without a floor: the loop's normal,
  // whatever the world axes.
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(20.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  TrajectoryOverlay loop;
  for (int i = 0; i < 36; ++i) {
    StampedPose p;
    p.T_world_camera.linear() = tilt * walk({0, 0, 0}).poses.front().T_world_camera.linear();
    p.T_world_camera.translation() =
        tilt * Eigen::Vector3d(std::cos(i * 0.17), 0.5 * std::sin(i * 0.17), 0.3);
    loop.poses.push_back(p);
  }
  EXPECT_LT((resolveUpAxis(PointCloudRGB{}, {loop}, std::nullopt) - tilt * Eigen::Vector3d::UnitZ())
                .norm(),
            1e-6);
  // Without trajectories: the map's flattest axis. Explicit: normalised as given.
  PointCloudRGB floor;
  for (int i = 0; i < 100; ++i)
    floor.points.emplace_back(0.03f * i, 0.02f * (i % 7), 0.001f * (i % 2));
  EXPECT_TRUE(resolveUpAxis(floor, {}, std::nullopt).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(
      resolveUpAxis(map, {}, Eigen::Vector3d(0, -2, 0)).isApprox(-Eigen::Vector3d::UnitY()));
}

TEST(Snapshot, TrajectoryColoursAreDistinct) {
  std::vector<Rgb> seen;
  for (int robot = 0; robot < 4; ++robot)
    for (bool gt : {false, true}) {
      const Rgb c = trajectoryColor(robot, gt);
      for (const auto& s : seen) EXPECT_NE(c, s);
      seen.push_back(c);
    }
}

TEST(Snapshot, WithoutDisplayThrowsUnavailableNamingXvfb) {
  ScopedEnv no_display("DISPLAY", nullptr);
  EXPECT_NE(offscreenUnavailableReason(), "");
  test::TempDir dir;
  try {
    renderSnapshot(floorAndWall(), {}, SnapshotOptions{}, (dir / "a.png").string());
    FAIL() << "expected UnavailableError";
  } catch (const UnavailableError& e) {
    EXPECT_NE(std::string(e.what()).find("xvfb-run"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

struct Counts {
  int width = 0, height = 0;
  double non_background = 0, reddish = 0, bluish = 0, greenish = 0;
};

Counts readBack(const std::filesystem::path& png) {
  auto reader = vtkSmartPointer<vtkPNGReader>::New();
  reader->SetFileName(png.string().c_str());
  reader->Update();
  vtkImageData* img = reader->GetOutput();
  Counts c;
  int dims[3];
  img->GetDimensions(dims);
  c.width = dims[0];
  c.height = dims[1];
  const int channels = img->GetNumberOfScalarComponents();
  const auto* px = static_cast<const unsigned char*>(img->GetScalarPointer());
  const double n = static_cast<double>(c.width) * c.height;
  for (int i = 0; i < c.width * c.height; ++i) {
    const int r = px[i * channels], g = px[i * channels + 1], b = px[i * channels + 2];
    if (r < 250 || g < 250 || b < 250) c.non_background += 1 / n;
    if (r > 150 && g < 80 && b < 80) c.reddish += 1 / n;
    if (b > 150 && r < 80 && g < 80) c.bluish += 1 / n;
    if (g > 150 && r < 80 && b < 80) c.greenish += 1 / n;
  }
  return c;
}

class SnapshotRendering : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string why = offscreenUnavailableReason();
    if (!why.empty()) GTEST_SKIP() << "no display for VTK (" << why << "); CI runs under xvfb-run";
  }
};

TEST_F(SnapshotRendering, TopViewShowsFloorWallAndTrajectory) {
  test::TempDir dir;
  SnapshotOptions o;
  o.view = View::kTop;
  o.width_px = 320;
  o.height_px = 240;
  o.point_size_px = 3.0f;
  const auto png = dir / "top.png";
  renderSnapshot(floorAndWall(), {walk({0, 230, 0})}, o, png.string());
  ASSERT_TRUE(std::filesystem::exists(png));
  // Nothing else left behind (the temporary file was renamed).
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()),
                          std::filesystem::directory_iterator()),
            1);
  const Counts c = readBack(png);
  EXPECT_EQ(c.width, 320);
  EXPECT_EQ(c.height, 240);
  // The 2 x 1.5 m floor fills most of a 4:3 image seen from above.
  EXPECT_GT(c.non_background, 0.6);
  EXPECT_GT(c.reddish, 0.5);
  EXPECT_GT(c.greenish, 0.003);  // a 3 px line across the image
  EXPECT_LT(c.bluish, 0.05);     // the wall is seen edge-on
}

TEST_F(SnapshotRendering, PerspectiveViewShowsTheWall) {
  test::TempDir dir;
  SnapshotOptions o;
  o.view = View::kPerspective;
  o.width_px = 320;
  o.height_px = 240;
  o.point_size_px = 3.0f;
  const auto png = dir / "persp.png";
  renderSnapshot(floorAndWall(), {walk({0, 230, 0})}, o, png.string());
  const Counts c = readBack(png);
  EXPECT_GT(c.non_background, 0.2);
  EXPECT_GT(c.reddish, 0.1);
  EXPECT_GT(c.bluish, 0.005);
  EXPECT_GT(c.greenish, 0.002);
}

TEST_F(SnapshotRendering, MissingDirectoryIsAnIoError) {
  test::TempDir dir;
  EXPECT_THROW(renderSnapshot(floorAndWall(), {}, SnapshotOptions{},
                              (dir / "no" / "such" / "a.png").string()),
               IoError);
}

}  // namespace
}  // namespace mapfuse::render
