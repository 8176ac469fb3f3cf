// Ratio-test match counts against a brute-force oracle, binary and float descriptors.
#include "mapfuse/registration/descriptor_match.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace mapfuse {
namespace {

FeatureSet randomSet(DescriptorKind kind, int bytes, std::size_t n, std::mt19937& rng) {
  FeatureSet f;
  f.kind = kind;
  f.descriptor_bytes = bytes;
  f.points.assign(n, Eigen::Vector3f::Zero());
  f.descriptors.resize(n * static_cast<std::size_t>(bytes));
  if (kind == DescriptorKind::kBinary) {
    std::uniform_int_distribution<int> byte(0, 255);
    for (auto& b : f.descriptors) b = static_cast<std::uint8_t>(byte(rng));
  } else {
    std::normal_distribution<float> g(0.0f, 1.0f);
    for (std::size_t i = 0; i < f.descriptors.size() / 4; ++i) {
      const float v = g(rng);
      std::memcpy(f.descriptors.data() + 4 * i, &v, 4);
    }
  }
  return f;
}

double distance(const FeatureSet& f, const std::uint8_t* a, const std::uint8_t* b) {
  double d = 0;
  if (f.kind == DescriptorKind::kBinary) {
    for (int i = 0; i < f.descriptor_bytes; ++i) d += __builtin_popcount(a[i] ^ b[i]);
    return d;
  }
  for (int i = 0; i < f.descriptor_bytes / 4; ++i) {
    float x, y;
    std::memcpy(&x, a + 4 * i, 4);
    std::memcpy(&y, b + 4 * i, 4);
    d += (x - y) * (x - y);
  }
  return std::sqrt(d);
}

int oracle(const FeatureSet& q, const FeatureSet& t, double ratio, int max_query, int max_ham) {
  int good = 0;
  for (std::size_t i = 0; i < std::min<std::size_t>(q.size(), max_query); ++i) {
    double best = std::numeric_limits<double>::infinity(), second = best;
    for (std::size_t j = 0; j < t.size(); ++j) {
      const double d = distance(q, q.descriptor(i), t.descriptor(j));
      if (d < best) {
        second = best;
        best = d;
      } else if (d < second) {
        second = d;
      }
    }
    const bool close = q.kind != DescriptorKind::kBinary || best <= max_ham;
    good += close && best < ratio * second;
  }
  return good;
}

TEST(DescriptorMatch, RatioTestCountsAgreeWithBruteForce) {
  std::mt19937 rng(5);
  for (const auto& [kind, bytes] : {std::pair{DescriptorKind::kBinary, 32},
                                    {DescriptorKind::kBinary, 61},  // AKAZE's row size
                                    {DescriptorKind::kFloat32, 128}}) {
    const FeatureSet t = randomSet(kind, bytes, 300, rng);
    // Queries: noisy copies of half the target rows (they match), and unrelated rows.
    FeatureSet q = randomSet(kind, bytes, 200, rng);
    std::uniform_int_distribution<int> pick(0, 299), pos(0, bytes * 8 - 1);
    for (std::size_t i = 0; i < 100; ++i) {
      std::memcpy(q.descriptors.data() + i * bytes, t.descriptor(pick(rng)), bytes);
      if (kind == DescriptorKind::kBinary)
        for (int k = 0; k < 10; ++k) {
          const int b = pos(rng);
          q.descriptors[i * bytes + b / 8] ^= static_cast<std::uint8_t>(1u << (b % 8));
        }
    }
    for (const double ratio : {0.6, 0.8, 1.0})
      for (const int max_query : {50, 150, 1000}) {
        const int got = countRatioTestMatches(q, t.descriptors.data(), t.size(), ratio, max_query);
        EXPECT_EQ(got, oracle(q, t, ratio, max_query, 64)) << bytes << " " << ratio;
        if (ratio == 0.8 && max_query == 1000) {
          EXPECT_GE(got, 90) << "the copies match";
        }
      }
  }
  const FeatureSet one = randomSet(DescriptorKind::kBinary, 32, 1, rng);
  EXPECT_EQ(countRatioTestMatches(one, one.descriptors.data(), 1, 0.8, 10), 0);
}

}  // namespace
}  // namespace mapfuse
