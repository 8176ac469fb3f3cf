// The bad-input matrix (docs/hardening.md): the real `mapfuse` program on inputs a user might
// hand it by mistake. Each case checks a clear message naming the problem, a non-zero exit
// ("mapfuse: error:", never "internal error" or a crash), and no partial output.
#include <sys/mount.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

std::string writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// Regular files below `dir` (temporary files of atomic writes included: they start with '.').
std::vector<std::string> filesIn(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path().filename().string());
  return out;
}

std::string frameName(int i, const char* kind) {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06d.%s", i, kind);
  return name;
}

/// A 7-Scenes folder of the kitchen's first `n` frames.
fs::path kitchenPrefix(const fs::path& kitchen, const fs::path& dir, int n) {
  fs::create_directories(dir);
  for (int i = 0; i < n; ++i)
    for (const char* kind : {"color.jpg", "depth.png", "pose.txt"})
      fs::copy_file(kitchen / frameName(i, kind), dir / frameName(i, kind));
  fs::copy_file(kitchen / "camera-intrinsics.txt", dir / "camera-intrinsics.txt");
  return dir;
}

std::string replay() {
  return (sourceDir() / "pipelines" / "replay_7scenes.yaml").string();
}

/// `mapfuse run replay_7scenes.yaml` on `seq`, no snapshots (no display needed), into `out`.
CliResult runReplay(const fs::path& seq, const fs::path& out, const std::string& extra = "") {
  return runMapfuse("run " + replay() + " --no-progress --set outputs.snapshots=[] --set " +
                    "robots.0.grabber.params.path=" + seq.string() + " --out " + out.string() +
                    " " + extra);
}

/// Exit codes of docs/cli.md: bad input data or files, and a bad configuration (pipeline,
/// parameter or command line).
constexpr int kBadInput = 1;
constexpr int kBadConfiguration = 5;

/// The failure every case expects: exit `code`, one "mapfuse: error:" line naming `what`, no
/// files.
void expectCleanFailure(const CliResult& r, const std::string& what, const fs::path& out,
                        int code = kBadInput) {
  EXPECT_EQ(r.exit_code, code) << r.output;
  EXPECT_NE(r.output.find("mapfuse: error:"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("internal error"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(what), std::string::npos) << "expected '" << what << "' in\n" << r.output;
  EXPECT_TRUE(filesIn(out).empty()) << "partial output in " << out;
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    kitchen_ = dataPath("7scenes-redkitchen");
    if (kitchen_.empty()) GTEST_SKIP() << "shared data '7scenes-redkitchen' not found";
  }
  fs::path kitchen_;
  TempDir dir_;
};

// --- missing and renamed files --------------------------------------------------------------

TEST_F(BadInput, RenamedDepthImageIsNamed) {
  // Regression: frames are listed by their depth images, so frame 1 vanished silently.
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 3);
  fs::rename(seq / frameName(1, "depth.png"), seq / "frame-000001.depth.PNG");
  expectCleanFailure(runReplay(seq, dir_ / "out"), "frame-000001.depth.png' does not exist",
                     dir_ / "out");
}

TEST_F(BadInput, RenamedColourImageIsNamed) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 3);
  fs::rename(seq / frameName(2, "color.jpg"), seq / "frame-000002.colour.jpg");
  expectCleanFailure(runReplay(seq, dir_ / "out"), "frame-000002.color.jpg' does not exist",
                     dir_ / "out");
}

TEST_F(BadInput, MissingDatasetFolderIsNamed) {
  expectCleanFailure(runReplay(dir_ / "no-such-folder", dir_ / "out"), "no-such-folder",
                     dir_ / "out");
}

TEST_F(BadInput, MissingPoseFileIsASkipCountedInTheReport) {
  // A replay needs each frame's pose; a frame without one is a per-frame failure (DESIGN §5):
  // skipped, counted with its reason, and the run goes on.
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 3);
  fs::remove(seq / frameName(1, "pose.txt"));
  const auto r = runReplay(seq, dir_ / "out");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto report = nlohmann::json::parse(readText(dir_ / "out" / "report.json"));
  EXPECT_EQ(report["frames_skipped"], 1) << report.dump(2);
  EXPECT_EQ(report["robots"][0]["frames_with_pose"], 2) << report.dump(2);
}

// --- corrupt and zero-byte images, depth of the wrong kind ----------------------------------

TEST_F(BadInput, ZeroByteImagesAreNamed) {
  for (const char* kind : {"color.jpg", "depth.png"}) {
    TempDir d;
    const fs::path seq = kitchenPrefix(kitchen_, d / "seq", 3);
    writeText(seq / frameName(1, kind), "");
    expectCleanFailure(runReplay(seq, d / "out"), frameName(1, kind) + "': file is empty (0 bytes)",
                       d / "out");
  }
}

TEST_F(BadInput, CorruptColourImageIsNamed) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 3);
  writeText(seq / frameName(2, "color.jpg"), "\xff\xd8\xff\xe0 not really a JPEG");
  expectCleanFailure(runReplay(seq, dir_ / "out"), frameName(2, "color.jpg"), dir_ / "out");
}

/// Writes `m` as PNG over frame 1's depth image and expects the run to name it and `what`.
void expectBadDepth(const fs::path& kitchen, const cv::Mat& m, const std::string& what) {
  TempDir d;
  const fs::path seq = kitchenPrefix(kitchen, d / "seq", 3);
  ASSERT_TRUE(cv::imwrite((seq / frameName(1, "depth.png")).string(), m));
  const auto r = runReplay(seq, d / "out");
  expectCleanFailure(r, frameName(1, "depth.png"), d / "out");
  EXPECT_NE(r.output.find(what), std::string::npos) << r.output;
}

TEST_F(BadInput, DepthOfTheWrongBitDepthOrSizeIsNamed) {
  const cv::Mat depth16 =
      cv::imread((kitchen_ / frameName(1, "depth.png")).string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth16.type(), CV_16UC1);
  cv::Mat depth8;
  depth16.convertTo(depth8, CV_8U, 1.0 / 16);
  expectBadDepth(kitchen_, depth8, "8-bit");
  cv::Mat rgb16;
  cv::merge(std::vector<cv::Mat>{depth16, depth16, depth16}, rgb16);
  expectBadDepth(kitchen_, rgb16, "channel");
  expectBadDepth(kitchen_, depth16(cv::Rect(0, 0, 320, 240)).clone(), "320x240");
}

// --- intrinsics ------------------------------------------------------------------------------

TEST_F(BadInput, ZeroOrNanIntrinsicsAreNamed) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 2);
  // In the dataset's camera file ...
  writeText(seq / "camera-intrinsics.txt", "0 0 320\n0 0 240\n0 0 1\n");
  expectCleanFailure(runReplay(seq, dir_ / "out"), "camera-intrinsics.txt: focal lengths",
                     dir_ / "out");
  writeText(seq / "camera-intrinsics.txt", "nan 0 320\n0 585 240\n0 0 1\n");
  expectCleanFailure(runReplay(seq, dir_ / "out"), "camera-intrinsics.txt:1: value is 'nan'",
                     dir_ / "out");
  // ... and as parameters.
  fs::remove(seq / "camera-intrinsics.txt");
  expectCleanFailure(runReplay(seq, dir_ / "out", "--set robots.0.grabber.params.fx=0"),
                     "focal lengths fx, fy must be > 0", dir_ / "out", kBadConfiguration);
  expectCleanFailure(runReplay(seq, dir_ / "out", "--set robots.0.grabber.params.cy=.nan"), "NaN",
                     dir_ / "out", kBadConfiguration);
}

// --- timestamps (TUM lists) ------------------------------------------------------------------

/// A TUM folder of three copies of the real TUM frame at 1.0, 1.1, 1.2 s; lists written by the
/// caller. "" when the data is absent.
fs::path tumFolder(const fs::path& dir) {
  const fs::path frames = dataPath("rgbd-single-frames/other_formats");
  if (frames.empty()) return {};
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  for (const char* t : {"1.0", "1.1", "1.2"}) {
    fs::copy_file(frames / "TUM_color.png", dir / "rgb" / (std::string(t) + ".png"));
    fs::copy_file(frames / "TUM_depth.png", dir / "depth" / (std::string(t) + ".png"));
  }
  return dir;
}

CliResult runTumReplay(const fs::path& seq, const fs::path& out) {
  return runMapfuse("run " + replay() +
                    " --no-progress --set outputs.snapshots=[] --set robots.0.grabber.type=tum "
                    "--set robots.0.grabber.params.path=" +
                    seq.string() + " --out " + out.string());
}

TEST_F(BadInput, TimestampsOutOfOrderAreSortedAndMatched) {
  // TUM lists are sorted by time by definition; lists written out of order are read as sorted
  // (as associate.py does), and every frame gets the pose of its own time.
  const fs::path seq = tumFolder(dir_ / "tum");
  if (seq.empty()) GTEST_SKIP() << "rgbd-single-frames not found";
  writeText(seq / "rgb.txt", "1.2 rgb/1.2.png\n1.0 rgb/1.0.png\n1.1 rgb/1.1.png\n");
  writeText(seq / "depth.txt", "1.1 depth/1.1.png\n1.0 depth/1.0.png\n1.2 depth/1.2.png\n");
  writeText(seq / "groundtruth.txt", "1.2 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n1.1 2 0 0 0 0 0 1\n");
  const auto r = runTumReplay(seq, dir_ / "out");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(readText(dir_ / "out" / "trajectory_robot1.txt"),
            "1 1 0 0 0 0 0 1\n1.1 2 0 0 0 0 0 1\n1.2 0 0 0 0 0 0 1\n");
}

TEST_F(BadInput, DuplicatedTimestampsAreNamed) {
  // Regression: a repeated depth time silently dropped a frame, a repeated ground-truth time
  // picked one of two poses.
  const fs::path seq = tumFolder(dir_ / "tum");
  if (seq.empty()) GTEST_SKIP() << "rgbd-single-frames not found";
  writeText(seq / "rgb.txt", "1.0 rgb/1.0.png\n1.1 rgb/1.1.png\n1.2 rgb/1.2.png\n");
  writeText(seq / "depth.txt", "1.0 depth/1.0.png\n1.0 depth/1.1.png\n1.2 depth/1.2.png\n");
  expectCleanFailure(runTumReplay(seq, dir_ / "out"), "depth.txt:2: timestamp 1.0 repeats line 1",
                     dir_ / "out");
  writeText(seq / "depth.txt", "1.0 depth/1.0.png\n1.1 depth/1.1.png\n1.2 depth/1.2.png\n");
  writeText(seq / "groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n1.2 2 0 0 0 0 0 1\n");
  expectCleanFailure(runTumReplay(seq, dir_ / "out"), "groundtruth.txt: timestamp 1 appears twice",
                     dir_ / "out");
}

// --- empty and one-frame sequences -----------------------------------------------------------

TEST_F(BadInput, EmptySequenceIsNamed) {
  fs::create_directories(dir_ / "empty");
  expectCleanFailure(runReplay(dir_ / "empty", dir_ / "out"), "holds no frame-XXXXXX.depth.png",
                     dir_ / "out");
  const fs::path seq = tumFolder(dir_ / "tum");
  if (seq.empty()) return;
  writeText(seq / "rgb.txt", "# no frames\n");
  writeText(seq / "depth.txt", "# no frames\n");
  expectCleanFailure(runTumReplay(seq, dir_ / "out"), "no colour/depth pairs", dir_ / "out");
}

TEST_F(BadInput, OneFrameSequenceRunsInReplayAndSlam) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 1);
  auto r = runReplay(seq, dir_ / "replay");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir_ / "replay" / "map.ply"));
  r = runMapfuse("run " + (sourceDir() / "pipelines" / "slam_7scenes.yaml").string() +
                 " --no-progress --set outputs.snapshots=[] --set robots.0.grabber.params.path=" +
                 seq.string() + " --out " + (dir_ / "slam").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto report = nlohmann::json::parse(readText(dir_ / "slam" / "report.json"));
  EXPECT_EQ(report["robots"][0]["frames_with_pose"], 1) << report.dump(2);
  EXPECT_EQ(readText(dir_ / "slam" / "trajectory_robot1.txt").substr(0, 16), "0 0 0 0 0 0 0 1\n");
}

// --- pose graphs -----------------------------------------------------------------------------

TEST_F(BadInput, DisconnectedPoseGraphIsNamed) {
  // Regression: nodes 3-4 have no edge to nodes 0-2; `optimize` placed them where the file
  // happened to put them and reported success.
  const std::string info = " 100 0 0 0 0 0 100 0 0 0 0 100 0 0 0 100 0 0 100 0 100\n";
  std::string g2o;
  for (int i = 0; i < 5; ++i)
    g2o += "VERTEX_SE3:QUAT " + std::to_string(i) + " " + std::to_string(i) + " 0 0 0 0 0 1\n";
  for (const char* e : {"0 1", "1 2", "3 4"})
    g2o += std::string("EDGE_SE3:QUAT ") + e + " 1 0 0 0 0 0 1" + info;
  const std::string in = writeText(dir_ / "parts.g2o", g2o);
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  expectCleanFailure(runMapfuse("optimize " + in + " -o " + (out / "opt.g2o").string()),
                     "2 disconnected parts (the second starts at node r1:3", out);
  const auto ok =
      runMapfuse("optimize " + in + " -o " + (out / "opt.g2o").string() + " --allow-disconnected");
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(out / "opt.g2o"));
}

// --- YAML and plugins ------------------------------------------------------------------------

TEST_F(BadInput, YamlOfWrongTypesIsNamed) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 1);
  const std::string grabber =
      "robots: [{grabber: {type: seven_scenes, params: {path: " + seq.string() + "}}}]\n";
  struct Case {
    std::string yaml, what;
  };
  const std::vector<Case> cases = {
      {"robots: kitchen\nmapper: {type: voxel}\n", "bad.yaml:1:9"},
      {grabber + "mapper: {type: voxel, params: {leaf_size_m: [1, 2]}}\n", "expects double"},
      {grabber + "mapper: {type: voxel}\noutputs: {snapshots: 3}\n", "bad.yaml:3"},
      {grabber + "mapper: {type: voxel}\nposes: 5\n", "bad.yaml:3"},
      {grabber + "mapper: voxel\n", "bad.yaml:2"},
      {"robots: [{grabber: {type: seven_scenes, params: {path: " + seq.string() +
           ", first: 1.5}}}]\nmapper: {type: voxel}\n",
       "expects int"},
      {grabber + "mapper: {type: voxel\n", "bad.yaml"},
  };
  for (const auto& c : cases) {
    const std::string yaml = writeText(dir_ / "bad.yaml", c.yaml);
    SCOPED_TRACE(c.yaml);
    expectCleanFailure(
        runMapfuse("run " + yaml + " --no-progress --out " + (dir_ / "out").string()), c.what,
        dir_ / "out", kBadConfiguration);
  }
}

TEST_F(BadInput, UnknownPluginsAreNamed) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 1);
  expectCleanFailure(runReplay(seq, dir_ / "out", "--set mapper.type=voxle"),
                     "unknown mapper type 'voxle'", dir_ / "out", kBadConfiguration);
  expectCleanFailure(runReplay(seq, dir_ / "out", "--set robots.0.grabber.type=kinect"),
                     "unknown grabber type 'kinect'", dir_ / "out", kBadConfiguration);
}

TEST_F(BadInput, PluginLibrariesThatAreMissingEmptyOrExportNothingAreNamed) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 1);
  expectCleanFailure(
      runReplay(seq, dir_ / "out", "--set plugins=[" + (dir_ / "libnone.so").string() + "]"),
      "libnone.so' does not exist", dir_ / "out", kBadConfiguration);
  writeText(dir_ / "libempty.so", "");
  expectCleanFailure(
      runReplay(seq, dir_ / "out", "--set plugins=[" + (dir_ / "libempty.so").string() + "]"),
      "cannot load plugin library", dir_ / "out", kBadConfiguration);
  // A real shared library without the registration function: the project's own core library.
  const fs::path core = binaryDir() / "lib" / "libmapfuse_core.so";
  ASSERT_TRUE(fs::exists(core)) << core;
  expectCleanFailure(runReplay(seq, dir_ / "out", "--set plugins=[" + core.string() + "]"),
                     "exports no mapfuse_register_plugins()", dir_ / "out", kBadConfiguration);
}

// --- output folders that cannot take the output ----------------------------------------------

TEST_F(BadInput, OutputFolderUnderARegularFileIsNamed) {
  // Running as root ignores permission bits, so an unwritable folder is one whose parent is a
  // regular file.
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 1);
  writeText(dir_ / "file", "x");
  const auto r = runReplay(seq, dir_ / "file" / "out");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cannot create output folder"), std::string::npos) << r.output;
  const auto g = runMapfuse("optimize " + dataPath("g2o/tinyGrid3D.g2o").string() + " -o " +
                            (dir_ / "file" / "out.g2o").string());
  EXPECT_EQ(g.exit_code, 1) << g.output;
  EXPECT_NE(g.output.find("out.g2o"), std::string::npos) << g.output;
}

TEST_F(BadInput, OutputOverADeviceOrPipeIsRefused) {
  // Regression: an atomic write renamed its temporary file over whatever the path was, so
  // `optimize -o /dev/full` as root replaced the device with a regular file. A pipe stands in
  // for the device here (replacing it would be harmless inside the temporary folder).
  const fs::path fifo = dir_ / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto r =
      runMapfuse("optimize " + dataPath("g2o/tinyGrid3D.g2o").string() + " -o " + fifo.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("is not a regular file"), std::string::npos) << r.output;
  struct stat st {};
  ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the pipe was replaced";
  EXPECT_EQ(filesIn(dir_.path()).size(), 0u);  // no temporary file left beside it
}

TEST_F(BadInput, StandardOutputOnAFullDeviceFails) {
  // Regression: `describe > /dev/full` exited 0. Stream output is checked once at exit.
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  // Not runMapfuse: its trailing 2>&1 would send the message to /dev/full too.
  TempDir dir;
  const std::string cmd = (binaryDir() / "bin" / "mapfuse").string() +
                          " describe voxel >/dev/full 2>" + (dir / "err.txt").string();
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 1);
  EXPECT_NE(readText(dir / "err.txt").find("cannot write to standard output"), std::string::npos)
      << readText(dir / "err.txt");
}

/// A 64 KiB tmpfs mounted for the test's lifetime (needs CAP_SYS_ADMIN; CI runs as root).
class TinyDisk {
 public:
  explicit TinyDisk(const fs::path& dir) : dir_(dir) {
    fs::create_directories(dir_);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, "size=64k") == 0;
  }
  ~TinyDisk() {
    if (mounted_) ::umount(dir_.c_str());
  }
  bool mounted() const { return mounted_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
};

TEST_F(BadInput, FullDiskLeavesNoPartialFile) {
  const fs::path seq = kitchenPrefix(kitchen_, dir_ / "seq", 3);
  TinyDisk disk(dir_ / "disk");
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (not root?)";
  // Regression: the map (~3 MB) does not fit into 64 KiB, but pcl::io ignored the failed write
  // and the cut file (64 KiB of it) became map.ply. Now the map's write fails and leaves no file;
  // the outputs that fit are still written whole (each output on its own, docs/pipelines.md),
  // report.json names the failed one, and the run exits 1.
  const auto r = runReplay(seq, dir_ / "disk" / "out");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("map.ply': only"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("disk full?"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not written: map"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("internal error"), std::string::npos) << r.output;
  for (const std::string& f : filesIn(dir_ / "disk")) {
    EXPECT_NE(f, "map.ply") << "a cut map on the full disk";
    EXPECT_NE(f.front(), '.') << "a temporary file left on the full disk: " << f;
  }
  const fs::path report = dir_ / "disk" / "out" / "report.json";
  if (fs::exists(report)) {
    const auto j = nlohmann::json::parse(std::ifstream(report));
    EXPECT_TRUE(j["outputs_failed"].contains("map")) << j["outputs_failed"].dump();
  }
}

}  // namespace
}  // namespace mapfuse::test
