// Robots out of each other's keyframes: an analytic scene (a robot's body box 1.5 m in front of
// a camera, a wall at 3 m, the floor) rendered by ray casting; the carve must clear exactly the
// box's pixels and keep the wall and the floor. Then the server-side loop: a robot's fused
// trajectory places its body in another robot's keyframe at the keyframe's time.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/camera_mount.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/fusion/body_carve.hpp"

namespace mapfuse::fusion {
namespace {

constexpr float kWallZ = 3.0f;  // the wall: the plane z = 3 m of the observing camera

/// Ray parameter where the ray o + t d enters the box [lo, hi] (slab method), +inf if it misses.
double enterBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
                const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < lo[a] || o[a] > hi[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1 ? t0 : std::numeric_limits<double>::infinity();
}

enum class Hit { kNone, kWall, kFloor, kBody };

/// A camera looking level (the observer's optical frame: x right, y down, z forward) 0.45 m
/// above the floor, at a wall at z = 3 m; another robot's body (base frame of body_carve.hpp)
/// placed at T_camera_base. The depth is the ray parameter along z (the ray's z is 1).
struct BoxScene {
  Intrinsics K{105.0, 105.0, 63.5, 47.5, 128, 96};
  RobotBody body;
  Eigen::Isometry3d T_camera_base;
  DepthImage depth{128, 96, 0.0f};
  std::vector<Hit> hit = std::vector<Hit>(128 * 96, Hit::kNone);

  /// The other robot stands `ahead_m` in front, `left_m` to the left, looking the same way.
  explicit BoxScene(double ahead_m, double left_m = 0.0, double grow_m = 0.0) {
    body.T_base_camera = forwardCameraOnBase({0.05, 0.0, 0.45}, 0.0);
    const Eigen::Isometry3d T_obsbase_camera = body.T_base_camera;
    Eigen::Isometry3d T_obsbase_base = Eigen::Isometry3d::Identity();
    T_obsbase_base.translation() = Eigen::Vector3d(ahead_m, left_m, 0.0);
    T_camera_base = T_obsbase_camera.inverse() * T_obsbase_base;
    const Eigen::Vector3d lo = body.min_m - Eigen::Vector3d(grow_m, grow_m, 0);
    const Eigen::Vector3d hi = body.max_m + Eigen::Vector3d(grow_m, grow_m, grow_m);
    const Eigen::Isometry3d T_base_camera = T_camera_base.inverse();
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const Eigen::Vector3d d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
        double t = kWallZ;
        Hit h = Hit::kWall;
        if (d.y() > 0 && 0.45 / d.y() < t) {  // the floor, 0.45 m below the camera
          t = 0.45 / d.y();
          h = Hit::kFloor;
        }
        const double tb = enterBox(T_base_camera.translation(), T_base_camera.linear() * d, lo, hi);
        if (tb < t) {
          t = tb;
          h = Hit::kBody;
        }
        depth.at(u, v) = static_cast<float>(t);
        hit[v * K.width + u] = h;
      }
  }
  std::size_t count(Hit h) const {
    return static_cast<std::size_t>(std::count(hit.begin(), hit.end(), h));
  }
  /// Pixels of kind h whose depth is still there.
  std::size_t kept(Hit h) const {
    std::size_t n = 0;
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) n += hit[v * K.width + u] == h && depth.at(u, v) > 0;
    return n;
  }
  std::vector<PlacedBody> placed() const { return {{T_camera_base, body.min_m, body.max_m}}; }
};

TEST(BodyCarve, ClearsTheBodyAndKeepsTheWallAndTheFloor) {
  BoxScene s(1.5);
  const std::size_t body = s.count(Hit::kBody), wall = s.count(Hit::kWall);
  const std::size_t floor = s.count(Hit::kFloor);
  ASSERT_GT(body, 500u);  // the body fills a good part of the view
  ASSERT_GT(wall, 1000u);
  ASSERT_GT(floor, 1000u);
  const std::size_t cleared = carveBoxes(s.depth, s.K, s.placed(), 0.06);
  EXPECT_EQ(cleared, body);
  EXPECT_EQ(s.kept(Hit::kBody), 0u);
  EXPECT_EQ(s.kept(Hit::kWall), wall);
  EXPECT_EQ(s.kept(Hit::kFloor), floor);  // the margin does not reach below the body
}

TEST(BodyCarve, TheMarginTakesABodySlightlyLargerThanDescribed) {
  // The rendered body is 4 cm larger on every side than the described one (pose error, a bumper):
  // with no margin its outer shell stays, with a 6 cm margin none of it does.
  BoxScene tight(1.5, 0.1, 0.04), loose(1.5, 0.1, 0.04);
  const std::size_t body = tight.count(Hit::kBody);
  carveBoxes(tight.depth, tight.K, tight.placed(), 0.0);
  EXPECT_GT(tight.kept(Hit::kBody), body / 20);
  carveBoxes(loose.depth, loose.K, loose.placed(), 0.06);
  EXPECT_EQ(loose.kept(Hit::kBody), 0u);
  EXPECT_EQ(loose.kept(Hit::kWall), loose.count(Hit::kWall));
}

TEST(BodyCarve, ABodyReachingBehindTheCameraIsStillCarved) {
  // The other robot right beside the camera: part of its box is behind the image plane, so its
  // projection is unbounded and the whole image is tested.
  BoxScene s(0.15, 0.3);
  const std::size_t body = s.count(Hit::kBody);
  ASSERT_GT(body, 100u);
  EXPECT_EQ(carveBoxes(s.depth, s.K, s.placed(), 0.02), body);
  EXPECT_EQ(s.kept(Hit::kWall), s.count(Hit::kWall));
}

TEST(BodyCarve, NothingOutsideTheBoxAndWrongSizesAreRefused) {
  BoxScene s(1.5, 4.0);  // the other robot 4 m to the left: out of view
  ASSERT_EQ(s.count(Hit::kBody), 0u);
  EXPECT_EQ(carveBoxes(s.depth, s.K, s.placed(), 0.06), 0u);
  DepthImage wrong(64, 48, 1.0f);
  EXPECT_THROW(carveBoxes(wrong, s.K, s.placed(), 0.06), InputError);
}

/// Two robots of one group: robot 1's keyframe 0 at t = 5 s looks at where robot 2 is then.
struct TwoRobots {
  BoxScene scene{1.5};
  std::vector<RobotMap> maps{RobotMap{}, RobotMap{}};
  FusionResult fusion;
  std::map<int, Trajectory> trajectories;
  std::map<int, RobotBody> bodies;

  TwoRobots() {
    // World = robot 1's camera frame at its keyframe; robot 2's camera from its base.
    const Eigen::Isometry3d T_world_cam2 = scene.T_camera_base * scene.body.T_base_camera;
    for (int r = 1; r <= 2; ++r) {
      maps[r - 1].robot_id = r;
      Keyframe kf;
      kf.robot_id = r;
      kf.index = 0;
      kf.frame.timestamp_s = 5.0;
      kf.frame.depth = scene.depth;
      kf.frame.intrinsics = scene.K;
      maps[r - 1].keyframes.push_back(kf);
      fusion.graph.addNode(
          {{r, 0}, r == 1 ? Eigen::Isometry3d::Identity() : T_world_cam2, 5.0, r == 1});
      bodies[r] = scene.body;
    }
    RobotGroup g;
    g.robots = {1, 2};
    fusion.groups.push_back(g);
    // Robot 2 drives along its x (camera z) at 0.5 m/s and is at the scene's place at t = 5 s.
    for (int i = 0; i <= 10; ++i) {
      Eigen::Isometry3d T = T_world_cam2;
      T.translation() += T_world_cam2.linear() * Eigen::Vector3d(0, 0, 0.5 * (i - 5));
      trajectories[2].push_back({static_cast<double>(i), T});
    }
  }
};

TEST(BodyCarve, AFusedTrajectoryPlacesTheOtherRobotInAKeyframe) {
  TwoRobots t;
  const std::size_t body = t.scene.count(Hit::kBody);
  BodyCarveParams p;
  const BodyCarveStats st = carveRobotBodies(t.maps, t.fusion, t.trajectories, t.bodies, p);
  EXPECT_EQ(st.keyframes, 2u);
  EXPECT_EQ(st.placements, 1u);  // robot 2 has no trajectory of robot 1 to place
  EXPECT_EQ(st.keyframes_carved, 1u);
  EXPECT_EQ(st.pixels, body);
  t.scene.depth = t.maps[0].keyframes[0].frame.depth;
  EXPECT_EQ(t.scene.kept(Hit::kBody), 0u);
  EXPECT_EQ(t.scene.kept(Hit::kWall), t.scene.count(Hit::kWall));
}

TEST(BodyCarve, AsMasksOverEncodedKeyframesTheSamePixelsAsInPlace) {
  // The server carves keyframes it keeps encoded: the carve reads each one's depth and keeps
  // what it clears as a mask, which the store applies to every later decode.
  TwoRobots t;
  KeyframeStore store(0);
  for (RobotMap& m : t.maps)
    for (Keyframe& kf : m.keyframes) {
      codec::EncodedKeyframe e = codec::encodeKeyframe(kf);
      kf = codec::decodeKeyframe(e);  // in place on the images the server sees
      store.add(std::move(e));
      store.check({kf.robot_id, kf.index});
    }
  BodyCarveParams p;
  CarveMasks masks;
  const BodyCarveStats a =
      carveRobotBodies(store, {1, 2}, t.fusion, t.trajectories, t.bodies, p, masks);
  const BodyCarveStats b = carveRobotBodies(t.maps, t.fusion, t.trajectories, t.bodies, p);
  EXPECT_EQ(a.keyframes, b.keyframes);
  EXPECT_EQ(a.placements, b.placements);
  EXPECT_EQ(a.keyframes_carved, 1u);
  EXPECT_EQ(a.pixels, b.pixels);
  ASSERT_EQ(masks.size(), 1u);
  EXPECT_EQ(masks.begin()->first, (NodeId{1, 0}));
  EXPECT_EQ(masks.begin()->second.size(), a.pixels);
  // Not changed until the mask is given to the store; then every decode is the carved depth.
  const DepthImage& carved = t.maps[0].keyframes[0].frame.depth;
  const auto same = [&](const DepthImage& d) {
    return std::equal(d.data(), d.data() + d.pixelCount(), carved.data());
  };
  EXPECT_FALSE(same(store.frame({1, 0})->depth));
  for (const auto& [id, pixels] : masks) store.addMask(id, pixels);
  EXPECT_TRUE(same(store.frame({1, 0})->depth));
  EXPECT_TRUE(same(store.frame({1, 0}, ImageNeed::kDepth)->depth));
  EXPECT_LE(store.stats().decoded_peak, 1u);
}

TEST(BodyCarve, InterpolatedBetweenFusedPoses) {
  // Robot 2's fused poses only at t = 4 and 6 s: halfway is where the body is at 5 s.
  TwoRobots t;
  Trajectory& tr = t.trajectories[2];
  tr = {tr[4], tr[6]};
  BodyCarveParams p;
  p.max_gap_s = 2.5;
  EXPECT_EQ(carveRobotBodies(t.maps, t.fusion, t.trajectories, t.bodies, p).pixels,
            t.scene.count(Hit::kBody));
  // Poses more than max_gap_s apart are not interpolated, nor held.
  TwoRobots u;
  u.trajectories[2] = {u.trajectories[2][2], u.trajectories[2][8]};
  EXPECT_EQ(carveRobotBodies(u.maps, u.fusion, u.trajectories, u.bodies, p).placements, 0u);
}

TEST(BodyCarve, OnlyRobotsOfTheSameGroupAndOnlyWhenEnabled) {
  TwoRobots apart;
  RobotGroup second;
  second.robots = {2};
  apart.fusion.groups = {RobotGroup{{1}, {}}, second};
  EXPECT_EQ(carveRobotBodies(apart.maps, apart.fusion, apart.trajectories, apart.bodies, {}).pixels,
            0u);
  TwoRobots off;
  BodyCarveParams p;
  p.enabled = false;
  EXPECT_EQ(carveRobotBodies(off.maps, off.fusion, off.trajectories, off.bodies, p).pixels, 0u);
  p.enabled = true;
  p.margin_m = -1;
  EXPECT_THROW(carveRobotBodies(off.maps, off.fusion, off.trajectories, off.bodies, p),
               ConfigError);
}

TEST(BodyCarve, ABodyFromParameters) {
  BodyCarveParams p;
  EXPECT_EQ(p.validate(), "");
  EXPECT_FALSE(p.hasBody());
  p.body_min_m = {-0.2, -0.2, 0.02};
  EXPECT_NE(p.validate(), "");  // the three go together
  p.body_max_m = {0.2, 0.2, 0.5};
  p.camera_m = {0.05, 0.0, 0.45};
  EXPECT_EQ(p.validate(), "");
  const RobotBody b = p.body();
  EXPECT_NEAR(b.max_m.z(), 0.5, 1e-12);
  // The camera looks along the base's x; its optical centre sits at camera_m.
  EXPECT_TRUE(b.T_base_camera.linear().col(2).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(b.T_base_camera.translation().isApprox(Eigen::Vector3d(0.05, 0, 0.45)));
  p.body_max_m = {0.2, -0.3, 0.5};
  EXPECT_NE(p.validate(), "");
}

}  // namespace
}  // namespace mapfuse::fusion
