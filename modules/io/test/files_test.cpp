// Round trips and bad inputs of the file writers: TUM trajectories, PLY / PCD clouds, exporters.
#include <algorithm>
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

/// LZF data that holds `raw` as literal runs only (what any LZF decoder reads back).
std::string lzfLiterals(const std::string& raw) {
  std::string out;
  for (std::size_t i = 0; i < raw.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, raw.size() - i);
    out += static_cast<char>(n - 1);
    out += raw.substr(i, n);
  }
  return out;
}

/// A binary_compressed PCD body: compressed size, uncompressed size, LZF data.
std::string compressedBody(const std::string& raw) {
  const std::string lzf = lzfLiterals(raw);
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(lzf.size()),
                                  static_cast<std::uint32_t>(raw.size())};
  return std::string(reinterpret_cast<const char*>(sizes), sizeof sizes) + lzf;
}

TEST(PointCloudIo, PcdHeaderLinesThatChangeTheLayoutAgainAreRefused) {
  // Fuzz finding point_cloud/pcd-read-heap-corruption: pcl::PCDReader::readHeader applies its
  // header lines in file order and never checks them against each other. POINTS sizes the data
  // by the point size of that moment, TYPE fixes each field's type from the SIZE of that moment,
  // and a later FIELDS, SIZE or COUNT line changes offsets and point size again. readBodyASCII
  // and the binary_compressed unpacking then write past the buffer (valgrind: invalid writes in
  // libpcl_io, 3 to 18000 bytes past a 6000-byte buffer for these inputs). Each such header is
  // refused before any point is read; 2000 points make the old overflow large enough to abort.
  test::TempDir tmp;
  const auto path = (tmp / "l.pcd").string();
  const std::size_t n = 2000;
  writePcd(randomCloud(n, false), path, PcdEncoding::kAscii);
  const std::string ascii = readFile(path);
  const std::string counts = "COUNT 1 1 1 1\n";
  // ASCII rows with three more values each, for a second FIELDS line of seven fields.
  std::string wider = replaced(ascii, "DATA ascii\n",
                               "FIELDS x y z rgb a b c\nSIZE 4 4 4 4 4 4 4\nTYPE F F F U F F F\n"
                               "COUNT 1 1 1 1 1 1 1\nDATA ascii\n");
  for (std::size_t at = wider.find("DATA ascii\n") + 11; at < wider.size();) {
    const std::size_t end = wider.find('\n', at);
    wider.insert(end, " 0 0 0");
    at = end + 7;
  }
  // binary_compressed whose TYPE F F F U was fixed at SIZE 4 and whose point then shrank to
  // 4 x 1 byte: the body agrees with the 4-byte point, PCL unpacked 16-byte points into it.
  const std::string header = ascii.substr(0, ascii.find("DATA ascii\n"));
  const std::string compressed = replaced(header, counts, counts + "SIZE 1 1 1 1\n") +
                                 "DATA binary_compressed\n" +
                                 compressedBody(std::string(4 * n, '\0'));
  const std::pair<std::string, std::string> cases[] = {
      {replaced(ascii, counts, counts + "SIZE 1 1 1 1\n"), "a second SIZE line"},
      {wider, "a second FIELDS line"},
      {compressed, "a second SIZE line"},
      {replaced(ascii, counts, counts + "COUNT 2 2 2 2\n"), "a second COUNT line"},
  };
  for (const auto& [text, why] : cases) {
    writeText(path, text);
    const std::string msg = ioErrorOf([&] { readPointCloud(path); });
    EXPECT_NE(msg.find("cannot read PCD '" + path + "': header line "), std::string::npos) << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << msg;
  }
  writeText(path, ascii);
  EXPECT_EQ(readPointCloud(path).size(), n);
}

TEST(PointCloudIo, PcdLayoutsOtherThanPclsOwnAreReadInEveryEncoding) {
  // The reader is ours (not pcl::PCDReader), so the layouts PCL itself does not write are
  // checked here: double coordinates, `_` padding, rgba, integer fields with several values,
  // an organised cloud; the same points as ASCII, binary and binary_compressed.
  test::TempDir tmp;
  const auto path = (tmp / "o.pcd").string();
  const std::string header =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z _ rgba label normal_x normal_y normal_z\n"
      "SIZE 8 8 4 4 4 2 4 4 4\nTYPE F F F U U I F F F\nCOUNT 1 1 1 1 1 3 1 1 1\n"
      "WIDTH 3\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 6\n";
  struct P {
    double x, y;
    float z;
    std::uint32_t pad, rgba;
    std::int16_t label[3];
    float n[3];
  };
  std::vector<P> points;
  std::string ascii;
  for (int i = 0; i < 6; ++i) {
    P p{0.125 * i,
        -2.5 + i,
        1e-3f * static_cast<float>(i),
        7,
        0xff000000u | (10u * i) << 16 | (20u * i) << 8 | (30u * i),
        {-1, 0, static_cast<std::int16_t>(i)},
        {0.f, 1.f, 0.f}};
    points.push_back(p);
    ascii += std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + " 7 " +
             std::to_string(p.rgba) + " -1 0 " + std::to_string(i) + " 0 1 0\n";
  }
  std::string binary, columns;
  const auto put = [](std::string& s, const auto& v) {
    s.append(reinterpret_cast<const char*>(&v), sizeof v);
  };
  for (const P& p : points) {
    put(binary, p.x), put(binary, p.y), put(binary, p.z), put(binary, p.pad), put(binary, p.rgba);
    for (auto l : p.label) put(binary, l);
    for (auto v : p.n) put(binary, v);
  }
  for (const P& p : points) put(columns, p.x);  // binary_compressed: one field after the other
  for (const P& p : points) put(columns, p.y);
  for (const P& p : points) put(columns, p.z);
  for (const P& p : points) put(columns, p.pad);
  for (const P& p : points) put(columns, p.rgba);
  for (const P& p : points)
    for (auto l : p.label) put(columns, l);
  for (int k = 0; k < 3; ++k)
    for (const P& p : points) put(columns, p.n[k]);
  for (const std::string& file :
       {header + "DATA ascii\n" + ascii, header + "DATA binary\n" + binary,
        header + "DATA binary_compressed\n" + compressedBody(columns)}) {
    writeText(path, file);
    const PointCloudRGB c = readPointCloud(path);
    ASSERT_EQ(c.size(), 6u);
    ASSERT_EQ(c.normals.size(), 6u);
    for (std::size_t i = 0; i < 6; ++i) {
      EXPECT_NEAR(c.points[i].x(), points[i].x, 1e-6);
      EXPECT_NEAR(c.points[i].y(), points[i].y, 1e-6);
      EXPECT_NEAR(c.points[i].z(), points[i].z, 1e-6);
      const std::array<std::uint8_t, 3> rgb = {static_cast<std::uint8_t>(10 * i),
                                               static_cast<std::uint8_t>(20 * i),
                                               static_cast<std::uint8_t>(30 * i)};
      EXPECT_EQ(c.colors[i], rgb);
      EXPECT_EQ(c.normals[i], Eigen::Vector3f(0.f, 1.f, 0.f));
    }
  }
  // Headers and bodies that do not describe points, each named.
  const std::pair<std::string, std::string> bad[] = {
      {replaced(header, "SIZE 8 8 4", "SIZE 8 8 2") + "DATA binary\n" + binary,
       "field 'z' is TYPE F of SIZE 2"},
      {replaced(header, "WIDTH 3", "WIDTH 4") + "DATA binary\n" + binary,
       "WIDTH 4 x HEIGHT 2 is not POINTS 6"},
      {replaced(header, "FIELDS x y z _ rgba", "FIELDS x y x _ rgba") + "DATA binary\n" + binary,
       "field 'x' is given twice"},
      {replaced(header, "VERSION 0.7\n", "VERSION 0.7\nORIGIN 0 0 0\n") + "DATA binary\n" + binary,
       "header line 3: unknown keyword 'ORIGIN'"},
      {header + "DATA ascii\n" + replaced(ascii, " 0 1 0\n", " 0 1\n"),
       "line 12: 10 values, expected 11"},
      {header + "DATA ascii\n" + replaced(ascii, " -1 0 ", " -1 0.5 "),
       "'0.5' is not a value of field 'label'"},
      {header + "DATA ascii\n" + replaced(ascii, " -1 0 ", " -1 40000 "),
       "'40000' is not a value of field 'label'"},
      {header + "DATA ascii\n" + ascii.substr(0, ascii.rfind('\n', ascii.size() - 2) + 1),
       "the file ends after 5 of 6 points"},
      {header + "DATA binary_compressed\n" + compressedBody(columns).substr(0, 40),
       "compressed bytes, more than the"},
  };
  for (const auto& [file, why] : bad) {
    writeText(path, file);
    const std::string msg = ioErrorOf([&] { readPointCloud(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << msg;
  }
  // LZF whose back reference points before the start of the output.
  std::string lzf = compressedBody(columns);
  lzf[8] = static_cast<char>(0x20);  // first control byte: a 3-byte reference 1 byte back
  writeText(path, header + "DATA binary_compressed\n" + lzf);
  EXPECT_NE(ioErrorOf([&] { readPointCloud(path); }).find("compressed data is corrupt"),
            std::string::npos);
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
  // Fuzz finding point_cloud/ply-indented-obj-info: PCL's PLY parser finds the keyword of
  // " obj_info ..." past the leading space, but PCL's obj_info callback splits the raw line and
  // asserts that its first word is obj_info (an abort).
  writeText(path, replaced(good, "obj_info num_cols 10\n", " obj_info num_cols 10\n"));
  msg = ioErrorOf([&] { readPointCloud(path); });
  EXPECT_NE(msg.find("starts with white space"), std::string::npos) << msg;
  writeText(path, good);
  EXPECT_EQ(readPointCloud(path).size(), 10u);
}

}  // namespace
}  // namespace mapfuse::io
