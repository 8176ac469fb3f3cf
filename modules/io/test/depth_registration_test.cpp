// Depth-to-colour registration against ray casting: a scene of known geometry (a wall and a box
// in front of it) is seen by a depth camera with its own K and pose; the registered image must be
// the depth the colour camera sees, with the box in front of the wall where the two views
// disagree (z-buffer), holes only where the depth camera could not see, and an identity
// registration must reproduce a real depth frame bit for bit.
#include "mapfuse/io/depth_registration.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <gtest/gtest.h>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/params.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::io {
namespace {

/// A wall at z = 2.5 m and a square box face at z = 1.2 m, in the colour camera's frame.
struct Scene {
  /// Camera-frame z of the nearest surface along the ray of pixel (u, v) of a camera with
  /// intrinsics k at pose T_world_camera; nullopt when the ray hits nothing.
  std::optional<double> cast(const Intrinsics& k, const Eigen::Isometry3d& T_world_camera, double u,
                             double v, bool* on_box = nullptr) const {
    const Eigen::Vector3d o = T_world_camera.translation();
    const Eigen::Vector3d d =
        T_world_camera.linear() * Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
    std::optional<double> best;
    bool box = false;
    const auto hit = [&](double z_plane, bool is_box) {
      if (std::abs(d.z()) < 1e-12) return;
      const double s = (z_plane - o.z()) / d.z();  // d has camera z = 1: s is the camera depth
      if (s <= 0) return;
      const Eigen::Vector3d p = o + s * d;
      if (is_box && !(p.x() >= -0.3 && p.x() <= 0.1 && p.y() >= -0.2 && p.y() <= 0.2)) return;
      if (!best || s < *best) best = s, box = is_box;
    };
    hit(2.5, false);
    hit(1.2, true);
    if (on_box) *on_box = box;
    return best;
  }
};

Eigen::Isometry3d depthPose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // T_color_depth
  T.linear() = (Eigen::AngleAxisd(0.035, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(-0.015, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.052, 0.004, 0.01);
  return T;
}

TEST(DepthRegistration, GivesTheDepthTheColourCameraSeesWithTheNearSurfaceInFront) {
  const Scene scene;
  const Intrinsics kd{570.0, 568.0, 315.0, 245.0, 640, 480};
  const Intrinsics kc{525.0, 525.0, 319.5, 239.5, 640, 480};
  const Eigen::Isometry3d T_color_depth = depthPose();
  DepthImage depth(kd.width, kd.height);
  for (int v = 0; v < kd.height; ++v)
    for (int u = 0; u < kd.width; ++u)
      depth.at(u, v) = static_cast<float>(scene.cast(kd, T_color_depth, u, v).value_or(0.0));

  DepthRegistrationStats stats;
  const DepthImage out = DepthRegistration(kd, kc, T_color_depth).apply(depth, "test", &stats);
  ASSERT_EQ(out.width(), kc.width);
  ASSERT_EQ(out.height(), kc.height);

  std::size_t visible = 0, covered = 0, box = 0, box_right = 0, hidden = 0, hidden_filled = 0;
  std::vector<double> errors;
  for (int v = 0; v < kc.height; ++v)
    for (int u = 0; u < kc.width; ++u) {
      bool on_box = false;
      const auto z = scene.cast(kc, Eigen::Isometry3d::Identity(), u, v, &on_box);
      ASSERT_TRUE(z.has_value());
      // Does the depth camera see this surface point? Project it and cast back.
      const Eigen::Vector3d p = kc.backProject(u, v, *z);
      const Eigen::Vector3d q = T_color_depth.inverse() * p;
      const Eigen::Vector2d px = kd.project(q);
      const bool inside =
          px.x() >= 0.5 && px.y() >= 0.5 && px.x() < kd.width - 1.5 && px.y() < kd.height - 1.5;
      const auto zd = inside ? scene.cast(kd, T_color_depth, px.x(), px.y()) : std::nullopt;
      const bool seen = zd && std::abs(*zd - q.z()) < 0.01;
      const float r = out.at(u, v);
      if (seen) {
        ++visible;
        if (r > 0) {
          ++covered;
          errors.push_back(std::abs(r - *z));
        }
        // The box face 2 px or more inside its edges (the edge pixels are either surface's,
        // depending on where the depth camera's pixel centres fall).
        bool interior = on_box;
        for (const int d : {-2, 2}) {
          bool b = false;
          scene.cast(kc, Eigen::Isometry3d::Identity(), u + d, v, &b);
          interior = interior && b;
          scene.cast(kc, Eigen::Isometry3d::Identity(), u, v + d, &b);
          interior = interior && b;
        }
        if (interior) {
          ++box;
          if (r > 0 && std::abs(r - *z) < 0.005) ++box_right;
        }
      } else if (inside) {
        ++hidden;  // disoccluded: behind the box as the depth camera sees it
        if (r > 0) ++hidden_filled;
      }
    }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2], p99 = errors[errors.size() * 99 / 100];
  std::printf(
      "visible %zu, covered %zu, box %zu (right %zu), hidden %zu (filled %zu), median "
      "%.2g m, p99 %.2g m, occluded splats %zu\n",
      visible, covered, box, box_right, hidden, hidden_filled, median, p99, stats.occluded);
  EXPECT_GE(static_cast<double>(covered) / visible, 0.995);
  EXPECT_LT(median, 5e-4);
  EXPECT_LT(p99, 2e-3);
  // The box face where both cameras see it: its own depth, never the wall's behind it (the wall
  // strip the colour camera cannot see lands on the box's side: only the z-buffer keeps it off).
  ASSERT_GT(box, 10000u);
  EXPECT_GE(static_cast<double>(box_right) / box, 0.999);
  // The wall strip the box hides from the depth camera stays a hole (up to the edge pixel).
  ASSERT_GT(hidden, 500u);
  EXPECT_LE(static_cast<double>(hidden_filled) / hidden, 0.1);
  EXPECT_GT(stats.occluded, 0u);  // the views disagree: the z-buffer had to decide
}

TEST(DepthRegistration, IdentityReproducesARealFrameBitForBit) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  const DepthImage d =
      readDepthImage((kitchen / "frame-000000.depth.png").string(), kMillimetreDepthUnitsPerMetre);
  const Intrinsics k{585.0, 585.0, 320.0, 240.0, d.width(), d.height()};
  const DepthImage out = DepthRegistration(k, k, Eigen::Isometry3d::Identity()).apply(d, "test");
  ASSERT_EQ(out.pixelCount(), d.pixelCount());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < d.pixelCount(); ++i) differ += out.data()[i] != d.data()[i];
  EXPECT_EQ(differ, 0u);
}

TEST(DepthRegistration, ParamsNameWhatIsWrong) {
  DepthRegistrationParams p;
  p.T_color_depth = {0, 0, 0, 0, 0, 0};
  EXPECT_NE(p.validate().find("needs 7 numbers"), std::string::npos);
  p.T_color_depth = {0.05, 0, 0, 0, 0, 0, 2};
  EXPECT_NE(p.validate().find("norm 2"), std::string::npos) << p.validate();
  p.T_color_depth = {0.05, 0, 0, 0, 0, 0, 1};
  EXPECT_EQ(p.validate(), "");
  EXPECT_DOUBLE_EQ(p.transform().translation().x(), 0.05);
  const Intrinsics k;
  DepthImage wrong(320, 240);
  try {
    DepthRegistration(k, k, p.transform()).apply(wrong, "robot.bag: message 3");
    ADD_FAILURE() << "accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("robot.bag: message 3: depth image is 320x240"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace mapfuse::io
