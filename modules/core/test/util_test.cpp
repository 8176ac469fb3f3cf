// Tests for the small utilities: timing statistics, atomic files, progress line, intrinsics.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/format.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/core/stats.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {
namespace fs = std::filesystem;

TEST(TimingStats, MedianAndPercentiles) {
  TimingStats s;
  EXPECT_EQ(s.median(), 0.0);
  for (double v : {5.0, 1.0, 3.0, 2.0, 4.0}) s.add(v);
  EXPECT_DOUBLE_EQ(s.median(), 3.0);
  EXPECT_DOUBLE_EQ(s.percentile(0), 1.0);
  EXPECT_DOUBLE_EQ(s.percentile(100), 5.0);
  EXPECT_DOUBLE_EQ(s.percentile(95), 4.8);
  EXPECT_DOUBLE_EQ(s.total(), 15.0);
  EXPECT_EQ(s.count(), 5u);
}

TEST(Stats, PercentileInterpolatesBetweenRanksOnAZeroToHundredScale) {
  // numpy.percentile([5, 1, 3, 2, 4], q) for q = 0, 25, 50, 90, 100: 1, 2, 3, 4.6, 5.
  const std::vector<double> v{5.0, 1.0, 3.0, 2.0, 4.0};
  EXPECT_DOUBLE_EQ(percentile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(percentile(v, 25.0), 2.0);
  EXPECT_DOUBLE_EQ(percentile(v, 90.0), 4.6);
  EXPECT_DOUBLE_EQ(percentile(v, 100.0), 5.0);
  EXPECT_DOUBLE_EQ(percentile(v, 150.0), 5.0);  // clamped
  EXPECT_DOUBLE_EQ(median(v), 3.0);
  EXPECT_DOUBLE_EQ(median({4.0, 1.0, 2.0, 3.0}), 2.5);  // the mean of the middle two
  EXPECT_DOUBLE_EQ(median({7.0}), 7.0);
  EXPECT_FLOAT_EQ(static_cast<float>(percentile(std::vector<float>{0.5f, 0.25f}, 50.0)), 0.375f);
  EXPECT_TRUE(std::isnan(median({})));
  EXPECT_TRUE(std::isnan(percentile(std::vector<float>{}, 90.0)));
}

TEST(Timing, MsSinceCountsMillisecondsOfTheSteadyClock) {
  const auto start = std::chrono::steady_clock::now() - std::chrono::milliseconds(250);
  const double ms = msSince(start);
  EXPECT_GE(ms, 250.0);
  EXPECT_LT(ms, 250.0 + 60'000.0);  // seconds at most, however loaded the machine
}

TEST(Format, StrfFormatsWhateverTheLengthAndFixedRounds) {
  EXPECT_EQ(strf("%-4s|%5.2f|%d", "ab", 3.14159, 42), "ab  | 3.14|42");
  EXPECT_EQ(strf("%s", ""), "");
  const std::string long_text(5000, 'x');  // longer than any fixed buffer a table line might use
  EXPECT_EQ(strf("<%s>", long_text.c_str()), "<" + long_text + ">");
  EXPECT_EQ(fixed(2.675, 1), "2.7");
  EXPECT_EQ(fixed(-0.04, 1), "-0.0");
  EXPECT_EQ(fixed(7, 0), "7");
}

TEST(AtomicFile, WritesCompletelyOrNotAtAll) {
  test::TempDir dir;
  const std::string path = (dir / "out.txt").string();
  writeFileAtomically(path, "hello");
  EXPECT_EQ(readFile(path), "hello");
  {
    AtomicFile f(path);
    std::ofstream(f.tempPath()) << "half";
    // no commit: simulates an error before the write finished
  }
  EXPECT_EQ(readFile(path), "hello");
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1u) << "temporary file left behind";
}

TEST(AtomicFile, MissingFolderIsIoErrorNamingIt) {
  try {
    writeFileAtomically("/nonexistent-dir/out.txt", "x");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir"), std::string::npos);
  }
  EXPECT_THROW(readFile("/nonexistent-dir/in.txt"), IoError);
}

TEST(Progress, LineShowsCountsAndIsSilentWhenDisabled) {
  Progress p("replay", 10, false);
  p.tick(5);
  EXPECT_NE(p.line().find("5/10"), std::string::npos) << p.line();
  EXPECT_NE(p.line().find("50%"), std::string::npos) << p.line();
  EXPECT_FALSE(p.enabled());
}

TEST(Intrinsics, ValidateNamesTheProblem) {
  Intrinsics k;
  EXPECT_EQ(k.validate(), "");
  k.fx = 0;
  EXPECT_NE(k.validate().find("fx"), std::string::npos);
  k = Intrinsics{};
  k.cy = std::nan("");
  EXPECT_NE(k.validate().find("NaN"), std::string::npos);
  k = Intrinsics{};
  const Eigen::Vector3d p = k.backProject(400, 300, 2.0);
  EXPECT_TRUE(k.project(p).isApprox(Eigen::Vector2d(400, 300), 1e-12));
}

}  // namespace
}  // namespace mapfuse
