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
  EXPECT_EQ(payload.size(), kMapHeaderBytes + 9 * cloud.size());
  EXPECT_EQ(std::memcmp(payload.data(), "MFMAP01", 8), 0);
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

TEST(MapPayload, MalformedIsRefused) {
  std::string p = encodeMapPayload(randomCloud(10, 3), 10);
  EXPECT_THROW(decodeMapPayload(p.substr(0, p.size() - 1)), InputError);
  EXPECT_THROW(decodeMapPayload("MFMAP01"), InputError);
  p[0] = 'X';
  EXPECT_THROW(decodeMapPayload(p), InputError);
}

}  // namespace mapfuse::web
