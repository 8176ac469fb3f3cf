#include "mapfuse/web/map_payload.hpp"

#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse::web {

PointCloudRGB randomCloud(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> x(-3.0f, 3.0f), z(0.0f, 2.5f);
  std::uniform_int_distribution<int> c(0, 255);
  PointCloudRGB cloud;
  for (std::size_t i = 0; i < n; ++i) {
    cloud.points.emplace_back(x(rng), x(rng) * 0.5f, z(rng));
    cloud.colors.push_back({static_cast<std::uint8_t>(c(rng)), static_cast<std::uint8_t>(c(rng)),
                            static_cast<std::uint8_t>(c(rng))});
  }
  return cloud;
}

TEST(MapPayload, RoundTripWithinQuantisation) {
  const PointCloudRGB cloud = randomCloud(5000, 1);
  const std::string payload = encodeMapPayload(cloud, 10000);
  std::uint32_t index_bytes = 0;
  std::memcpy(&index_bytes, payload.data() + 40, 4);
  EXPECT_EQ(index_bytes % 4, 0u);
  EXPECT_EQ(payload.size(), kMapHeaderBytes + index_bytes + 9 * cloud.size());
  EXPECT_EQ(std::memcmp(payload.data(), "MFMAP02", 8), 0);
  std::size_t total = 0;
  const PointCloudRGB back = decodeMapPayload(payload, &total);
  EXPECT_EQ(total, cloud.size());
  ASSERT_EQ(back.size(), cloud.size());
  const auto [lo, hi] = cloud.bounds();
  // Half a step of 65534 over the box, per axis, plus float rounding.
  const Eigen::Vector3f tol = (hi - lo) / 65534.0f * 0.5f + Eigen::Vector3f::Constant(1e-6f);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_TRUE(((back.points[i] - cloud.points[i]).cwiseAbs().array() <= tol.array()).all()) << i;
    EXPECT_EQ(back.colors[i], cloud.colors[i]);
  }
}

TEST(MapPayload, BudgetIsHonouredAndSpread) {
  const PointCloudRGB cloud = randomCloud(100000, 2);
  std::size_t total = 0;
  const PointCloudRGB back = decodeMapPayload(encodeMapPayload(cloud, 1234), &total);
  EXPECT_EQ(back.size(), 1234u);
  EXPECT_EQ(total, 100000u);
  // Spread over the map, not its first 1234 points: the kept points' box is nearly the map's.
  const auto [lo, hi] = cloud.bounds();
  const auto [blo, bhi] = back.bounds();
  EXPECT_LT((blo - lo).norm(), 0.1f);
  EXPECT_LT((bhi - hi).norm(), 0.1f);
  // Deterministic.
  EXPECT_EQ(encodeMapPayload(cloud, 1234), encodeMapPayload(cloud, 1234));
}

TEST(MapPayload, EmptyAndUncolouredMaps) {
  const PointCloudRGB empty;
  EXPECT_EQ(decodeMapPayload(encodeMapPayload(empty, 10)).size(), 0u);
  PointCloudRGB grey;
  grey.points = {{0, 0, 0}, {1, 2, 3}};
  const PointCloudRGB back = decodeMapPayload(encodeMapPayload(grey, 10));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back.colors[1], (std::array<std::uint8_t, 3>{255, 255, 255}));
  EXPECT_NEAR(back.points[1].z(), 3.0f, 1e-3f);
}

TEST(MapPayload, PointsAreGroupedByTheirRobot) {
  const PointCloudRGB cloud = randomCloud(1000, 4);
  std::vector<int> owner(cloud.size());
  for (std::size_t i = 0; i < owner.size(); ++i)
    owner[i] = static_cast<int>(i % 3) - 1;  // -1, 0, 1
  std::vector<MapGroup> groups;
  const PointCloudRGB back =
      decodeMapPayload(encodeMapPayload(cloud, 600, owner, {"alpha", "beta"}), nullptr, &groups);
  ASSERT_EQ(groups.size(), 3u);
  // No robot first, then in the robots' order; counts as the even spread kept them.
  EXPECT_EQ(groups[0].robot, "");
  EXPECT_EQ(groups[1].robot, "alpha");
  EXPECT_EQ(groups[2].robot, "beta");
  std::size_t expect[3] = {0, 0, 0};
  for (std::size_t k = 0; k < 600; ++k) ++expect[(k * 1000 / 600) % 3];
  for (int g = 0; g < 3; ++g) EXPECT_EQ(groups[g].count, expect[g]) << g;
  // Each range holds exactly its robot's points: alpha's first point is source point 1.
  EXPECT_NEAR(back.points[groups[0].count].x(), cloud.points[1].x(), 1e-3f);
  EXPECT_EQ(back.colors[groups[0].count], cloud.colors[1]);
  EXPECT_THROW(encodeMapPayload(cloud, 10, {1, 2}, {"a"}), InputError);  // owners of a wrong size
}

TEST(MapPayload, MalformedIsRefused) {
  std::string p = encodeMapPayload(randomCloud(10, 3), 10);
  EXPECT_THROW(decodeMapPayload(p.substr(0, p.size() - 1)), InputError);
  EXPECT_THROW(decodeMapPayload("MFMAP02"), InputError);
  std::string bad_index = p;
  bad_index[kMapHeaderBytes] = '[';  // not the index's JSON object any more
  EXPECT_THROW(decodeMapPayload(bad_index), InputError);
  p[0] = 'X';
  EXPECT_THROW(decodeMapPayload(p), InputError);
}

}  // namespace mapfuse::web
