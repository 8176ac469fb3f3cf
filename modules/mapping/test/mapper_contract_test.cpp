// What every registered mapper promises (one fixture parameterised over the registry): frames
// integrate incrementally, reset() + integrating the stored keyframes at new poses gives exactly
// the map a fresh mapper builds at those poses (the re-build after the fuser moves poses), and
// invalid inputs are InputErrors.
#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/mapping/builtins.hpp"
#include "mapfuse/mapping/mapper.hpp"
#include "synthetic_scenes.hpp"

namespace mapfuse::mapping {
namespace {

using scenes::Box;
using scenes::lookAt;

class MapperContract : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<Mapper> make() const {
    PluginRegistry registry;
    registerBuiltins(registry);
    return registry.of<Mapper>().create(GetParam());
  }
  static std::vector<Box> scene() {
    return {{{-2.0, -2.0, -0.1}, {2.0, 2.0, 0.0}, {90, 160, 220}},
            {{0.2, -0.2, 0.0}, {0.6, 0.2, 0.35}, {220, 60, 40}}};
  }
  /// Keyframes of the scene seen from a short arc of poses.
  static std::vector<Keyframe> keyframes(const std::vector<Eigen::Isometry3d>& poses) {
    std::vector<Keyframe> out;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      Keyframe kf;
      kf.index = static_cast<std::int64_t>(i);
      kf.frame = scenes::renderFrame(scene(), poses[i]);
      kf.frame.sequence = kf.index;
      out.push_back(std::move(kf));
    }
    return out;
  }
  static std::vector<Eigen::Isometry3d> arc(double shift_m) {
    std::vector<Eigen::Isometry3d> out;
    for (int i = 0; i < 3; ++i)
      out.push_back(lookAt({-0.7 + shift_m, -0.3 + 0.3 * i, 0.9}, {0.4, 0.0, 0.1}));
    return out;
  }
  static bool sameCloud(const PointCloudRGB& a, const PointCloudRGB& b) {
    if (a.points.size() != b.points.size() || a.colors != b.colors) return false;
    for (std::size_t i = 0; i < a.points.size(); ++i)
      if (a.points[i] != b.points[i]) return false;
    return true;
  }
};

TEST_P(MapperContract, IntegratesIncrementally) {
  auto mapper = make();
  const auto poses = arc(0.0);
  const auto kfs = keyframes(poses);
  mapper->integrate(kfs[0].frame, poses[0]);
  const auto one = mapper->extractPointCloud();
  EXPECT_FALSE(one.empty());
  for (std::size_t i = 1; i < kfs.size(); ++i) mapper->integrate(kfs[i].frame, poses[i]);
  const auto all = mapper->extractPointCloud();
  EXPECT_EQ(mapper->stats().frames_integrated, kfs.size());
  EXPECT_FALSE(sameCloud(one, all));
  EXPECT_GT(mapper->stats().cells, 0u);
  EXPECT_GT(mapper->stats().memory_bytes, 0u);
}

TEST_P(MapperContract, RebuildAtNewPosesEqualsAFreshMap) {
  const auto old_poses = arc(0.0);
  auto kfs = keyframes(old_poses);
  // The fuser moves every pose by the same small correction; the images stay as they were.
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
  correction.translation() = Eigen::Vector3d(0.03, -0.02, 0.01);
  correction.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Isometry3d> new_poses;
  for (const auto& T : old_poses) new_poses.push_back(correction * T);

  auto mapper = make();
  for (std::size_t i = 0; i < kfs.size(); ++i) mapper->integrate(kfs[i].frame, old_poses[i]);
  const auto before = mapper->extractPointCloud();
  mapper->rebuild(kfs, [&](const Keyframe& kf) { return new_poses[kf.index]; });
  const auto rebuilt = mapper->extractPointCloud();

  auto fresh = make();
  for (std::size_t i = 0; i < kfs.size(); ++i) fresh->integrate(kfs[i].frame, new_poses[i]);
  EXPECT_TRUE(sameCloud(rebuilt, fresh->extractPointCloud()));
  EXPECT_FALSE(sameCloud(rebuilt, before));
  EXPECT_EQ(mapper->stats().frames_integrated, kfs.size());
  EXPECT_EQ(mapper->stats().cells, fresh->stats().cells);
}

TEST_P(MapperContract, ResetForgetsEverything) {
  auto mapper = make();
  const auto poses = arc(0.0);
  const auto kfs = keyframes(poses);
  mapper->integrate(kfs[0].frame, poses[0]);
  mapper->reset();
  EXPECT_TRUE(mapper->extractPointCloud().empty());
  EXPECT_EQ(mapper->stats().frames_integrated, 0u);
}

TEST_P(MapperContract, InvalidInputsThrowInputError) {
  auto mapper = make();
  const auto poses = arc(0.0);
  auto kfs = keyframes(poses);
  Eigen::Isometry3d nan_pose = poses[0];
  nan_pose.translation().x() = std::nan("");
  EXPECT_THROW(mapper->integrate(kfs[0].frame, nan_pose), InputError);
  Frame no_depth = kfs[0].frame;
  no_depth.depth = DepthImage();
  EXPECT_THROW(mapper->integrate(no_depth, poses[0]), InputError);
}

TEST_P(MapperContract, ExportNativeRefusesUnknownExtensions) {
  auto mapper = make();
  EXPECT_THROW(mapper->exportNative("map.unknown-extension"), ConfigError);
}

std::vector<std::string> registeredMappers() {
  PluginRegistry registry;
  registerBuiltins(registry);
  return registry.of<Mapper>().types();
}

INSTANTIATE_TEST_SUITE_P(AllMappers, MapperContract, ::testing::ValuesIn(registeredMappers()),
                         [](const auto& info) { return info.param; });

TEST(MapperRegistry, HasEveryMapKind) {
  const auto types = registeredMappers();
  EXPECT_NE(std::find(types.begin(), types.end(), "voxel"), types.end());
  EXPECT_NE(std::find(types.begin(), types.end(), "tsdf"), types.end());
#if defined(MAPFUSE_HAVE_OCTOMAP)
  EXPECT_NE(std::find(types.begin(), types.end(), "octomap"), types.end());
#endif
}

}  // namespace
}  // namespace mapfuse::mapping
