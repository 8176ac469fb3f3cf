// Tests for the small utilities: timing statistics, atomic files, progress line, intrinsics.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/core/progress.hpp"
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
