#include "mapfuse/eval/stats.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace mapfuse::eval {
namespace {

TEST(ErrorStats, EmptyIsAllZero) {
  const ErrorStats s = computeErrorStats({});
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.rmse, 0.0);
  EXPECT_EQ(s.max, 0.0);
}

TEST(ErrorStats, MatchesHandComputedValues) {
  const ErrorStats s = computeErrorStats({3.0, 1.0, 4.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(30.0 / 4.0));
  EXPECT_DOUBLE_EQ(s.stddev, std::sqrt(1.25));  // population std, as numpy.std
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(computeErrorStats({5.0, 1.0, 2.0}).median, 2.0);
}

TEST(ErrorStats, JsonHasEveryField) {
  const nlohmann::json j = computeErrorStats({1.0, 2.0});
  for (const char* key : {"count", "rmse", "mean", "median", "std", "min", "max"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["count"], 2);
  EXPECT_DOUBLE_EQ(j["mean"].get<double>(), 1.5);
}

}  // namespace
}  // namespace mapfuse::eval
