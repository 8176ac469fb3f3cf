// Dense refinement after the link-node fusion: two robots with drifting odometry in an analytic
// room (walls and spheres ray-cast into depth images at the true poses), one link-node between
// them. The fast_gicp edges between overlapping keyframes must pull the fused poses to the truth.
#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "fusion_fixtures.hpp"
#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/fusion/link_node_fuser.hpp"
#include "mapfuse/registration/fast_gicp.hpp"

namespace mapfuse::fusion {
namespace {

using test::pose;
constexpr double kDeg = M_PI / 180.0;

/// A 6 x 5 x 2.6 m room with spheres in it (so no view is a single plane).
struct Room {
  struct Sphere {
    Eigen::Vector3d c;
    double r;
  };
  Eigen::Vector3d lo{-3.0, -2.5, -1.0}, hi{3.0, 2.5, 1.6};
  std::vector<Sphere> spheres;
  Room() {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> x(-2.6, 2.6), y(-2.1, 2.1), z(-0.8, 1.3), r(0.15, 0.4);
    for (int i = 0; i < 24; ++i) {
      Sphere s;
      s.c.x() = x(rng);
      s.c.y() = y(rng);
      s.c.z() = z(rng);
      s.r = r(rng);
      if (s.c.head<2>().norm() > 1.2) spheres.push_back(s);  // keep the middle free for cameras
    }
  }
  /// Distance along the unit ray from o to the first surface.
  double cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double t = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k)
      if (std::abs(d[k]) > 1e-12) t = std::min(t, ((d[k] > 0 ? hi[k] : lo[k]) - o[k]) / d[k]);
    for (const Sphere& s : spheres) {
      const Eigen::Vector3d oc = o - s.c;
      const double b = oc.dot(d), c = oc.squaredNorm() - s.r * s.r, disc = b * b - c;
      if (disc < 0) continue;
      const double hit = -b - std::sqrt(disc);
      if (hit > 1e-6) t = std::min(t, hit);
    }
    return t;
  }
  Frame render(const Eigen::Isometry3d& T_world_camera, int robot, std::int64_t seq) const {
    Frame f;
    f.robot_id = robot;
    f.sequence = seq;
    f.intrinsics = {130.0, 130.0, 79.5, 59.5, 160, 120};
    f.depth = DepthImage(160, 120, 0.0f);
    for (int v = 0; v < 120; ++v)
      for (int u = 0; u < 160; ++u) {
        const Eigen::Vector3d ray = f.intrinsics.backProject(u, v, 1.0);
        const Eigen::Vector3d d = (T_world_camera.linear() * ray).normalized();
        const double t = cast(T_world_camera.translation(), d);
        const double z = t / ray.norm();  // depth along the optical axis
        if (std::isfinite(z) && z < 5.0) f.depth.at(u, v) = static_cast<float>(z);
      }
    return f;
  }
};

/// A robot turning on the spot near the room's middle, looking horizontally (camera z forward).
test::TruthRobot turningRobot(int id, const Eigen::Vector3d& at, double yaw0, int n) {
  test::TruthRobot t;
  t.id = id;
  for (int i = 0; i < n; ++i) {
    const double yaw = yaw0 + 0.25 * i;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    // Camera axes: z forward (along yaw), x right, y down.
    const Eigen::Vector3d fwd(std::cos(yaw), std::sin(yaw), 0.0), down(0, 0, -1);
    T.linear().col(2) = fwd;
    T.linear().col(1) = down;
    T.linear().col(0) = down.cross(fwd);
    T.translation() = at + Eigen::Vector3d(0.1 * i, 0.05 * std::sin(i), 0.0);
    t.T_world_node.push_back(T);
  }
  return t;
}

struct Scene {
  Room room;
  std::vector<test::TruthRobot> truth{turningRobot(1, {-0.3, 0.0, 0.2}, 0.0, 12),
                                      turningRobot(2, {0.3, 0.2, 0.3}, 0.5, 12)};
  std::vector<RobotMap> maps;
  Scene() {
    std::mt19937 rng(11);
    const test::Noise odometry{0.006, 0.2 * kDeg}, link{0.005, 0.2 * kDeg};
    for (const auto& t : truth) {
      RobotMap m = test::robotMap(t, odometry, rng);
      for (std::size_t i = 0; i < t.T_world_node.size(); ++i)
        m.keyframes.push_back(
            {t.id, static_cast<std::int64_t>(i), room.render(t.T_world_node[i], t.id, i)});
      maps.push_back(std::move(m));
    }
    maps[0].links.push_back(test::trueLink(truth[0], 2, truth[1], 1, link, rng));
  }
  /// Largest error of the fused keyframe poses against the truth in robot 1's frame.
  test::PoseDifference error(const FusionResult& f) const {
    PoseGraph g;
    for (const auto& t : truth)
      for (std::size_t i = 0; i < t.T_world_node.size(); ++i)
        g.addNode({{t.id, static_cast<std::int64_t>(i)},
                   test::truthInReference(truth[0], t, i),
                   0.0,
                   false});
    return test::maxDifference(f.graph, g);
  }
};

FusionResult fuse(const Scene& s, bool refine, int passes = 1, bool within_robot = true) {
  LinkNodeFuserParams p;
  p.refine.passes = passes;
  p.refine.within_robot = within_robot;
  LinkNodeFuser fuser(p);
  fuser.setOptimizer(test::ceres());
  if (refine) {
    registration::FastGicpParams gp;
    gp.cloud.voxel_m = 0.03;
    gp.cloud.pixel_stride = 1;
    fuser.setRefiner(std::make_unique<registration::FastGicpRefiner>(gp));
  }
  return fuser.fuse(s.maps);
}

TEST(DenseRefinement, PullsTheFusedKeyframesToTheTruth) {
  const Scene s;
  const FusionResult before = fuse(s, false);
  const FusionResult after = fuse(s, true);
  ASSERT_TRUE(after.merged(1, 2));
  const test::PoseDifference e0 = s.error(before), e1 = s.error(after);
  // The odometry drift (6 mm, 0.2 deg per step) leaves centimetres; the depth is exact.
  EXPECT_GT(e0.translation_m, 0.03);
  EXPECT_LT(e1.translation_m, 0.01) << "before " << e0.translation_m;
  EXPECT_LT(e1.rotation_deg, 0.3) << "before " << e0.rotation_deg;
  const RefinementStats& r = after.refinement;
  EXPECT_EQ(r.passes, 1);
  EXPECT_EQ(r.keyframes, 24u);
  EXPECT_GT(r.tried, 10u);
  EXPECT_GT(r.accepted, 10u);
  EXPECT_LE(r.accepted, r.tried);
  EXPECT_EQ(after.times.all().count("refine"), 1u);
  EXPECT_EQ(before.refinement.tried, 0u);
  EXPECT_EQ(before.times.all().count("refine"), 0u);
  // Refinement edges are in the graph: kLink across robots, kLoopClosure within one.
  std::size_t links = 0;
  for (const auto& e : after.graph.edges()) links += e.kind == EdgeKind::kLink ? 1 : 0;
  EXPECT_GT(links, 1u);
}

TEST(DenseRefinement, OffWithZeroPassesAndDeterministic) {
  const Scene s;
  const FusionResult off = fuse(s, true, 0);
  const FusionResult plain = fuse(s, false);
  EXPECT_EQ(off.refinement.tried, 0u);
  EXPECT_LT(test::maxDifference(off.graph, plain.graph).translation_m, 1e-12);
  const FusionResult a = fuse(s, true), b = fuse(s, true);
  EXPECT_EQ(a.refinement.accepted, b.refinement.accepted);
  EXPECT_LT(test::maxDifference(a.graph, b.graph).translation_m, 1e-12);
}

/// Edges of the fused graph that neither robot's own graph nor a link-node holds: the refinement's.
std::pair<std::size_t, std::size_t> refinementEdges(const Scene& s, const FusionResult& f) {
  std::size_t within = 0, across = 0;
  for (const auto& e : f.graph.edges()) {
    if (e.from.robot != e.to.robot) {
      across += e.kind == EdgeKind::kLink ? 1 : 0;
      continue;
    }
    const PoseGraph& own = s.maps[static_cast<std::size_t>(e.from.robot - 1)].graph;
    const bool robots_own =
        std::any_of(own.edges().begin(), own.edges().end(),
                    [&](const PoseEdge& o) { return o.from == e.from && o.to == e.to; });
    within += robots_own ? 0 : 1;
  }
  return {within, across};
}

TEST(DenseRefinement, WithinRobotPairsCanBeLeftToTheRobots) {
  // refine_within_robot false: only keyframes of different robots are registered (a robot's own
  // pairs are its SLAM's); by default its revisits are paired too.
  const Scene s;
  const FusionResult all = fuse(s, true), across = fuse(s, true, 1, false);
  const auto [all_within, all_across] = refinementEdges(s, all);
  const auto [only_within, only_across] = refinementEdges(s, across);
  EXPECT_GT(all_within, 0u);
  EXPECT_EQ(only_within, 0u);
  EXPECT_GT(only_across, 1u);
  EXPECT_GT(across.refinement.accepted, 0u);
  EXPECT_LT(across.refinement.tried, all.refinement.tried);
  // The cross-robot edges alone still help, less than with the revisits: these robots' own
  // graphs are bare odometry, with none of the loop closures a robot's SLAM would add.
  const double none = s.error(fuse(s, false)).translation_m;
  EXPECT_LT(s.error(across).translation_m, 0.75 * none);
  EXPECT_LT(s.error(all).translation_m, s.error(across).translation_m);
}

FusionResult fuse(const std::vector<RobotMap>& maps, int passes, const KeyframeImages* images) {
  LinkNodeFuserParams p;
  p.refine.passes = passes;
  LinkNodeFuser fuser(p);
  fuser.setOptimizer(test::ceres());
  registration::FastGicpParams gp;
  gp.cloud.voxel_m = 0.03;
  gp.cloud.pixel_stride = 1;
  fuser.setRefiner(std::make_unique<registration::FastGicpRefiner>(gp));
  return fuser.fuse(maps, {}, images);
}

TEST(DenseRefinement, FromEncodedKeyframesDecodedOneAtATimeAsFromDecodedMaps) {
  // The server keeps keyframes encoded: the refinement reads them from a store, one keyframe at
  // a time. The result is the same as from maps holding the same (decoded) images, and the store
  // never holds more than one decoded image per refinement thread (no cache here).
  const Scene s;
  std::vector<RobotMap> decoded = s.maps, bare = s.maps;
  KeyframeStore store(0);
  for (std::size_t r = 0; r < s.maps.size(); ++r) {
    bare[r].keyframes.clear();
    for (Keyframe& kf : decoded[r].keyframes) {
      codec::EncodedKeyframe e = codec::encodeKeyframe(kf);
      kf = codec::decodeKeyframe(e);  // the images the server sees
      store.add(std::move(e));
      store.check({kf.robot_id, kf.index});
    }
  }
  for (int passes : {1, 2}) {
    const FusionResult a = fuse(decoded, passes, nullptr);
    const FusionResult b = fuse(bare, passes, &store);
    ASSERT_GT(a.refinement.tried, 10u);
    EXPECT_EQ(a.refinement.keyframes, b.refinement.keyframes);
    EXPECT_EQ(a.refinement.candidates, b.refinement.candidates);
    EXPECT_EQ(a.refinement.tried, b.refinement.tried);
    EXPECT_EQ(a.refinement.accepted, b.refinement.accepted);
    ASSERT_EQ(a.graph.nodes().size(), b.graph.nodes().size());
    for (const auto& [id, n] : a.graph.nodes())
      EXPECT_TRUE(n.T_world_node.matrix() == b.graph.node(id).T_world_node.matrix()) << id.str();
  }
  const KeyframeStoreStats st = store.stats();
  EXPECT_EQ(st.keyframes, 24u);
  EXPECT_LE(st.decoded_peak, 2u) << "refine_threads 2: at most two decoded images at once";
  // Per pass: each keyframe once for the overlap tests (depth only); once to prepare it.
  EXPECT_LE(st.depth_decodes, 24u * 3);
  EXPECT_GT(st.depth_decodes, 24u);
  EXPECT_EQ(st.decodes, 24u + 24u * 2);
}

/// Lists the keyframes of `maps` but cannot give their images (a keyframe the server holds
/// that fails to decode).
class UndecodableImages final : public KeyframeImages {
 public:
  explicit UndecodableImages(const std::vector<RobotMap>& maps) : listed_(maps) {}
  std::vector<std::int64_t> withDepth(int robot) const override { return listed_.withDepth(robot); }
  std::shared_ptr<const Frame> frame(const NodeId& id, ImageNeed) const override {
    throw InputError("keyframe " + id.str() + ": corrupt depth");
  }

 private:
  MapImages listed_;
};

TEST(DenseRefinement, AKeyframeThatCannotBeReadIsAnErrorForTheCallerOnEveryThread) {
  // The refinement reads images on its worker threads (refine_threads 2, the default): an error
  // there reaches the caller (it ended the process with std::terminate).
  const Scene s;
  const UndecodableImages images(s.maps);
  EXPECT_THROW(fuse(s.maps, 1, &images), InputError);
}

TEST(DenseRefinement, ParamsAreValidated) {
  LinkNodeFuserParams p;
  p.refine.min_overlap = 1.5;
  EXPECT_THROW(LinkNodeFuser{p}, ConfigError);
  p = {};
  p.refine.passes = -1;
  EXPECT_THROW(LinkNodeFuser{p}, ConfigError);
  LinkNodeFuser fuser({});
  EXPECT_THROW(fuser.setRefiner(nullptr), ConfigError);
}

}  // namespace
}  // namespace mapfuse::fusion
