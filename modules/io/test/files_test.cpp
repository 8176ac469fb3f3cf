// Round trips and bad inputs of the file writers: TUM trajectories, PLY / PCD clouds, exporters.
#include <cstring>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/test/support.hpp"
#include "test_helpers.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;
using testing::ioErrorOf;
using testing::writeText;

std::size_t filesIn(const fs::path& dir) {
  return static_cast<std::size_t>(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

Trajectory randomTrajectory(int n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = expSO3({u(rng), u(rng), u(rng)});
    T.translation() = Eigen::Vector3d{u(rng), u(rng), u(rng)} * 5.0;
    t.push_back({1305031102.175304 + i / 30.0, T});
  }
  return t;
}

TEST(TumTrajectory, RoundTripIsExactToDoublePrecision) {
  test::TempDir tmp;
  const auto traj = randomTrajectory(50);
  const auto path = (tmp / "traj.txt").string();
  writeTumTrajectory(traj, path, "estimated by mapfuse\nrobot 1");
  const auto back = readTumTrajectory(path);
  ASSERT_EQ(back.size(), traj.size());
  for (std::size_t i = 0; i < traj.size(); ++i) {
    EXPECT_EQ(back[i].timestamp_s, traj[i].timestamp_s);
    EXPECT_TRUE(back[i].T_world_camera.isApprox(traj[i].T_world_camera, 1e-12));
  }
  EXPECT_EQ(filesIn(tmp.path()), 1u);
  const std::string text = readFile(path);
  EXPECT_EQ(text.rfind("# estimated by mapfuse\n# robot 1\n", 0), 0u);
}

TEST(TumTrajectory, MalformedLinesNameFileAndLine) {
  test::TempDir tmp;
  const std::string ok = "# header\n1.0 0 0 0 0 0 0 1\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {ok + "2.0 0 0 0 0 0 1\n", ":3: has 7 values, expected 8"},
      {ok + "2.0 0 0 x 0 0 0 1\n", ":3: tz is 'x'"},
      {ok + "2.0 0 0 0 0 0 0 0\n", ":3: quaternion has norm 0"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto path = (tmp / ("bad" + std::to_string(i) + ".txt")).string();
    writeText(path, cases[i].first);
    const auto msg = ioErrorOf([&] { readTumTrajectory(path); });
    EXPECT_NE(msg.find(path + cases[i].second), std::string::npos) << msg;
  }
  EXPECT_NE(ioErrorOf([&] { readTumTrajectory((tmp / "none.txt").string()); }).find("none.txt"),
            std::string::npos);
}

TEST(TumTrajectory, InvalidPoseIsNotWrittenAndOldFileSurvives) {
  test::TempDir tmp;
  const auto path = (tmp / "traj.txt").string();
  writeTumTrajectory(randomTrajectory(3), path);
  const std::string before = readFile(path);
  Trajectory bad = randomTrajectory(3);
  bad[1].T_world_camera.translation().x() = std::nan("");
  EXPECT_THROW(writeTumTrajectory(bad, path), InputError);
  EXPECT_EQ(readFile(path), before);
  EXPECT_EQ(filesIn(tmp.path()), 1u);
}

PointCloudRGB randomCloud(std::size_t n, bool normals) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-3.f, 3.f);
  std::uniform_int_distribution<int> c(0, 255);
  PointCloudRGB cloud;
  for (std::size_t i = 0; i < n; ++i) {
    cloud.points.push_back(Eigen::Vector3f{u(rng), u(rng), u(rng)});
    cloud.colors.push_back({static_cast<std::uint8_t>(c(rng)), static_cast<std::uint8_t>(c(rng)),
                            static_cast<std::uint8_t>(c(rng))});
    if (normals) cloud.normals.push_back(Eigen::Vector3f{u(rng), u(rng), u(rng)}.normalized());
  }
  return cloud;
}

void expectSameCloud(const PointCloudRGB& a, const PointCloudRGB& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(b.colors.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_TRUE(a.points[i].isApprox(b.points[i], tol)) << i;
    ASSERT_EQ(a.colors[i], b.colors[i]) << i;
  }
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (std::size_t i = 0; i < a.normals.size(); ++i)
    ASSERT_TRUE(a.normals[i].isApprox(b.normals[i], tol)) << i;
}

struct CloudCase {
  const char* type;       // exporter type
  const char* params;     // YAML params
  const char* extension;  // of the file
  bool normals;
};

class CloudRoundTrip : public ::testing::TestWithParam<CloudCase> {};

TEST_P(CloudRoundTrip, ExporterWritesWhatReadPointCloudReads) {
  const auto c = GetParam();
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg =
      Config::fromString(std::string("{type: ") + c.type + ", params: " + c.params + "}");
  auto exporter = registry.of<Exporter>().create(cfg, parseStageSpec(cfg, cfg.root(), "exporter"));
  EXPECT_EQ(exporter->extension(), std::string(".") + c.type);
  test::TempDir tmp;
  const auto cloud = randomCloud(1000, c.normals);
  const auto path = (tmp / (std::string("map") + c.extension)).string();
  exporter->write(cloud, path);
  EXPECT_EQ(filesIn(tmp.path()), 1u);  // no temporary file left behind
  expectSameCloud(cloud, readPointCloud(path), 1e-5f);
}

INSTANTIATE_TEST_SUITE_P(Formats, CloudRoundTrip,
                         ::testing::Values(CloudCase{"ply", "{binary: true}", ".ply", false},
                                           CloudCase{"ply", "{binary: false}", ".ply", false},
                                           CloudCase{"ply", "{}", ".PLY", true},
                                           CloudCase{"pcd", "{}", ".pcd", false},
                                           CloudCase{"pcd", "{binary: false}", ".pcd", false},
                                           CloudCase{"pcd", "{compressed: true}", ".pcd", true}));

TEST(PointCloudIo, BinaryPlyIsAColouredVertexList) {
  test::TempDir tmp;
  const auto path = (tmp / "m.ply").string();
  writePly(randomCloud(10, false), path);
  const std::string text = readFile(path);
  EXPECT_NE(text.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(text.find("element vertex 10"), std::string::npos);
  EXPECT_NE(text.find("property uchar red"), std::string::npos);
}

TEST(PointCloudIo, BadInputsNameTheFileAndLeaveNothing) {
  test::TempDir tmp;
  const auto empty = (tmp / "empty.ply").string();
  writeText(empty, "");
  EXPECT_NE(ioErrorOf([&] { readPointCloud(empty); }).find(empty + "': file is empty"),
            std::string::npos);
  const auto garbage = (tmp / "garbage.pcd").string();
  writeText(garbage, "not a point cloud\n\x01\x02");
  EXPECT_NE(ioErrorOf([&] { readPointCloud(garbage); }).find(garbage), std::string::npos);
  const auto truncated = (tmp / "trunc.ply").string();
  writePly(randomCloud(100, false), truncated);
  const std::string full = readFile(truncated);
  writeText(truncated, full.substr(0, full.size() / 2));
  EXPECT_NE(ioErrorOf([&] { readPointCloud(truncated); }).find(truncated), std::string::npos);
  EXPECT_NE(ioErrorOf([&] { readPointCloud((tmp / "x.xyz").string()); }).find("unknown extension"),
            std::string::npos);

  const std::size_t before = filesIn(tmp.path());
  EXPECT_THROW(writePly(PointCloudRGB{}, (tmp / "none.ply").string()), InputError);
  EXPECT_THROW(writePcd(randomCloud(5, false), (tmp / "no/such/dir.pcd").string()), IoError);
  EXPECT_EQ(filesIn(tmp.path()), before);
}

/// `text` with its first `from` replaced by `to`.
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(PointCloudIo, PcdHeaderSizesAreCheckedBeforePclReadsTheHeader) {
  // Fuzz finding point_cloud/pcd-size-overflow: pcl::PCDReader::readHeader itself allocates
  // WIDTH x HEIGHT points of the size the SIZE and COUNT lines give; a SIZE of 48888888888 (int
  // overflow) made it ask for 756 GB. Sizes a PCD cannot have, and point data more than the file
  // could hold in any encoding, are refused before PCL sees the header.
  test::TempDir tmp;
  const auto path = (tmp / "h.pcd").string();
  writePcd(randomCloud(100, false), path, PcdEncoding::kAscii);
  const std::string good = readFile(path);
  const std::pair<std::string, std::string> cases[] = {
      {replaced(good, "SIZE 4 4 4 4\n", "SIZE 4 48888888888 4 4\n"), "SIZE value '48888888888'"},
      {replaced(good, "SIZE 4 4 4 4\n", "SIZE 4 3 4 4\n"), "SIZE value '3'"},
      {replaced(good, "COUNT 1 1 1 1\n", "COUNT 1 1 1 200000000\n"), "bytes of point data"},
      {replaced(good, "COUNT 1 1 1 1\n", "COUNT 1 -1 1 1\n"), "COUNT value '-1'"},
  };
  for (const auto& [text, why] : cases) {
    writeText(path, text);
    const std::string msg = ioErrorOf([&] { readPointCloud(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << msg;
  }
  writeText(path, good);
  EXPECT_EQ(readPointCloud(path).size(), 100u);
}

TEST(PointCloudIo, PcdSizesTheFileCannotHoldAreRefusedBeforePclAllocates) {
  // Fuzz finding point_cloud/pcd-compressed-4gb: pcl::PCDReader allocated the uncompressed size a
  // binary_compressed body announced (4 GB) before decompressing. The sizes here are small
  // enough for PCL to allocate them harmlessly when the check is missing.
  test::TempDir tmp;
  const auto path = (tmp / "c.pcd").string();
  writePcd(randomCloud(100, false), path, PcdEncoding::kBinaryCompressed);
  const std::string good = readFile(path);
  const std::string data = "DATA binary_compressed\n";
  const std::size_t body = good.find(data) + data.size();
  ASSERT_LT(body + 8, good.size());
  const auto withSizes = [&](std::string text, std::uint32_t compressed,
                             std::uint32_t uncompressed) {
    std::memcpy(&text[body], &compressed, 4);
    std::memcpy(&text[body + 4], &uncompressed, 4);
    return text;
  };
  std::uint32_t compressed = 0;
  std::memcpy(&compressed, &good[body], 4);
  const std::uint32_t point_step = 16;  // x y z rgb
  const std::pair<std::string, std::string> cases[] = {
      // The body claims 64 MB uncompressed where the header says 100 points.
      {withSizes(good, compressed, 64u << 20), "claims 67108864 uncompressed bytes"},
      // The header agrees (4 Mi points), but a few hundred compressed bytes cannot hold 64 MB.
      {replaced(replaced(withSizes(good, compressed, 64u << 20), "WIDTH 100\n", "WIDTH 4194304\n"),
                "POINTS 100\n", "POINTS 4194304\n"),
       "more bytes of point data than a file of"},  // refused from the header text already
      // More compressed bytes than the file has.
      {withSizes(good, 1u << 30, 100 * point_step), "compressed bytes, more than the"},
  };
  for (const auto& [text, why] : cases) {
    writeText(path, text);
    const std::string msg = ioErrorOf([&] { readPointCloud(path); });
    EXPECT_NE(msg.find(path + "': the header announces"), std::string::npos) << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << msg;
  }
  // An ASCII or binary header announcing far more points than the file holds.
  for (const auto encoding : {PcdEncoding::kAscii, PcdEncoding::kBinary}) {
    writePcd(randomCloud(100, false), path, encoding);
    writeText(path, replaced(replaced(readFile(path), "WIDTH 100\n", "WIDTH 4000000\n"),
                             "POINTS 100\n", "POINTS 4000000\n"));
    const std::string msg = ioErrorOf([&] { readPointCloud(path); });
    EXPECT_NE(msg.find(path + "': the header announces 4000000 points"), std::string::npos) << msg;
  }
  writeText(path, good);
  EXPECT_EQ(readPointCloud(path).size(), 100u);
}

TEST(PointCloudIo, GarbledPlyHeaderLineIsRefusedBeforePclParses) {
  // Fuzz finding point_cloud/ply-garbled-header: pcl::PLYReader skipped a header line it could
  // not parse ("property uchar red" with a control byte in it), then wrote the colour of the
  // first vertex out of range and aborted on an assertion.
  test::TempDir tmp;
  const auto path = (tmp / "g.ply").string();
  writePly(randomCloud(10, false), path, /*binary=*/false);
  const std::string good = readFile(path);
  writeText(path, replaced(good, "property uchar red\n", "p\x08roperty uchar red\n"));
  std::string msg = ioErrorOf([&] { readPointCloud(path); });
  EXPECT_NE(msg.find("cannot read PLY '" + path + "': header line "), std::string::npos) << msg;
  EXPECT_NE(msg.find("not ASCII text"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("cannot read PLY", 1), std::string::npos) << "named once: " << msg;
  writeText(path, replaced(good, "property float y\n", "propPOINTS erty float y\n"));
  msg = ioErrorOf([&] { readPointCloud(path); });
  EXPECT_NE(msg.find("unknown keyword 'propPOINTS'"), std::string::npos) << msg;
  // Fuzz finding point_cloud/ply-organized-size-mismatch: PCL sized the cloud by num_cols x
  // num_rows (352 x 1) and wrote 704 vertices into it (out of range, assertion).
  ASSERT_NE(good.find("obj_info num_cols 10\n"), std::string::npos);
  writeText(path, replaced(good, "obj_info num_cols 10\n", "obj_info num_cols 5\n"));
  msg = ioErrorOf([&] { readPointCloud(path); });
  EXPECT_NE(msg.find("num_cols '5' x num_rows '1' does not match the 10 vertices"),
            std::string::npos)
      << msg;
  writeText(path, good);
  EXPECT_EQ(readPointCloud(path).size(), 10u);
}

}  // namespace
}  // namespace mapfuse::io
