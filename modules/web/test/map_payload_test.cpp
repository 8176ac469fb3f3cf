#include "mapfuse/web/map_payload.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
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

/// Within half a quantisation step of a block (its edge / 65534) of each other, or NaN-free
/// equal.
bool sameCloud(const PointCloudRGB& a, const PointCloudRGB& b, float tol) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if ((a.points[i] - b.points[i]).cwiseAbs().maxCoeff() > tol || a.colors[i] != b.colors[i])
      return false;
  return true;
}

/// The kept points of `cloud` found back in `back` (each within `tol`, same colour).
void expectPointsOf(const PointCloudRGB& cloud, const PointCloudRGB& back, float tol) {
  using Cell = std::array<long, 3>;
  const auto cell = [](const Eigen::Vector3f& p) {
    return Cell{std::lround(std::floor(p.x() * 100)), std::lround(std::floor(p.y() * 100)),
                std::lround(std::floor(p.z() * 100))};
  };
  std::map<Cell, std::vector<std::size_t>> at;  // 1 cm cell -> source points
  for (std::size_t i = 0; i < cloud.size(); ++i) at[cell(cloud.points[i])].push_back(i);
  for (std::size_t k = 0; k < back.size(); ++k) {
    const Cell c = cell(back.points[k]);
    std::size_t best = cloud.size();
    float best_d = tol;
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = at.find({c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == at.end()) continue;
          for (std::size_t i : it->second) {
            const float d = (cloud.points[i] - back.points[k]).cwiseAbs().maxCoeff();
            if (d <= best_d) best = i, best_d = d;
          }
        }
    ASSERT_LT(best, cloud.size()) << "point " << k << " is not within " << tol << " of the map";
    EXPECT_EQ(cloud.colors[best], back.colors[k]) << k;
  }
}

TEST(MapPayload, RoundTripWithinQuantisation) {
  const PointCloudRGB cloud = randomCloud(5000, 1);
  const std::string payload = encodeMapPayload(cloud, 10000);
  std::uint32_t index_bytes = 0;
  std::memcpy(&index_bytes, payload.data() + 40, 4);
  EXPECT_EQ(index_bytes % 4, 0u);
  EXPECT_EQ(payload.size(), kMapHeaderBytes + index_bytes + 12 * cloud.size());
  EXPECT_EQ(std::memcmp(payload.data(), "MFMAP03", 8), 0);
  const DecodedMap d = decodeMap(payload);
  EXPECT_EQ(d.total, cloud.size());
  EXPECT_TRUE(d.base.empty());
  EXPECT_GT(d.chunks.size(), 1u);  // a 6 m room in blocks of at least 1 m
  const PointCloudRGB back = d.cloud();
  ASSERT_EQ(back.size(), cloud.size());
  // Half a step of 65534 over a block (the blocks are at most the map's longest side), plus
  // float rounding.
  const auto [lo, hi] = cloud.bounds();
  expectPointsOf(cloud, back, (hi - lo).maxCoeff() / 65534.0f + 1e-5f);
  // Every point inside its chunk's block, in its four components (the fourth 0, alpha 255).
  for (std::size_t k = 0; k < 4 * cloud.size(); k += 4) {
    std::int16_t w = 1;
    std::memcpy(&w, payload.data() + kMapHeaderBytes + index_bytes + 2 * k + 6, 2);
    EXPECT_EQ(w, 0);
    EXPECT_EQ(static_cast<unsigned char>(
                  payload[kMapHeaderBytes + index_bytes + 8 * cloud.size() + k + 3]),
              255u);
  }
}

TEST(MapPayload, BudgetIsHonouredAndSpread) {
  const PointCloudRGB cloud = randomCloud(100000, 2);
  std::size_t total = 0;
  const PointCloudRGB back = decodeMapPayload(encodeMapPayload(cloud, 1234), &total);
  // At most the budget; a fraction in steps of 2^(-1/4) keeps more than 70 % of it.
  EXPECT_LE(back.size(), 1234u);
  EXPECT_GE(back.size(), 864u);
  EXPECT_EQ(total, 100000u);
  EXPECT_DOUBLE_EQ(sampleFraction(100000, 1234), std::pow(2.0, -26 / 4.0));
  EXPECT_DOUBLE_EQ(sampleFraction(1000, 1234), 1.0);
  // Spread over the map, not its first points: the kept points' box is nearly the map's.
  const auto [lo, hi] = cloud.bounds();
  const auto [blo, bhi] = back.bounds();
  EXPECT_LT((blo - lo).norm(), 0.1f);
  EXPECT_LT((bhi - hi).norm(), 0.1f);
  // Deterministic, and the same whatever order the map file stores its points in.
  EXPECT_EQ(encodeMapPayload(cloud, 1234), encodeMapPayload(cloud, 1234));
  PointCloudRGB reversed = cloud;
  std::reverse(reversed.points.begin(), reversed.points.end());
  std::reverse(reversed.colors.begin(), reversed.colors.end());
  EXPECT_EQ(encodeMapPayload(reversed, 1234), encodeMapPayload(cloud, 1234));
}

TEST(MapPayload, EmptyAndUncolouredMaps) {
  const PointCloudRGB empty;
  EXPECT_EQ(decodeMapPayload(encodeMapPayload(empty, 10)).size(), 0u);
  PointCloudRGB grey;
  grey.points = {{0, 0, 0}, {1, 2, 3}, {std::nanf(""), 0, 0}};
  const PointCloudRGB back = decodeMapPayload(encodeMapPayload(grey, 10));
  ASSERT_EQ(back.size(), 2u);  // the NaN point is not sent
  EXPECT_EQ(back.colors[1], (std::array<std::uint8_t, 3>{255, 255, 255}));
  const float z = std::max(back.points[0].z(), back.points[1].z());
  EXPECT_NEAR(z, 3.0f, 1e-3f);
}

TEST(MapPayload, PointsAreChunkedByTheirRobot) {
  const PointCloudRGB cloud = randomCloud(1000, 4);
  std::vector<int> owner(cloud.size());
  for (std::size_t i = 0; i < owner.size(); ++i)
    owner[i] = static_cast<int>(i % 3) - 1;  // -1, 0, 1
  const DecodedMap d = decodeMap(mapPayload(chunkMap(cloud, 5000, owner, {"alpha", "beta"})));
  std::map<std::string, std::size_t> per_robot;
  for (const auto& c : d.chunks) {
    per_robot[c.robot] += c.points.size();
    // Each chunk holds its robot's points only.
    for (std::size_t k = 0; k < c.points.size(); ++k) {
      std::size_t src = cloud.size();
      for (std::size_t i = 0; i < cloud.size(); ++i)
        if ((cloud.points[i] - c.points.points[k]).norm() < 1e-3f) src = i;
      ASSERT_LT(src, cloud.size());
      EXPECT_EQ(c.robot, std::string(owner[src] < 0 ? "" : owner[src] == 0 ? "alpha" : "beta"));
    }
  }
  EXPECT_EQ(per_robot[""], 334u);
  EXPECT_EQ(per_robot["alpha"], 333u);
  EXPECT_EQ(per_robot["beta"], 333u);
  std::vector<MapGroup> groups;
  (void)decodeMapPayload(encodeMapPayload(cloud, 5000, owner, {"alpha", "beta"}), nullptr, &groups);
  EXPECT_EQ(groups.size(), 3u);
  EXPECT_THROW(encodeMapPayload(cloud, 10, {1, 2}, {"a"}), InputError);  // owners of a wrong size
}

/// The room of randomCloud cut at x <= x_max, in an order of its own.
PointCloudRGB upTo(const PointCloudRGB& all, float x_max, bool reverse) {
  PointCloudRGB c;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all.points[i].x() <= x_max) {
      c.points.push_back(all.points[i]);
      c.colors.push_back(all.colors[i]);
    }
  if (reverse) {
    std::reverse(c.points.begin(), c.points.end());
    std::reverse(c.colors.begin(), c.colors.end());
  }
  return c;
}

TEST(MapPayload, ADeltaAppliedIsTheFullMapOfItsVersion) {
  // A map growing along x, as a live run's does; budget not reached, then reached.
  const PointCloudRGB all = randomCloud(40000, 5);
  // v1 (x <= 1.2, 28 000 points) and v2 (x <= 1.5, 30 000) share their blocks (4 m) and, with
  // a budget of 16 000, their sample fraction (1/2).
  for (const std::size_t budget : {std::size_t{100000}, std::size_t{16000}}) {
    const MapChunks v1 = chunkMap(upTo(all, 1.2f, false), budget, {}, {}, "v1");
    const MapChunks v2 = chunkMap(upTo(all, 1.5f, true), budget, {}, {}, "v2");
    const DecodedMap held = decodeMap(mapPayload(v1));
    const std::string delta_bytes = mapPayload(v2, &v1);
    const DecodedMap delta = decodeMap(delta_bytes);
    EXPECT_EQ(delta.base, "v1");
    const DecodedMap applied = applyMapDelta(held, delta);
    const DecodedMap full = decodeMap(mapPayload(v2));
    EXPECT_EQ(applied.version, "v2");
    ASSERT_EQ(applied.chunks.size(), full.chunks.size()) << budget;
    for (std::size_t i = 0; i < full.chunks.size(); ++i) {
      EXPECT_EQ(applied.chunks[i].id, full.chunks[i].id);
      EXPECT_TRUE(sameCloud(applied.chunks[i].points, full.chunks[i].points, 0.0f)) << i;
    }
    EXPECT_GT(full.cloud().size(), held.cloud().size());
    // Only what changed travels: the block x < 0 is kept.
    EXPECT_FALSE(delta.keep.empty()) << budget;
    EXPECT_LT(delta_bytes.size(), mapPayload(v2).size()) << budget;
  }
}

TEST(MapPayload, ADeltaFromAnotherVersionIsRefused) {
  const PointCloudRGB all = randomCloud(2000, 6);
  const MapChunks v1 = chunkMap(upTo(all, 0.0f, false), 100, {}, {}, "v1");
  const MapChunks v2 = chunkMap(all, 100, {}, {}, "v2");
  DecodedMap other = decodeMap(mapPayload(v1));
  other.version = "v0";
  EXPECT_THROW(applyMapDelta(other, decodeMap(mapPayload(v2, &v1))), InputError);
  // A full payload replaces whatever is held.
  EXPECT_EQ(applyMapDelta(other, decodeMap(mapPayload(v2))).version, "v2");
}

TEST(MapPayload, MalformedIsRefused) {
  std::string p = encodeMapPayload(randomCloud(10, 3), 10);
  EXPECT_THROW(decodeMapPayload(p.substr(0, p.size() - 1)), InputError);
  EXPECT_THROW(decodeMapPayload("MFMAP03"), InputError);
  std::string bad_index = p;
  bad_index[kMapHeaderBytes] = '[';  // not the index's JSON object any more
  EXPECT_THROW(decodeMapPayload(bad_index), InputError);
  p[0] = 'X';
  EXPECT_THROW(decodeMapPayload(p), InputError);
}

}  // namespace mapfuse::web
