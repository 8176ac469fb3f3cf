// `tag: true`: the robot model gains one tag36h11 panel (id = robot id) on its back, nothing else
// changes, and without the option the model and the written scene are as before. The rendered
// tag is found by libapriltag with the right id where the model puts it (needs a display).
#include <cmath>

#include <gtest/gtest.h>

#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/renderer.hpp"
#include "mapfuse/sim/scene.hpp"
#include "mapfuse/sim/texture.hpp"
#include "mapfuse/test/support.hpp"

#ifdef MAPFUSE_SIM_HAVE_APRILTAG
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#endif

namespace mapfuse::sim {
namespace {

Scene roomScene(std::vector<std::string> sets = {}) {
  return loadScene((test::sourceDir() / "resources/sim/two_robots_room.yaml").string(), sets);
}

TEST(SimTag, OffByDefaultAndTheModelIsUnchanged) {
  const Scene scene = roomScene();
  for (const auto& r : scene.robots) EXPECT_FALSE(r.params.tag);
  RobotParams plain = scene.robots[0].params, tagged = plain;
  tagged.tag = true;
  const auto a = buildRobotModel(plain, 7), b = buildRobotModel(tagged, 7);
  ASSERT_EQ(b.size(), a.size() + 1);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].mesh.points, b[i].mesh.points);
    EXPECT_EQ(a[i].material.tag36h11_id, -1);
  }
  const Surface& tag = b.back();
  EXPECT_EQ(tag.name, "robot tag");
  EXPECT_EQ(tag.material.tag36h11_id, plain.id);
  ASSERT_EQ(tag.mesh.points.size(), 4u);
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  for (const auto& p : tag.mesh.points) centre += p / 4;
  EXPECT_NEAR(centre.x(), kTagCentreXM, 1e-6);
  EXPECT_NEAR(centre.y(), 0.0, 1e-6);
  EXPECT_NEAR(centre.z(), kTagCentreZM, 1e-6);
  EXPECT_NEAR(tag.mesh.normals[0].x(), -1.0, 1e-6);  // faces backwards
  EXPECT_GT(-kTagCentreXM, kRobotRadiusM);           // outside the plates and the base
}

TEST(SimTag, SceneFileMentionsTheTagOnlyWhenOn) {
  const Scene off = roomScene(), on = roomScene({"robots.1.tag=true"});
  EXPECT_FALSE(sceneToYaml(off)["robots"][0]["tag"]);
  EXPECT_FALSE(on.robots[0].params.tag);
  EXPECT_TRUE(on.robots[1].params.tag);
  EXPECT_TRUE(sceneToYaml(on)["robots"][1]["tag"].as<bool>());
}

#ifdef MAPFUSE_SIM_HAVE_APRILTAG
TEST(SimTag, TextureIsTheFamilyBitmap) {
  const ColorImage img = generateTagTexture(3, 100);
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* tag = apriltag_to_image(family, 3);
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 10; ++u)
      EXPECT_EQ(img.row(10 * v + 5)[3 * (10 * u + 5)], tag->buf[v * tag->stride + u]);
  image_u8_destroy(tag);
  tag36h11_destroy(family);
}

TEST(SimTag, RenderedTagIsDetectedWithTheRobotId) {
  if (const std::string why = render::offscreenUnavailableReason(); !why.empty())
    GTEST_SKIP() << "rendering needs a display (" << why << ")";
  const Scene scene = resolveLayout(roomScene({"noise=false", "robots.1.tag=true"}));
  SceneRenderer renderer(scene);
  // Robot 2 (index 1) at the origin facing +x; robot 1's camera 1.5 m behind it, level.
  const Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();  // camera x: right
  R.col(1) = -Eigen::Vector3d::UnitZ();  // camera y: down
  R.col(2) = Eigen::Vector3d::UnitX();   // camera z: forward
  T_world_camera.linear() = R;
  T_world_camera.translation() = Eigen::Vector3d(-1.5, 0.0, scene.camera.mount_height_m);
  const Eigen::Isometry3d far = Eigen::Translation3d(3.0, 2.5, 0) * Eigen::Isometry3d::Identity();
  const RenderedView view = renderer.render(0, T_world_camera, {far, T_world_base});

  image_u8_t* grey = image_u8_create(view.color.width(), view.color.height());
  for (int v = 0; v < view.color.height(); ++v)
    for (int u = 0; u < view.color.width(); ++u) {
      const std::uint8_t* p = view.color.row(v) + 3 * u;
      grey->buf[v * grey->stride + u] = static_cast<std::uint8_t>((p[0] + 2 * p[1] + p[2]) / 4);
    }
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* det = apriltag_detector_create();
  apriltag_detector_add_family(det, family);
  det->nthreads = 1;
  zarray_t* found = apriltag_detector_detect(det, grey);
  ASSERT_EQ(zarray_size(found), 1);
  apriltag_detection_t* d = nullptr;
  zarray_get(found, 0, &d);
  EXPECT_EQ(d->id, scene.robots[1].params.id);
  // Its centre is where the model's tag centre projects.
  const Eigen::Vector3d centre_world(kTagCentreXM, 0, kTagCentreZM);
  const Eigen::Vector2d expected =
      scene.camera.intrinsics().project(T_world_camera.inverse() * centre_world);
  EXPECT_NEAR(d->c[0], expected.x(), 2.0);
  EXPECT_NEAR(d->c[1], expected.y(), 2.0);
  // Its side is kTagSizeM at that distance (pinhole).
  const double side_px = std::hypot(d->p[1][0] - d->p[0][0], d->p[1][1] - d->p[0][1]);
  const double z = (T_world_camera.inverse() * centre_world).z();
  EXPECT_NEAR(side_px, scene.camera.fx * kTagSizeM / z, 3.0);
  apriltag_detections_destroy(found);
  apriltag_detector_destroy(det);
  tag36h11_destroy(family);
  image_u8_destroy(grey);
}
#endif

}  // namespace
}  // namespace mapfuse::sim
