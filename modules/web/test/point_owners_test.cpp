#include "mapfuse/web/point_owners.hpp"

#include <gtest/gtest.h>

namespace mapfuse::web {

PointCloudRGB line(float y, float z, int n = 50) {
  PointCloudRGB c;
  for (int i = 0; i < n; ++i) {
    c.points.emplace_back(-2.5f + 5.0f * i / (n - 1), y, z);
    c.colors.push_back({100, 100, 100});
  }
  return c;
}

std::vector<Eigen::Vector3f> path(float y) {
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 20; ++i) p.emplace_back(-2.0f + 0.2f * i, y, 1.0f);
  return p;
}

TEST(PointOwners, NearestPathWithoutRobotMaps) {
  // Two robots along y = -1 and y = +1; walls of points at y = -1.8 and y = +1.8.
  PointCloudRGB map = line(-1.8f, 0.5f);
  const PointCloudRGB far = line(1.8f, 0.5f);
  map.points.insert(map.points.end(), far.points.begin(), far.points.end());
  map.colors.insert(map.colors.end(), far.colors.begin(), far.colors.end());
  std::vector<RobotPoints> robots(2);
  robots[0].cameras = path(-1.0f);
  robots[1].cameras = path(1.0f);
  const std::vector<int> owner = assignOwners(map, robots);
  ASSERT_EQ(owner.size(), map.size());
  for (std::size_t i = 0; i < 50; ++i) EXPECT_EQ(owner[i], 0) << i;
  for (std::size_t i = 50; i < 100; ++i) EXPECT_EQ(owner[i], 1) << i;
}

TEST(PointOwners, ARobotsOwnMapWinsOverANearerPath) {
  // The wall at y = -1.8 is nearer robot 0's path, but only robot 1's own map holds it (robot 1
  // saw it from across the room): its points are robot 1's.
  const PointCloudRGB map = line(-1.8f, 0.5f);
  std::vector<RobotPoints> robots(2);
  robots[0].cameras = path(-1.0f);
  robots[1].cameras = path(1.0f);
  const PointCloudRGB own0 = line(0.0f, 3.0f), own1 = map;
  robots[0].own_map = &own0;
  robots[1].own_map = &own1;
  for (int o : assignOwners(map, robots)) EXPECT_EQ(o, 1);
  // Both saw it: the nearer path decides.
  robots[0].own_map = &own1;
  for (int o : assignOwners(map, robots)) EXPECT_EQ(o, 0);
}

TEST(PointOwners, NoCamerasNoOwner) {
  const PointCloudRGB map = line(0.0f, 0.0f, 5);
  EXPECT_EQ(assignOwners(map, {}), std::vector<int>(5, -1));
  std::vector<RobotPoints> robots(1);  // a robot with no path yet
  EXPECT_EQ(assignOwners(map, robots), std::vector<int>(5, -1));
  robots[0].cameras = {{0, 0, 1}};
  EXPECT_EQ(assignOwners(map, robots), std::vector<int>(5, 0));
}

}  // namespace mapfuse::web
