#include "mapfuse/pipeline/pipeline.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/pipeline/builtins.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {
namespace fs = std::filesystem;

struct PlaneGrabberParams {
  int frames = 5;
  bool ground_truth = true;
  template <class V>
  void visit(V& v) {
    v.param("frames", frames, "", "Number of frames.");
    v.param("ground_truth", ground_truth, "", "Attach ground-truth poses.");
  }
  std::string validate() const { return frames >= 0 ? "" : "frames must be >= 0"; }
};

/// A camera sliding along x in front of a textured wall 2 m away.
class PlaneGrabber final : public Grabber {
 public:
  using Params = PlaneGrabberParams;
  explicit PlaneGrabber(Params p) : p_(p) {}

 protected:
  GrabResult doGrab() override {
    if (next_ >= p_.frames) return {};
    GrabResult r;
    r.status = GrabResult::Status::kOk;
    Frame& f = r.frame;
    f.intrinsics = Intrinsics{100, 100, 31.5, 23.5, 64, 48};
    f.depth = DepthImage(64, 48, 2.0f);
    f.color = ColorImage(64, 48);
    for (int v = 0; v < 48; ++v)
      for (int u = 0; u < 64; ++u) f.color.at(u, v, 0) = static_cast<std::uint8_t>(u * 4);
    f.sequence = next_;
    f.timestamp_s = next_ / 30.0;
    if (p_.ground_truth) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation().x() = 0.05 * next_;
      f.T_world_camera_gt = T;
    }
    ++next_;
    return r;
  }
  std::optional<std::size_t> doSize() const override { return p_.frames; }
  std::string doDescribe() const override { return "synthetic plane"; }

 private:
  Params p_;
  int next_ = 0;
};

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    registerBuiltins(registry);
    registry.of<Grabber>().add<PlaneGrabber>("test_plane", "Synthetic wall.");
  }
  Config config(const std::string& extra_robot_params = "", const std::string& tail = "") {
    return Config::fromString("robots:\n  - grabber: {type: test_plane, params: {" +
                                  extra_robot_params +
                                  "}}\nmapper: {type: voxel, params: {leaf_size_m: 0.05}}\n"
                                  "outputs: {snapshots: []}\n" +
                                  tail,
                              "p.yaml");
  }
  PluginRegistry registry;
  test::TempDir dir;
};

TEST_F(PipelineTest, ReplayWritesMapTrajectoryAndReport) {
  RunOptions o;
  o.out_dir = (dir / "out").string();
  o.progress = false;
  const RunSummary s = runPipeline(config(), registry, o);
  EXPECT_TRUE(fs::exists(dir / "out" / "map.ply"));
  EXPECT_EQ(s.report["frames_read"], 5);
  EXPECT_EQ(s.report["frames_skipped"], 0);
  EXPECT_GT(s.report["map"]["points"].get<int>(), 100);
  EXPECT_TRUE(s.report["timing_ms"].contains("voxel_insert"));
  const Trajectory t = io::readTumTrajectory((dir / "out" / "trajectory_robot1.txt").string());
  ASSERT_EQ(t.size(), 5u);
  EXPECT_NEAR(t[4].T_world_camera.translation().x(), 0.2, 1e-9);
  EXPECT_TRUE(fs::exists(dir / "out" / "report.json"));
}

TEST_F(PipelineTest, FramesWithoutPoseAreCountedAndNamedWhenNothingCanBeMapped) {
  RunOptions o;
  o.out_dir = (dir / "out").string();
  o.progress = false;
  try {
    runPipeline(config("ground_truth: false"), registry, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("5 no ground-truth pose"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "report.json"));
}

TEST_F(PipelineTest, EmptySequenceIsAClearError) {
  RunOptions o;
  o.out_dir = (dir / "out").string();
  o.progress = false;
  try {
    runPipeline(config("frames: 0"), registry, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("empty"), std::string::npos) << e.what();
  }
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST_F(PipelineTest, ShapeErrorsAreCaughtAtLoadTime) {
  EXPECT_NE(errorOf([&] {
              parsePipeline(config("", "mappr: {}\n"), registry);
            }).find("did you mean 'mapper'"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              parsePipeline(config("", "poses: magic\n"), registry);
            }).find("valid: ground_truth"),
            std::string::npos);
  const Config dup = Config::fromString(
      "robots: [{id: 2, grabber: {type: test_plane}}, {id: 2, grabber: {type: test_plane}}]\n"
      "mapper: {type: voxel}\n",
      "p.yaml");
  EXPECT_NE(errorOf([&] { parsePipeline(dup, registry); }).find("used twice"), std::string::npos);
  const Config views = Config::fromString(
      "robots: [{grabber: {type: test_plane}}]\nmapper: {type: voxel}\n"
      "outputs: {snapshots: [side]}\n",
      "p.yaml");
  EXPECT_NE(errorOf([&] { parsePipeline(views, registry); }).find("top, perspective"),
            std::string::npos);
  EXPECT_NE(
      errorOf([&] { validatePipeline(config("frames: -1"), registry); }).find("frames must be"),
      std::string::npos);
}

TEST_F(PipelineTest, UnwritableOutputFolderIsAnIoError) {
  RunOptions o;
  o.out_dir = "/proc/mapfuse-cannot-write-here";
  o.progress = false;
  EXPECT_THROW(runPipeline(config(), registry, o), IoError);
}

TEST(PipelineSpecRegression, MapWhereAScalarBelongsIsAConfigErrorWithItsPosition) {
  // Fuzz finding pipeline_yaml/bad-conversion-escapes: yaml-cpp's TypedBadConversion escaped.
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg = Config::fromString(
      "robots: [{grabber: {type: tum, params: {path: x}}}]\nposes: {type: ceres}\n"
      "mapper: {type: voxel}\n",
      "p.yaml");
  try {
    parsePipeline(cfg, registry);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("p.yaml:2:"), std::string::npos) << e.what();
  }
  const Config name = Config::fromString(
      "name: [a, b]\nrobots: [{grabber: {type: tum, params: {path: x}}}]\nmapper: {type: voxel}\n",
      "n.yaml");
  EXPECT_THROW(parsePipeline(name, registry), ConfigError);
}

}  // namespace
}  // namespace mapfuse

namespace mapfuse {
namespace {

TEST(OutputWriter, AFailingOutputIsListedWithItsReasonAndTheOthersAreStillWritten) {
  test::TempDir dir;
  OutputWriter out((dir / "out").string());
  EXPECT_TRUE(
      out.write("first", "a.txt", [](const std::string& p) { writeFileAtomically(p, "a"); }));
  EXPECT_FALSE(out.write("snapshot_top", "top.png",
                         [](const std::string&) { throw UnavailableError("no X display"); }));
  EXPECT_TRUE(
      out.write("last", "b.txt", [](const std::string& p) { writeFileAtomically(p, "b"); }));
  nlohmann::json report;
  out.writeReport(report);
  EXPECT_EQ(readFile((dir / "out" / "a.txt").string()), "a");
  EXPECT_EQ(readFile((dir / "out" / "b.txt").string()), "b");
  const nlohmann::json j = nlohmann::json::parse(readFile((dir / "out" / "report.json").string()));
  EXPECT_EQ(j["outputs_failed"]["snapshot_top"], "no X display");
  ASSERT_EQ(j["outputs"].size(), 3u);
  EXPECT_EQ(j["outputs"][2], (dir / "out" / "report.json").string());
  EXPECT_EQ(out.files().size(), 3u);
}

TEST_F(PipelineTest, AnOutputThatCannotBeWrittenDoesNotCostTheOthers) {
  // A folder where the trajectory file should go: that output fails, the map and the report
  // are still written and the report says which output failed and why.
  RunOptions o;
  o.out_dir = (dir / "out").string();
  o.progress = false;
  fs::create_directories(dir / "out" / "trajectory_robot1.txt" / "occupied");
  const RunSummary s = runPipeline(config(), registry, o);
  EXPECT_TRUE(fs::is_regular_file(dir / "out" / "map.ply"));
  const nlohmann::json j = nlohmann::json::parse(readFile((dir / "out" / "report.json").string()));
  ASSERT_TRUE(j["outputs_failed"].contains("trajectory_robot1")) << j["outputs_failed"].dump();
  EXPECT_NE(j["outputs_failed"]["trajectory_robot1"].get<std::string>().find("trajectory_robot1"),
            std::string::npos);
  for (const auto& f : s.outputs) EXPECT_EQ(f.find("trajectory_robot1"), std::string::npos) << f;
}

}  // namespace
}  // namespace mapfuse
