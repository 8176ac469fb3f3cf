// End-to-end tests of the `mapfuse` program: describe, validate, run, and clear failures.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

std::string pipelinePath(const std::string& name) {
  return (sourceDir() / "pipelines" / name).string();
}

std::string writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

/// Files in a folder (recursively), to check that a failed run left nothing behind.
std::size_t fileCount(const fs::path& dir) {
  if (!fs::exists(dir)) return 0;
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

// A crash in the field (an agent died of SIGSEGV in a distributed run, with nothing in its log
// to say where) must leave the call stack in the log, and still end the process as the signal
// would (status 128 + 11 for the shell, a core file where enabled).
TEST(Cli, AFatalSignalPrintsTheCallStackAndEndsTheProcessAsBefore) {
  TempDir dir;
  const fs::path store = dir.path() / "store";
  const std::string cmd = "cd '" + dir.path().string() + "' && { '" +
                          (binaryDir() / "bin" / "mapfuse").string() +
                          "' serve --insecure --listen 127.0.0.1:0 --store '" + store.string() +
                          "' --robots 1 >out.txt 2>err.txt & pid=$!; for i in $(seq 1 600); do "
                          "[ -e '" +
                          store.string() +
                          "' ] && break; sleep 0.05; done; "
                          "kill -SEGV $pid; wait $pid; echo $?; }";
  const CliResult r = [&] {
    CliResult out;
    FILE* pipe = popen(cmd.c_str(), "r");
    char buf[256];
    while (pipe != nullptr && fgets(buf, sizeof buf, pipe) != nullptr) out.output += buf;
    if (pipe != nullptr) pclose(pipe);
    return out;
  }();
  EXPECT_EQ(r.output, "139\n") << "the shell's status of a process killed by SIGSEGV";
  std::ifstream in(dir.path() / "err.txt");
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(err.find("mapfuse: fatal signal SEGV (Segmentation fault); call stack:"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("mapfuse("), std::string::npos) << "frames of the program\n" << err;
}

TEST(Cli, VersionAndHelp) {
  EXPECT_EQ(runMapfuse("--version").exit_code, 0);
  const auto help = runMapfuse("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("run"), std::string::npos);
  EXPECT_NE(runMapfuse("run --help").output.find("--set"), std::string::npos);
}

TEST(Cli, DescribeListsStageTypesWithParameters) {
  const auto r = runMapfuse("describe");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* type : {"seven_scenes", "tum", "redwood", "voxel", "ply", "pcd"})
    EXPECT_NE(r.output.find(std::string("  ") + type + " - "), std::string::npos) << type;
  EXPECT_NE(r.output.find("leaf_size_m"), std::string::npos);
  const auto one = runMapfuse("describe voxel");
  EXPECT_EQ(one.exit_code, 0);
  EXPECT_EQ(one.output.find("seven_scenes"), std::string::npos);
  EXPECT_NE(runMapfuse("describe no_such_type").exit_code, 0);
}

/// A one-frame TUM RGB-D folder from the real TUM frame in the shared data ("" when absent).
std::string makeTumFolder(const fs::path& dir) {
  const fs::path frames = dataPath("rgbd-single-frames/other_formats");
  if (frames.empty()) return "";
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  fs::copy_file(frames / "TUM_color.png", dir / "rgb" / "1.000000.png");
  fs::copy_file(frames / "TUM_depth.png", dir / "depth" / "1.000000.png");
  writeText(dir / "rgb.txt", "# color images\n1.000000 rgb/1.000000.png\n");
  writeText(dir / "depth.txt", "# depth maps\n1.000000 depth/1.000000.png\n");
  return dir.string();
}

TEST(Cli, ShippedPipelinesValidate) {
  TempDir dir;
  const std::string tum = makeTumFolder(dir / "tum");  // for pipelines/slam_tum.yaml
  for (const auto& e : fs::directory_iterator(sourceDir() / "pipelines")) {
    if (e.path().extension() != ".yaml") continue;
    // Bag pipelines need a recording: bag_test.cpp writes one and validates them.
    if (e.path().stem().string().find("_bag") != std::string::npos) continue;
    const auto r = runMapfuse("validate " + e.path().string() +
                              (e.path().stem().string().find("tum") == std::string::npos
                                   ? ""
                                   : " --set robots.0.grabber.params.path=" + tum));
    EXPECT_EQ(r.exit_code, 0) << e.path() << "\n" << r.output;
  }
}

TEST(Cli, MisspeltKeyFailsWithLineAndColumn) {
  TempDir dir;
  const std::string yaml = writeText(dir / "bad.yaml",
                                     "robots:\n"
                                     "  - grabber:\n"
                                     "      type: seven_scenes\n"
                                     "      params: {path: /tmp, strid: 2}\n"
                                     "mapper: {type: voxel}\n");
  const auto r = runMapfuse("validate " + yaml);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.yaml:4:28"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("did you mean 'stride'"), std::string::npos) << r.output;
}

TEST(Cli, WrongTypeAndUnknownStageAreClear) {
  TempDir dir;
  const std::string wrong_type =
      writeText(dir / "wrong.yaml",
                "robots: [{grabber: {type: seven_scenes, params: {path: /tmp}}}]\n"
                "mapper: {type: voxel, params: {leaf_size_m: fine}}\n");
  auto r = runMapfuse("run " + wrong_type + " --out " + (dir / "out").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("wrong.yaml:2:45"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("expects double"), std::string::npos) << r.output;
  EXPECT_EQ(fileCount(dir / "out"), 0u);

  const std::string unknown = writeText(
      dir / "unknown.yaml",
      "robots: [{grabber: {type: seven_scenes, params: {path: /tmp}}}]\nmapper: {type: voxle}\n");
  r = runMapfuse("validate " + unknown);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("did you mean 'voxel'"), std::string::npos) << r.output;
}

TEST(Cli, MissingDatasetFolderIsNamed) {
  TempDir dir;
  const auto r = runMapfuse("run " + pipelinePath("replay_7scenes.yaml") +
                            " --set robots.0.grabber.params.path=/nonexistent/kitchen --out " +
                            (dir / "out").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("/nonexistent/kitchen"), std::string::npos) << r.output;
  EXPECT_EQ(fileCount(dir / "out"), 0u);
}

TEST(Cli, CorruptDepthPngStopsTheRunWithoutPartialOutputs) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path seq = dir / "seq";
  fs::create_directories(seq);
  for (int i = 0; i < 3; ++i) {
    char name[64];
    for (const char* kind : {"color.jpg", "depth.png", "pose.txt"}) {
      std::snprintf(name, sizeof(name), "frame-%06d.%s", i, kind);
      fs::copy_file(kitchen / name, seq / name);
    }
  }
  fs::copy_file(kitchen / "camera-intrinsics.txt", seq / "camera-intrinsics.txt");
  writeText(seq / "frame-000002.depth.png", "\x89PNG\r\n garbage");
  const auto r = runMapfuse("run " + pipelinePath("replay_7scenes.yaml") +
                            " --set robots.0.grabber.params.path=" + seq.string() + " --out " +
                            (dir / "out").string() + " --set outputs.snapshots=[]");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("frame-000002.depth.png"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "map.ply"));
  EXPECT_EQ(fileCount(dir / "out"), 0u);
}

TEST(Cli, ReplayOfAKitchenPrefixWritesEveryOutput) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path out = dir / "out";
  const bool have_display = std::getenv("DISPLAY") != nullptr;
  const auto r = runMapfuse("run " + pipelinePath("replay_7scenes.yaml") +
                            " --set robots.0.grabber.params.last=59 --out " + out.string() +
                            (have_display ? "" : " --set outputs.snapshots=[]"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"map.ply", "trajectory_robot1.txt", "report.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  if (have_display) {
    EXPECT_TRUE(fs::exists(out / "top.png"));
    EXPECT_TRUE(fs::exists(out / "perspective.png"));
  }
  // Binary coloured PLY.
  std::ifstream ply(out / "map.ply", std::ios::binary);
  std::string header((std::istreambuf_iterator<char>(ply)), {});
  header = header.substr(0, header.find("end_header"));
  EXPECT_NE(header.find("format binary_little_endian"), std::string::npos) << header;
  EXPECT_NE(header.find("property uchar red"), std::string::npos) << header;

  std::ifstream report_file(out / "report.json");
  const auto report = nlohmann::json::parse(report_file);
  EXPECT_EQ(report["frames_read"], 60);
  EXPECT_EQ(report["frames_skipped"], 0);
  EXPECT_GT(report["map"]["points"].get<int>(), 50000);
  for (const char* stage : {"depth_decode", "cloud_creation", "voxel_insert"})
    EXPECT_TRUE(report["timing_ms"].contains(stage)) << stage << "\n" << report.dump(2);
  EXPECT_GT(report["memory"]["peak_rss_bytes"].get<double>(), 0);

  // The written trajectory is the dataset's poses: ATE 0 against a ground truth built here from
  // the .pose.txt files.
  std::ofstream gt(dir / "gt.txt");
  gt.precision(17);
  for (int i = 0; i < 60; ++i) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.pose.txt", i);
    std::ifstream in(kitchen / name);
    Eigen::Matrix4d M;
    for (int k = 0; k < 16; ++k) in >> M(k / 4, k % 4);
    const Eigen::Quaterniond q(Eigen::Matrix3d(M.block<3, 3>(0, 0)));
    gt << i / 30.0 << " " << M(0, 3) << " " << M(1, 3) << " " << M(2, 3) << " " << q.x() << " "
       << q.y() << " " << q.z() << " " << q.w() << "\n";
  }
  gt.close();
  const auto ate = runMapfuse("eval ate --gt " + (dir / "gt.txt").string() + " --est " +
                              (out / "trajectory_robot1.txt").string() + " --json -");
  ASSERT_EQ(ate.exit_code, 0) << ate.output;
  const auto j = nlohmann::json::parse(ate.output.substr(ate.output.find('{')));
  EXPECT_EQ(j["matched"], 60);
  EXPECT_LT(j["translation_m"]["rmse"].get<double>(), 1e-6) << ate.output;
}

TEST(Cli, EvalMapScoresTheDistanceToTheSurfaceAndTheNearestSample) {
  // A 1 m square (two triangles) as reference and map points on it: the distance to the surface
  // is ~0, the distance to the nearest of the reference's samples is not (they lie mm apart);
  // --distance samples scores the latter, both are in the JSON.
  TempDir dir;
  const std::string ref = writeText(dir / "square.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                                    "property float y\nproperty float z\nelement face 2\n"
                                    "property list uchar int vertex_indices\nend_header\n"
                                    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  std::string points;
  int n = 0;
  for (int i = 1; i < 20; ++i)
    for (int j = 1; j < 20; ++j, ++n)
      points +=
          std::to_string(0.05 * i + 0.0013) + " " + std::to_string(0.05 * j + 0.0021) + " 0\n";
  const std::string map =
      writeText(dir / "map.ply", "ply\nformat ascii 1.0\nelement vertex " + std::to_string(n) +
                                     "\nproperty float x\nproperty float y\n"
                                     "property float z\nend_header\n" +
                                     points);
  const std::string common =
      "eval map --map " + map + " --reference " + ref + " --reference-samples 20000 --json -";
  const auto surface = runMapfuse(common);
  ASSERT_EQ(surface.exit_code, 0) << surface.output;
  const auto js = nlohmann::json::parse(surface.output.substr(surface.output.find('{')));
  EXPECT_EQ(js["accuracy_distance"], "surface");
  EXPECT_LT(js["accuracy_median_m"].get<double>(), 1e-4) << surface.output;
  EXPECT_GT(js["sample_accuracy_median_m"].get<double>(), 1e-3) << surface.output;
  const auto samples = runMapfuse(common + " --distance samples");
  ASSERT_EQ(samples.exit_code, 0) << samples.output;
  const auto jn = nlohmann::json::parse(samples.output.substr(samples.output.find('{')));
  EXPECT_EQ(jn["accuracy_distance"], "samples");
  EXPECT_DOUBLE_EQ(jn["accuracy_median_m"].get<double>(),
                   js["sample_accuracy_median_m"].get<double>());
  EXPECT_NE(runMapfuse(common + " --distance nearest").exit_code, 0);
}

TEST(Cli, EvalMapCountsThePointsOffEverySurface) {
  // 100 map points on a 1 m square and 2 of them 0.3 m above it (a robot in a map of a static
  // scene): 2 outliers, 2 %, in the JSON and in the table.
  TempDir dir;
  const std::string ref = writeText(dir / "square.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                                    "property float y\nproperty float z\nelement face 2\n"
                                    "property list uchar int vertex_indices\nend_header\n"
                                    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  std::string points;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      points += std::to_string(0.1 * i + 0.05) + " " + std::to_string(0.1 * j + 0.05) + " " +
                (i == 4 && j < 2 ? "0.3" : "0") + "\n";
  const std::string map = writeText(dir / "map.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 100\nproperty float x\n"
                                    "property float y\nproperty float z\nend_header\n" +
                                        points);
  const std::string common =
      "eval map --map " + map + " --reference " + ref + " --reference-samples 20000";
  const auto r = runMapfuse(common + " --json -");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_EQ(j["outliers"], 2);
  EXPECT_DOUBLE_EQ(j["outlier_fraction"].get<double>(), 0.02);
  EXPECT_DOUBLE_EQ(j["outlier_distance_m"].get<double>(), 0.10);
  const auto far = runMapfuse(common + " --outlier-distance 0.5 --json -");
  ASSERT_EQ(far.exit_code, 0) << far.output;
  EXPECT_EQ(nlohmann::json::parse(far.output.substr(far.output.find('{')))["outliers"], 0);
  const auto t = runMapfuse(common);
  ASSERT_EQ(t.exit_code, 0) << t.output;
  EXPECT_NE(t.output.find("outliers          2 (2.000 %) farther than 0.100 m"), std::string::npos)
      << t.output;
  EXPECT_NE(runMapfuse(common + " --outlier-distance 0").exit_code, 0);
}

TEST(Cli, FullKitchenReplayAtOneCentimetre) {
  // The check: the whole 1000-frame replay gives a dense map (>= 200k coloured points)
  // around the ground-truth camera path.
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path out = dir / "out";
  const auto r = runMapfuse("run " + pipelinePath("replay_7scenes.yaml") + " --no-progress --out " +
                            out.string() + " --set outputs.snapshots=[]");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream report_file(out / "report.json");
  const auto report = nlohmann::json::parse(report_file);
  EXPECT_EQ(report["frames_read"], 1000);
  EXPECT_GE(report["map"]["points"].get<int>(), 200000);
  // Camera positions from the dataset itself.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int i = 0; i < 1000; i += 10) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.pose.txt", i);
    std::ifstream in(kitchen / name);
    Eigen::Matrix4d M;
    for (int k = 0; k < 16; ++k) in >> M(k / 4, k % 4);
    lo = lo.cwiseMin(M.block<3, 1>(0, 3));
    hi = hi.cwiseMax(M.block<3, 1>(0, 3));
  }
  const auto& map = report["map"];
  for (int a = 0; a < 3; ++a) {
    const double map_lo = map["bounds_min_m"][a].get<double>();
    const double map_hi = map["bounds_max_m"][a].get<double>();
    EXPECT_GE(map_hi, lo[a]) << "axis " << a;  // the map overlaps the camera path's box
    EXPECT_LE(map_lo, hi[a]) << "axis " << a;
    EXPECT_GE(map_lo, lo[a] - 4.5) << "axis " << a;  // nothing beyond the depth range (4 m)
    EXPECT_LE(map_hi, hi[a] + 4.5) << "axis " << a;
  }
}

TEST(Cli, TruncatedG2oIsNamedAndNothingIsWritten) {
  MAPFUSE_REQUIRE_DATA(grid, "g2o/tinyGrid3D.g2o");
  TempDir dir;
  std::ifstream in(grid);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string cut = text.substr(0, text.size() / 2);  // ends in the middle of a line
  writeText(dir / "cut.g2o", cut.substr(0, cut.rfind(' ')));
  const auto r =
      runMapfuse("optimize " + (dir / "cut.g2o").string() + " -o " + (dir / "out.g2o").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("cut.g2o:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out.g2o"));
  // The whole file optimizes.
  const auto ok = runMapfuse("optimize " + grid.string() + " -o " + (dir / "out.g2o").string());
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(dir / "out.g2o"));
}

TEST(Cli, RenderWritesAPngOrExplainsXvfb) {
  TempDir dir;
  // A small coloured cloud in ASCII PLY, written here.
  std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 400\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "end_header\n";
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j)
      ply += std::to_string(i * 0.05) + " " + std::to_string(j * 0.05) + " 0 200 30 30\n";
  writeText(dir / "map.ply", ply);
  const std::string cmd =
      "render " + (dir / "map.ply").string() + " --view top -o " + (dir / "top.png").string();
  // Without a display mapfuse starts its own Xvfb (display_test.cpp); without either it explains.
  if (std::getenv("DISPLAY") == nullptr && std::system("command -v Xvfb >/dev/null 2>&1") != 0) {
    const auto r = runMapfuse(cmd);
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.output.find("xvfb-run"), std::string::npos) << r.output;
    return;
  }
  const auto r = runMapfuse(cmd);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GT(fs::file_size(dir / "top.png"), 1000u);
  const auto unset = runMapfuse("render " + (dir / "map.ply").string() + " -o " +
                                (dir / "x.png").string() + " --view sideways");
  EXPECT_NE(unset.exit_code, 0);
}

TEST(Cli, SimulatedRendezvousLinksByDetectionAndFuses) {
  // The demo pipeline on its first meeting (240 frames per robot): render, SLAM per robot,
  // robot1 detects robot2, link-node, fusion, maps, report.
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "needs an X server (xvfb-run -a)";
  TempDir dir;
  const auto r =
      runMapfuse("run " + pipelinePath("sim_rendezvous.yaml") +
                 " --set simulate.frames=240 --no-progress --out " + (dir / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"map.ply", "map_robot1.ply", "map_robot2.ply", "trajectory_robot1.txt",
                        "trajectory_robot2.txt", "graph_fused.g2o", "top.png", "perspective.png",
                        "sim/scene_mesh.ply"})
    EXPECT_TRUE(fs::is_regular_file(dir / "out" / f)) << f;
  std::ifstream in(dir / "out" / "report.json");
  const auto report = nlohmann::json::parse(in);
  ASSERT_TRUE(report["fusion"]["merged"].get<bool>()) << report["fusion"].dump(1);
  EXPECT_GE(report["fusion"]["links_accepted"].get<int>(), 1);
  const auto& acc = report["accuracy"]["group1"];
  EXPECT_LT(acc["ate_joint"]["translation_m"]["rmse"].get<double>(), 0.03) << acc.dump(1);
  const auto& err = acc["T_reference_robot"]["robot2"]["error"];
  EXPECT_LT(err["translation_m"].get<double>(), 0.03) << err.dump();
  EXPECT_LT(err["rotation_deg"].get<double>(), 1.0) << err.dump();
  EXPECT_GT(report["robots"][1]["bytes_sent"]["keyframes"]["bytes"].get<double>(), 0.0);
}

TEST(Cli, BenchFrontendUsesThePipelinesGraphParameters) {
  // The bench once read `slam.graph_builder` while pipelines write `slam.graph`, so it ran the
  // graph builder at its defaults whatever the pipeline said. Two pipelines that differ only in
  // the keyframe thresholds must give different keyframe counts.
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const auto keyframes = [&](const std::string& name, double translation_m, double rotation_deg) {
    const fs::path yaml = dir / (name + ".yaml");
    std::ofstream(yaml)
        << "name: " << name << "\n"
        << "robots:\n  - id: 1\n    grabber:\n      type: seven_scenes\n"
        << "      params: {path: " << kitchen.string() << "}\n"
        << "poses: slam\n"
        << "slam:\n  keypoints: {type: orb}\n  refiner: {type: fast_gicp}\n"
        << "  graph:\n    type: keyframe_graph\n    params: {keyframe_translation_m: "
        << translation_m << ", keyframe_rotation_deg: " << rotation_deg << "}\n"
        << "  optimizer: {type: ceres}\n"
        << "mapper: {type: voxel}\n";
    const auto r = runMapfuse("bench frontend --pipeline " + yaml.string() +
                              " --frames 40 --no-open3d --progress-every 1000 --json");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    // The JSON object starts a line (anything before it is log output).
    const auto start = r.output.rfind('{', 0) == 0 ? 0 : r.output.find("\n{");
    if (start == std::string::npos) {
      ADD_FAILURE() << r.output;
      return -1;
    }
    return nlohmann::json::parse(r.output.substr(start))["slam"]["keyframes"].get<int>();
  };
  const int dense = keyframes("dense", 0.01, 1.0);
  const int sparse = keyframes("sparse", 1.0, 90.0);
  EXPECT_GT(dense, sparse + 5) << "dense " << dense << ", sparse " << sparse;
}

}  // namespace
}  // namespace mapfuse::test
