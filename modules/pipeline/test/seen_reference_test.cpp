#include "mapfuse/pipeline/seen_reference.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse {
namespace {
namespace fs = std::filesystem;

/// A 6 m x 6 m board at z = 2 m facing a camera at the origin that looks down +z (counter-
/// clockwise seen from the camera, so its face normal points at it).
mapping::TriangleMesh board(float z) {
  mapping::TriangleMesh m;
  m.vertices.points = {{-3, -3, z}, {3, 3, z}, {3, -3, z}, {-3, 3, z}};
  m.vertices.colors.assign(4, {255, 255, 255});
  m.triangles = {{{0, 1, 2}}, {{0, 3, 1}}};
  return m;
}

/// One TUM recording: a single Kinect v1 depth view that measures `depth_m` everywhere, taken
/// at the origin (identity ground truth).
void writeRecording(const fs::path& dir, float depth_m) {
  fs::create_directories(dir / "depth");
  io::writeDepthPng(DepthImage(640, 480, depth_m), (dir / "depth/0.png").string(), 5000.0);
  std::ofstream(dir / "depth.txt") << "0.000000 depth/0.png\n";
  std::ofstream(dir / "groundtruth.txt") << "0.000000 0 0 0 0 0 0 1\n";
}

TEST(SeenReference, KeepsWhatTheCameraSawAndNothingOutsideItsView) {
  test::TempDir dir;
  writeRecording(dir / "sim/robot1", 2.0f);
  const mapping::TriangleMesh reference = board(2.0f);
  std::vector<Eigen::Vector3f> normals;
  const auto samples = mapping::sampleSurface(reference, 20000, 7, &normals);
  SeenCropOptions o;
  o.recordings = {(dir / "sim").string()};  // a folder of recordings, as the simulator writes
  const SeenCrop crop = cropToSeen(samples, normals, o);
  EXPECT_EQ(crop.views, 1u);
  ASSERT_EQ(crop.sequences.size(), 1u);
  EXPECT_EQ(fs::path(crop.sequences[0]).filename(), "robot1");
  EXPECT_TRUE(crop.back_faces_culled);
  EXPECT_EQ(crop.samples_total, samples.size());
  // Kinect v1 (fx 525, 640 x 480) sees x within +-1.22 m and y within +-0.91 m at 2 m: about an
  // eighth of the board.
  const double fraction = static_cast<double>(crop.samples.size()) / samples.size();
  EXPECT_GT(fraction, 0.09);
  EXPECT_LT(fraction, 0.16);
  for (const auto& p : crop.samples) {
    EXPECT_LE(std::abs(p.x()), 1.25f);
    EXPECT_LE(std::abs(p.y()), 0.95f);
  }
}

TEST(SeenReference, HiddenSurfacesAndBackFacesAreNotSeen) {
  test::TempDir dir;
  writeRecording(dir / "r", 2.0f);
  SeenCropOptions o;
  o.recordings = {(dir / "r").string()};
  std::vector<Eigen::Vector3f> normals;
  // Behind what the camera measured (occluded).
  const auto behind = mapping::sampleSurface(board(3.0f), 5000, 1, &normals);
  EXPECT_TRUE(cropToSeen(behind, normals, o).samples.empty());
  // The board turned away from the camera: seen two-sided, not with back faces culled.
  mapping::TriangleMesh away = board(2.0f);
  for (auto& t : away.triangles) std::swap(t[1], t[2]);
  const auto back = mapping::sampleSurface(away, 5000, 1, &normals);
  EXPECT_TRUE(cropToSeen(back, normals, o).samples.empty());
  EXPECT_FALSE(cropToSeen(back, {}, o).samples.empty());
}

TEST(SeenReference, TheMapIsScoredOnTheSeenPartOnly) {
  test::TempDir dir;
  writeRecording(dir / "r", 2.0f);
  // The map holds only what the camera saw: incomplete against the whole board, complete
  // against its seen part.
  mapping::TriangleMesh map;
  for (float x = -1.2f; x <= 1.2f; x += 0.01f)
    for (float y = -0.9f; y <= 0.9f; y += 0.01f) map.vertices.points.emplace_back(x, y, 2.0f);
  map.vertices.colors.assign(map.vertices.points.size(), {255, 255, 255});
  mapping::MapQualityOptions q;
  q.reference_samples = 20000;
  SeenCropOptions o;
  o.recordings = {(dir / "r").string()};
  const mapping::MapQuality whole = mapping::evaluateMap(map, board(2.0f), q);
  const SeenMapQuality seen = evaluateMapOnSeen(map, board(2.0f), q, o);
  EXPECT_LT(whole.completeness, 0.2);
  EXPECT_GT(seen.quality.completeness, 0.95);
  EXPECT_EQ(seen.quality.outliers, 0u);
  EXPECT_LT(seen.quality.accuracy_median_m, 0.01);
}

TEST(SeenReference, RecordingsAndTheirCameraAreFoundOrNamed) {
  test::TempDir dir;
  EXPECT_THROW(tumRecordings((dir / "nothing").string()), ConfigError);
  writeRecording(dir / "sim/robot2", 2.0f);
  writeRecording(dir / "sim/robot1", 2.0f);
  const auto found = tumRecordings((dir / "sim").string());
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].filename(), "robot1");  // name order
  EXPECT_EQ(seenRecordingParams(found[0]).camera, io::TumCamera::kKinectV1);
  std::ofstream(dir / "sim/scene.yaml")
      << "camera: {fx: 300, fy: 301, cx: 160, cy: 120, width: 320, height: 240}\n";
  const io::TumParams p = seenRecordingParams(found[0]);
  EXPECT_EQ(p.camera, io::TumCamera::kCustom);
  EXPECT_DOUBLE_EQ(p.custom.fy, 301.0);
  EXPECT_EQ(p.custom.width, 320);
  EXPECT_FALSE(p.load_color);
  SeenCropOptions o;
  o.seen.min_views = 0;
  EXPECT_THROW(evaluateMapOnSeen(board(2.0f), board(2.0f), {}, o), ConfigError);
}

}  // namespace
}  // namespace mapfuse
