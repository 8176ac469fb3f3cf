// Scene files, paths, textures, the sensor model and visibility.txt: everything that does not
// need a display.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/motion.hpp"
#include "mapfuse/sim/path.hpp"
#include "mapfuse/sim/scene.hpp"
#include "mapfuse/sim/sensor_noise.hpp"
#include "mapfuse/sim/texture.hpp"
#include "mapfuse/sim/visibility.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::sim {
namespace {

std::string scenePath(const std::string& name) {
  return (test::sourceDir() / "resources" / "sim" / name).string();
}

const char* kMinimal = R"(
seed: 3
room: {size_m: [4, 3]}
robots:
  - name: a
    path: [[-1, 0], [1, 0]]
  - name: b
    path: [[1, 0.5], [-1, 0.5]]
)";

TEST(Scene, ReadyScenesParse) {
  for (const char* name :
       {"two_robots_room.yaml", "three_robots_office.yaml", "six_robots_hall.yaml"}) {
    SCOPED_TRACE(name);
    const Scene s = loadScene(scenePath(name));
    EXPECT_GE(s.robots.size(), 2u);
    EXPECT_GT(s.frameCount(), 300);
    EXPECT_FALSE(s.furniture.empty());
    EXPECT_TRUE(s.noise.enabled);
    EXPECT_DOUBLE_EQ(s.camera.fx, 525.0);
    EXPECT_DOUBLE_EQ(s.camera.mount_height_m, 0.45);
  }
}

TEST(Scene, DefaultsAreKinectV1) {
  const Scene s = parseScene(Config::fromString(kMinimal));
  EXPECT_EQ(s.camera.intrinsics().width, 640);
  EXPECT_DOUBLE_EQ(s.camera.cx, 319.5);
  EXPECT_DOUBLE_EQ(s.camera.cy, 239.5);
  EXPECT_DOUBLE_EQ(s.camera.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(s.camera.min_depth_m, 0.5);
  EXPECT_DOUBLE_EQ(s.camera.max_depth_m, 4.5);
  EXPECT_EQ(s.robots[0].params.id, 1);
  EXPECT_EQ(s.robots[1].params.id, 2);
}

TEST(Scene, OverridesAndNoiseShorthand) {
  const Scene s = parseScene(Config::fromString(kMinimal, "x.yaml", {"seed=42", "noise=false"}));
  EXPECT_EQ(s.seed, 42u);
  EXPECT_FALSE(s.noise.enabled);
  const Scene t = parseScene(Config::fromString(kMinimal, "x.yaml", {"noise.axial_coeff=0.002"}));
  EXPECT_TRUE(t.noise.enabled);
  EXPECT_DOUBLE_EQ(t.noise.axial_coeff, 0.002);
}

TEST(Scene, ErrorsNameTheFileAndLine) {
  auto message = [](const std::string& text) {
    try {
      parseScene(Config::fromString(text, "bad.yaml"));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string unknown = message(std::string(kMinimal) + "colour: red\n");
  EXPECT_NE(unknown.find("bad.yaml"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("colour"), std::string::npos) << unknown;
  const std::string bad_key =
      message("robots:\n  - name: a\n    speed: 1\n    path: [[0, 0], [1, 0]]\n");
  EXPECT_NE(bad_key.find("bad.yaml:3"), std::string::npos) << bad_key;
  EXPECT_NE(message("robots:\n  - name: a\n    path: [[0, 0]]\n").find("two waypoints"),
            std::string::npos);
  EXPECT_NE(message("robots:\n  - name: a\n    path: [[0, 0], [9, 0]]\n").find("wall"),
            std::string::npos);
  EXPECT_NE(message("camera: {fx: 500}\nrobots:\n  - {name: a, path: [[0, 0], [1, 0]]}\n")
                .find("fx must equal fy"),
            std::string::npos);
  EXPECT_NE(message(std::string(kMinimal) + "furniture:\n  - {type: sofa}\n").find("sofa"),
            std::string::npos);
}

TEST(Scene, ResolvedSceneRoundTrips) {
  Scene s = resolveLayout(loadScene(scenePath("two_robots_room.yaml")));
  YAML::Emitter a;
  a << sceneToYaml(s);
  const Scene again = parseScene(Config::fromString(a.c_str(), "resolved.yaml"));
  YAML::Emitter b;
  b << sceneToYaml(again);
  EXPECT_EQ(std::string(a.c_str()), std::string(b.c_str()));
  EXPECT_EQ(again.frameCount(), s.frameCount());
}

TEST(Scene, SeedMovesTheLayout) {
  const Scene s = loadScene(scenePath("two_robots_room.yaml"));
  const Scene a = resolveLayout(s);
  const Scene b = resolveLayout(loadScene(scenePath("two_robots_room.yaml"), {"seed=2"}));
  const Scene a2 = resolveLayout(s);
  EXPECT_EQ(a.furniture[0].center_m, a2.furniture[0].center_m);
  EXPECT_NE(a.furniture[0].center_m, b.furniture[0].center_m);
  EXPECT_LE(std::abs(a.furniture[0].center_m[0] - s.furniture[0].center_m[0]),
            s.layout_jitter_m + 1e-12);
}

TEST(Path, ConstantSpeedSmoothHeadingThroughWaypoints) {
  const std::vector<Eigen::Vector2d> w{{0, 0}, {2, 0}, {2, 2}, {0, 2}, {0, 0.5}};
  const Path path(w, 0.4, 0.3, 1.0);
  EXPECT_NEAR(path.at(0).xy.norm(), 0.0, 1e-12);
  EXPECT_NEAR(path.at(0.99).xy.norm(), 0.0, 1e-12);  // start delay
  EXPECT_NEAR((path.at(path.duration() + 5).xy - w.back()).norm(), 0.0, 1e-9);
  // Corners are rounded: the length is shorter than the polyline by 3 * (2 - pi/2) * r.
  EXPECT_NEAR(path.length(), 7.5 - 3 * (2 - M_PI / 2) * 0.3, 1e-9);
  const double dt = 1.0 / 30;
  for (double t = 1.0; t + dt <= path.duration(); t += dt) {
    const PlanarPose a = path.at(t), b = path.at(t + dt);
    EXPECT_NEAR((b.xy - a.xy).norm(), 0.4 * dt, 0.4 * dt * 0.02) << t;
    const double dyaw = std::remainder(b.yaw_rad - a.yaw_rad, 2 * M_PI);
    EXPECT_LE(std::abs(dyaw), 0.4 / 0.3 * dt + 1e-9) << t;
    // The heading is the direction of motion.
    const Eigen::Vector2d d = (b.xy - a.xy).normalized();
    EXPECT_NEAR(std::remainder(std::atan2(d.y(), d.x()) - a.yaw_rad, 2 * M_PI), 0.0, 0.03) << t;
  }
}

TEST(Path, UTurnSpinsOnTheSpot) {
  const Path path({{0, 0}, {1, 0}, {0, 0.01}}, 0.5, 0.25);
  // Half way through the spin the robot stands at (1, 0) facing +-y.
  const double t = (1.0 + 0.5 * M_PI * 0.25) / 0.5;
  EXPECT_NEAR((path.at(t).xy - Eigen::Vector2d(1, 0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(std::abs(path.at(t).yaw_rad), M_PI / 2, 0.05);
  EXPECT_THROW(Path({{0, 0}}, 0.5, 0.25), InputError);
  EXPECT_THROW(Path({{0, 0}, {0, 0}}, 0.5, 0.25), InputError);
}

TEST(Motion, CameraLooksAlongTheHeadingAtMountHeight) {
  CameraParams c;
  const Eigen::Isometry3d T = baseToWorld({{1, 2}, M_PI / 2}) * cameraToBase(c);
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(1, 2 + c.mount_forward_m, 0.45)).norm(), 0, 1e-12);
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d::UnitY()).norm(), 0, 1e-12);  // optical axis
  EXPECT_NEAR((T.linear().col(1) + Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12);  // image y down
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
}

/// Frames in which `seer` has `seen`'s base centre (at 0.25 m height) in its image at 0.8-4 m.
std::vector<int> framesSeeing(const Scene& s, std::size_t seer, std::size_t seen) {
  const SceneMotion motion(s);
  const Intrinsics K = s.camera.intrinsics();
  std::vector<int> out;
  for (int f = 0; f < s.frameCount(); ++f) {
    const double t = motion.frameTime(f);
    const Eigen::Vector3d p = motion.cameraAt(seer, t).inverse() *
                              (motion.basesAt(t)[seen] * Eigen::Vector3d(0, 0, 0.25));
    if (p.z() < 0.8 || p.norm() > 4.0) continue;
    const Eigen::Vector2d uv = K.project(p);
    // The whole base (radius 0.175 m) inside the image.
    const double margin = K.fx * 0.2 / p.z();
    if (uv.x() > margin && uv.x() < K.width - margin && uv.y() > 0 && uv.y() < K.height)
      out.push_back(f);
  }
  return out;
}

TEST(Scene, TwoRobotsMeetNearTheStartAndNearTheEnd) {
  // robot1 follows robot2 along the aisle at the start and at the end: it sees robot2 then.
  const Scene s = loadScene(scenePath("two_robots_room.yaml"));
  const int n = s.frameCount();
  const auto frames = framesSeeing(s, 0, 1);
  const auto early = std::count_if(frames.begin(), frames.end(), [&](int f) { return f < n / 4; });
  const auto late =
      std::count_if(frames.begin(), frames.end(), [&](int f) { return f > 3 * n / 4; });
  EXPECT_GE(early, 45);
  EXPECT_GE(late, 45);
}

TEST(Scene, EveryOfficeRobotMeetsAnother) {
  const Scene s = loadScene(scenePath("three_robots_office.yaml"));
  for (std::size_t a = 0; a < s.robots.size(); ++a) {
    std::size_t seen = 0;
    for (std::size_t b = 0; b < s.robots.size(); ++b)
      if (a != b) seen += framesSeeing(s, a, b).size();
    EXPECT_GE(seen, 45u) << "robot " << a;
  }
}

/// Frames in which any part of `seen`'s base (radius 0.175 m, at 0.25 m height) is in `seer`'s
/// image, in front of the camera, at any distance: what "never in view" is checked against.
int framesWithAnyOfIt(const Scene& s, std::size_t seer, std::size_t seen) {
  const SceneMotion motion(s);
  const Intrinsics K = s.camera.intrinsics();
  int n = 0;
  for (int f = 0; f < s.frameCount(); ++f) {
    const double t = motion.frameTime(f);
    const Eigen::Vector3d p = motion.cameraAt(seer, t).inverse() *
                              (motion.basesAt(t)[seen] * Eigen::Vector3d(0, 0, 0.25));
    if (p.z() < 0.1) continue;
    const Eigen::Vector2d uv = K.project(p);
    const double margin = K.fx * 0.175 / p.z();
    if (uv.x() > -margin && uv.x() < K.width + margin && uv.y() > -margin &&
        uv.y() < K.height + margin)
      ++n;
  }
  return n;
}

TEST(Scene, SixRobotsAreJoinedOnlyThroughOthers) {
  // The hall's convoy: robots k and k+1 meet (0.8-4 m, whole base in view) for a good part of
  // the run; robots three or more apart never have any part of each other in view, so only a
  // chain of meetings joins them; the meetings join all six.
  const Scene s = loadScene(scenePath("six_robots_hall.yaml"));
  ASSERT_EQ(s.robots.size(), 6u);
  const int n = s.frameCount();
  std::vector<int> group(6);
  for (int i = 0; i < 6; ++i) group[static_cast<std::size_t>(i)] = i;
  const auto root = [&](int i) {
    while (group[static_cast<std::size_t>(i)] != i) i = group[static_cast<std::size_t>(i)];
    return i;
  };
  for (std::size_t a = 0; a < 6; ++a)
    for (std::size_t b = a + 1; b < 6; ++b) {
      const std::size_t met = framesSeeing(s, a, b).size() + framesSeeing(s, b, a).size();
      if (b - a == 1) {
        EXPECT_GE(met, static_cast<std::size_t>(n / 2)) << a << "-" << b;
      }
      if (b - a >= 3) {
        EXPECT_EQ(framesWithAnyOfIt(s, a, b), 0) << "robot" << a + 1 << " sees robot" << b + 1;
        EXPECT_EQ(framesWithAnyOfIt(s, b, a), 0) << "robot" << b + 1 << " sees robot" << a + 1;
      }
      if (met > 0)
        group[static_cast<std::size_t>(root(static_cast<int>(b)))] = root(static_cast<int>(a));
    }
  for (int i = 1; i < 6; ++i) EXPECT_EQ(root(i), root(0)) << "robot" << i + 1;
}

/// Mean absolute horizontal + vertical gradient, 8-bit levels.
double meanGradient(const ColorImage& img) {
  double sum = 0;
  for (int v = 0; v + 1 < img.height(); ++v)
    for (int u = 0; u + 1 < img.width(); ++u)
      sum += std::abs(img.at(u + 1, v, 1) - img.at(u, v, 1)) +
             std::abs(img.at(u, v + 1, 1) - img.at(u, v, 1));
  return sum / (img.width() * img.height());
}

TEST(Texture, DeterministicSeededAndStructured) {
  for (const auto& [name, kind] : textureKinds()) {
    SCOPED_TRACE(name);
    const ColorImage a = generateTexture(kind, 7, {0.7, 0.6, 0.5}, 128);
    const ColorImage b = generateTexture(kind, 7, {0.7, 0.6, 0.5}, 128);
    const ColorImage c = generateTexture(kind, 8, {0.7, 0.6, 0.5}, 128);
    ASSERT_EQ(a.width(), 128);
    EXPECT_TRUE(std::equal(a.data(), a.data() + a.pixelCount() * 3, b.data()));
    EXPECT_FALSE(std::equal(a.data(), a.data() + a.pixelCount() * 3, c.data()));
    EXPECT_GT(meanGradient(a), kind == TextureKind::kPlain ? 1.0 : 3.0);
  }
}

TEST(SensorNoise, AxialSigmaQuantisationRangeAndDropouts) {
  NoiseParams p;
  p.random_dropout = 0;
  const Intrinsics K;
  DepthImage depth(K.width, K.height, 2.0f);  // a fronto-parallel wall at 2 m
  NoiseRng rng(5);
  DepthImage noisy = depth;
  applyDepthNoise(noisy, K, p, rng);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int v = 10; v < K.height - 10; ++v)
    for (int u = 10; u < K.width - 10; ++u) {
      const double z = noisy.at(u, v);
      ASSERT_GT(z, 0);
      // On the disparity grid: bf / z is a multiple of the step.
      const double k = p.baseline_focal_px_m / z / p.disparity_step_px;
      ASSERT_NEAR(k, std::round(k), 1e-3);
      sum += z, sum2 += z * z, ++n;
    }
  const double mean = sum / n, sigma = std::sqrt(sum2 / n - mean * mean);
  const double axial = p.axial_coeff * 4.0;
  const double step = 4.0 / p.baseline_focal_px_m * p.disparity_step_px;  // depth step at 2 m
  EXPECT_NEAR(mean, 2.0, 0.003);
  EXPECT_NEAR(sigma, std::sqrt(axial * axial + step * step / 12), 0.0015);

  // Range limits hold with noise off too.
  DepthImage range(4, 1);
  range.at(0, 0) = 0.3f, range.at(1, 0) = 0.7f, range.at(2, 0) = 4.4f, range.at(3, 0) = 5.0f;
  applyDepthRange(range, 0.5, 4.5);
  EXPECT_EQ(range.at(0, 0), 0.0f);
  EXPECT_EQ(range.at(1, 0), 0.7f);
  EXPECT_EQ(range.at(2, 0), 4.4f);
  EXPECT_EQ(range.at(3, 0), 0.0f);

  // A floor seen at grazing angles loses depth far away; a depth edge loses pixels.
  DepthImage floor(K.width, K.height, 0.0f);
  for (int v = 241; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) floor.at(u, v) = static_cast<float>(0.45 * K.fy / (v - K.cy));
  NoiseRng rng2(9);
  applyDepthNoise(floor, K, p, rng2);
  auto valid_share = [&](int v0, int v1) {
    int valid = 0;
    for (int v = v0; v < v1; ++v)
      for (int u = 0; u < K.width; ++u) valid += floor.at(u, v) > 0;
    return double(valid) / ((v1 - v0) * K.width);
  };
  EXPECT_LT(valid_share(245, 260), 0.5);   // z > 6 m, incidence > 85 deg
  EXPECT_GT(valid_share(420, 470), 0.95);  // z < 1.3 m
}

TEST(SensorNoise, OffMeansExactAndSeedsRepeat) {
  NoiseParams off;
  off.enabled = false;
  const Intrinsics K;
  DepthImage d(K.width, K.height, 1.5f);
  ColorImage c(K.width, K.height, 100);
  NoiseRng rng(1);
  applyDepthNoise(d, K, off, rng);
  applyColorNoise(c, off, rng);
  EXPECT_EQ(d.at(10, 10), 1.5f);
  EXPECT_EQ(c.at(10, 10, 2), 100);

  NoiseParams on;
  ColorImage a(64, 48, 120), b(64, 48, 120);
  NoiseRng r1(3), r2(3);
  applyColorNoise(a, on, r1);
  applyColorNoise(b, on, r2);
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.pixelCount() * 3, b.data()));
  EXPECT_FALSE(
      std::all_of(a.data(), a.data() + a.pixelCount() * 3, [](auto x) { return x == 120; }));
}

TEST(Visibility, LinesRoundTrip) {
  test::TempDir dir;
  VisibilityRecord r;
  r.timestamp_s = 1.5;
  r.frame = 45;
  r.robot_id = 2;
  r.in_view = true;
  r.visible_fraction = 0.8125;
  r.visible_px = 1234;
  r.u_min = 10, r.v_min = 20, r.u_max = 110, r.v_max = 220;
  r.T_camera_base.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  r.T_camera_base.translation() = Eigen::Vector3d(0.1, 0.2, 2.5);
  const std::string path = (dir / "visibility.txt").string();
  writeFileAtomically(path, formatVisibility({r, r}));
  const auto back = readVisibility(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].frame, 45);
  EXPECT_EQ(back[1].robot_id, 2);
  EXPECT_TRUE(back[1].in_view);
  EXPECT_EQ(back[1].v_max, 220);
  EXPECT_NEAR(back[1].visible_fraction, 0.8125, 1e-9);
  EXPECT_TRUE(back[1].T_camera_base.isApprox(r.T_camera_base, 1e-6));
  writeFileAtomically(path, "1.0 3 2 1\n");
  EXPECT_THROW(readVisibility(path), IoError);
}

TEST(Geometry, SceneMeshIsAReadablePly) {
  const Scene s = resolveLayout(loadScene(scenePath("two_robots_room.yaml")));
  const auto surfaces = buildStaticScene(s);
  std::size_t vertices = 0;
  for (const auto& surf : surfaces) {
    vertices += surf.mesh.points.size();
    for (const auto& p : surf.mesh.points) {
      EXPECT_LE(std::abs(p.x()), 0.5 * s.room.size_m[0] + 1e-4);
      EXPECT_LE(std::abs(p.y()), 0.5 * s.room.size_m[1] + 1e-4);
    }
  }
  test::TempDir dir;
  const std::string path = (dir / "scene_mesh.ply").string();
  writeMeshPly(surfaces, path);
  EXPECT_EQ(io::readPly(path).size(), vertices);
  EXPECT_GE(std::count_if(surfaces.begin(), surfaces.end(),
                          [](const Surface& x) { return x.name.rfind("poster", 0) == 0; }),
            s.posters.count);
}

}  // namespace
}  // namespace mapfuse::sim
