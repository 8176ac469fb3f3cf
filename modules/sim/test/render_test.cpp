// Rendering: the consistency target (noise off, frame t's depth back-projected with its
// ground-truth pose agrees with frame t+5's), robots covering their boxes, the `tum` grabber
// reading the output as it is, and determinism. Needs a display: run under `xvfb-run -a`.
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/io/tum.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/motion.hpp"
#include "mapfuse/sim/renderer.hpp"
#include "mapfuse/sim/simulator.hpp"
#include "mapfuse/sim/visibility.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::sim {
namespace {

namespace fs = std::filesystem;

#define MAPFUSE_REQUIRE_DISPLAY()                                                 \
  if (const std::string why = render::offscreenUnavailableReason(); !why.empty()) \
  GTEST_SKIP() << "rendering needs a display (" << why << ")"

Scene roomScene(std::vector<std::string> sets = {}) {
  return loadScene((test::sourceDir() / "resources/sim/two_robots_room.yaml").string(), sets);
}

/// Bilinear interpolation of inverse depth (exact on planes) at (u, v); 0 when a neighbour is
/// missing or the four straddle a depth edge.
double sampleDepth(const DepthImage& d, double u, double v) {
  const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
  if (u0 < 0 || v0 < 0 || u0 + 1 >= d.width() || v0 + 1 >= d.height()) return 0;
  const double a = u - u0, b = v - v0;
  const float z[4] = {d.at(u0, v0), d.at(u0 + 1, v0), d.at(u0, v0 + 1), d.at(u0 + 1, v0 + 1)};
  const auto [lo, hi] = std::minmax({z[0], z[1], z[2], z[3]});
  if (!(lo > 0) || hi > 1.05f * lo) return 0;
  const double inv =
      (1 - a) * (1 - b) / z[0] + a * (1 - b) / z[1] + (1 - a) * b / z[2] + a * b / z[3];
  return 1.0 / inv;
}

bool insideAnyBox(const std::vector<VisibilityRecord>& recs, int frame, int u, int v, int pad) {
  for (const auto& r : recs)
    if (r.frame == frame && r.visible_px > 0 && u >= r.u_min - pad && u <= r.u_max + pad &&
        v >= r.v_min - pad && v <= r.v_max + pad)
      return true;
  return false;
}

class SimRender : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!render::offscreenUnavailableReason().empty()) return;
    dir_ = new test::TempDir;
    SimulateOptions opt;
    opt.out_dir = dir_->path().string();
    opt.frames = 16;
    opt.progress = false;
    summary_ = simulate(roomScene({"noise=false"}), opt);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static test::TempDir* dir_;
  static SimulationSummary summary_;
};
test::TempDir* SimRender::dir_ = nullptr;
SimulationSummary SimRender::summary_;

TEST_F(SimRender, WritesTumFoldersTheGrabberReads) {
  MAPFUSE_REQUIRE_DISPLAY();
  EXPECT_EQ(summary_.frames_per_robot, 16);
  for (const char* f : {"scene.yaml", "scene_mesh.ply", "top_view.png"})
    EXPECT_TRUE(fs::exists(dir_->path() / f)) << f;
  for (const char* robot : {"robot1", "robot2"}) {
    io::TumParams p;
    p.path = (dir_->path() / robot).string();
    io::TumGrabber grabber(p);
    EXPECT_EQ(grabber.size().value_or(0), 16u);
    EXPECT_TRUE(grabber.hasGroundTruth());
    const GrabResult r = grabber.grab();
    ASSERT_EQ(r.status, GrabResult::Status::kOk);
    ASSERT_TRUE(r.frame.T_world_camera_gt.has_value());
    EXPECT_NEAR(r.frame.T_world_camera_gt->translation().z(), 0.45, 1e-6);
    EXPECT_EQ(r.frame.color.width(), 640);
    EXPECT_EQ(r.frame.depth.height(), 480);
    std::size_t valid = 0;
    for (std::size_t i = 0; i < r.frame.depth.pixelCount(); ++i)
      valid += r.frame.depth.data()[i] > 0;
    EXPECT_GT(valid, r.frame.depth.pixelCount() / 2);
    EXPECT_EQ(readVisibility((dir_->path() / robot / "visibility.txt").string()).size(), 16u);
  }
}

TEST_F(SimRender, DepthIsConsistentWithGroundTruthPoses) {
  MAPFUSE_REQUIRE_DISPLAY();
  for (const char* robot : {"robot1", "robot2"}) {
    SCOPED_TRACE(robot);
    io::TumParams p;
    p.path = (dir_->path() / robot).string();
    io::TumGrabber grabber(p);
    std::vector<Frame> frames;
    for (GrabResult r = grabber.grab(); r.status == GrabResult::Status::kOk; r = grabber.grab())
      frames.push_back(std::move(r.frame));
    ASSERT_EQ(frames.size(), 16u);
    const auto vis = readVisibility((dir_->path() / robot / "visibility.txt").string());
    const Intrinsics& K = frames[0].intrinsics;
    for (std::size_t t = 0; t + 5 < frames.size(); t += 5) {
      const Frame& a = frames[t];
      const Frame& b = frames[t + 5];
      const Eigen::Isometry3d T_b_a = b.T_world_camera_gt->inverse() * *a.T_world_camera_gt;
      std::size_t overlap = 0, agree = 0;
      for (int v = 0; v < K.height; ++v)
        for (int u = 0; u < K.width; ++u) {
          const float z = a.depth.at(u, v);
          if (!(z > 0) || insideAnyBox(vis, static_cast<int>(t), u, v, 2)) continue;
          const Eigen::Vector3d q = T_b_a * K.backProject(u, v, z);
          if (q.z() <= 0) continue;
          const Eigen::Vector2d uv = K.project(q);
          const double zb = sampleDepth(b.depth, uv.x(), uv.y());
          if (!(zb > 0)) continue;
          if (insideAnyBox(vis, static_cast<int>(t + 5), static_cast<int>(uv.x()),
                           static_cast<int>(uv.y()), 2))
            continue;
          ++overlap;
          agree += std::abs(zb - q.z()) < 0.01;
        }
      ASSERT_GT(overlap, 100000u) << "frame " << t;
      const double share = double(agree) / overlap;
      std::cout << robot << " frames " << t << " -> " << t + 5 << ": " << overlap
                << " overlapping pixels, " << 100.0 * share << " % within 1 cm\n";
      EXPECT_GE(share, 0.95) << "frame " << t;
    }
  }
}

/// One renderer of the room for the tests below (building one takes a second or two).
class SimRenderer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!render::offscreenUnavailableReason().empty()) return;
    scene_ = new Scene(resolveLayout(roomScene({"noise=false"})));
    renderer_ = new SceneRenderer(*scene_);
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete scene_;
    renderer_ = nullptr;
    scene_ = nullptr;
  }
  static Scene* scene_;
  static SceneRenderer* renderer_;
};
Scene* SimRenderer::scene_ = nullptr;
SceneRenderer* SimRenderer::renderer_ = nullptr;

TEST_F(SimRenderer, RobotsInViewCoverTheirBoxes) {
  MAPFUSE_REQUIRE_DISPLAY();
  const Scene& scene = *scene_;
  SceneRenderer& renderer = *renderer_;
  const SceneMotion motion(scene);
  int checked = 0;
  for (int f : {0, 30, 60}) {
    const double t = motion.frameTime(f);
    const auto bases = motion.basesAt(t);
    for (int cam = 0; cam < 1; ++cam) {  // robot1 follows robot2: robot1 sees robot2
      const RenderedView view = renderer.render(cam, motion.cameraAt(cam, t), bases);
      ASSERT_EQ(view.robots.size(), 1u);
      const RobotInView& r = view.robots[0];
      ASSERT_TRUE(r.in_view) << "frame " << f << " camera " << cam;
      ++checked;
      // Every robot pixel lies in the box, the box is tight, and the robot fills it well.
      int inside = 0, outside = 0;
      for (int v = 0; v < view.labels.height(); ++v)
        for (int u = 0; u < view.labels.width(); ++u) {
          if (view.labels.at(u, v) != r.robot_index + 1) continue;
          const bool in = u >= r.u_min && u <= r.u_max && v >= r.v_min && v <= r.v_max;
          (in ? inside : outside)++;
          // The robot's pixels are as far as the robot.
          EXPECT_NEAR(view.depth.at(u, v), r.T_camera_base.translation().z(), 0.35);
        }
      EXPECT_EQ(outside, 0);
      EXPECT_EQ(inside, r.visible_px);
      const int box = (r.u_max - r.u_min + 1) * (r.v_max - r.v_min + 1);
      EXPECT_GT(double(inside) / box, 0.35) << "frame " << f;
      // 1.4-1.6 m ahead, inside the field of view: nearly all of it is visible.
      const double dist = r.T_camera_base.translation().norm();
      EXPECT_GT(dist, 0.8);
      EXPECT_LT(dist, 4.2);
      EXPECT_GT(r.visible_fraction, 0.8) << "frame " << f << " camera " << cam;
      // The box contains the projection of the robot's base centre at mid height.
      const Eigen::Vector2d c =
          scene.camera.intrinsics().project(r.T_camera_base * Eigen::Vector3d(0, 0, 0.25));
      EXPECT_GE(c.x(), r.u_min);
      EXPECT_LE(c.x(), r.u_max);
      EXPECT_GE(c.y(), r.v_min);
      EXPECT_LE(c.y(), r.v_max);
    }
  }
  EXPECT_EQ(checked, 3);
}

TEST_F(SimRenderer, SecondMeetingIsVisible) {
  MAPFUSE_REQUIRE_DISPLAY();
  const Scene& scene = *scene_;
  SceneRenderer& renderer = *renderer_;
  const SceneMotion motion(scene);
  const int last = scene.frameCount() - 1;
  for (int f : {last - 90, last - 45}) {  // robot1 follows robot2 again along the aisle
    const double t = motion.frameTime(f);
    const auto bases = motion.basesAt(t);
    for (int cam = 0; cam < 1; ++cam) {
      const RenderedView view = renderer.render(cam, motion.cameraAt(cam, t), bases);
      EXPECT_TRUE(view.robots[0].in_view) << "frame " << f;
      EXPECT_GT(view.robots[0].visible_fraction, 0.7) << "frame " << f << " camera " << cam;
    }
  }
}

TEST(Simulate, DeterministicForASeed) {
  MAPFUSE_REQUIRE_DISPLAY();
  test::TempDir a, b;
  SimulateOptions opt;
  opt.frames = 2;
  opt.progress = false;
  opt.top_view = false;
  opt.out_dir = a.path().string();
  simulate(roomScene(), opt);
  opt.out_dir = b.path().string();
  simulate(roomScene(), opt);
  const std::string name = frameFileName(1.0 / 30);
  for (const char* sub : {"rgb/", "depth/"}) {
    const std::string pa = (a.path() / "robot1" / (sub + name)).string();
    EXPECT_EQ(readFile(pa), readFile((b.path() / "robot1" / (sub + name)).string())) << sub;
  }
  EXPECT_EQ(readFile((a.path() / "robot2/visibility.txt").string()),
            readFile((b.path() / "robot2/visibility.txt").string()));
}

}  // namespace
}  // namespace mapfuse::sim
