// Scene snapshots: a mesh and cubes in the same views as a point map (same framing), their
// colours in the PNG, and scene consistency errors.
#include <filesystem>

#include <gtest/gtest.h>
#include <vtkImageData.h>
#include <vtkPNGReader.h>
#include <vtkSmartPointer.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/render/scene.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::render {
namespace {

/// A 2 m x 1.5 m floor at z = 0 as a mesh of 2 cm squares, coloured red.
SnapshotScene floorMesh() {
  SnapshotScene s;
  const int nx = 100, ny = 75;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      s.mesh_vertices.points.emplace_back(-1.0f + 0.02f * i, -0.75f + 0.02f * j, 0.0f);
      s.mesh_vertices.colors.push_back({220, 20, 20});
    }
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return s;
}

/// The same floor as 10 cm cubes (centres at z = -0.05 so their tops are the floor), blue.
SnapshotScene floorCubes() {
  SnapshotScene s;
  for (int j = 0; j < 15; ++j)
    for (int i = 0; i < 20; ++i) {
      s.cube_centres.points.emplace_back(-0.95f + 0.1f * i, -0.7f + 0.1f * j, -0.05f);
      s.cube_centres.colors.push_back({20, 20, 220});
      s.cube_sizes_m.push_back(0.1f);
    }
  return s;
}

struct Counts {
  double non_background = 0, reddish = 0, bluish = 0;
};

Counts readBack(const std::filesystem::path& png) {
  auto reader = vtkSmartPointer<vtkPNGReader>::New();
  reader->SetFileName(png.string().c_str());
  reader->Update();
  vtkImageData* img = reader->GetOutput();
  int dims[3];
  img->GetDimensions(dims);
  const int channels = img->GetNumberOfScalarComponents();
  const auto* px = static_cast<const unsigned char*>(img->GetScalarPointer());
  const double n = static_cast<double>(dims[0]) * dims[1];
  Counts c;
  for (int i = 0; i < dims[0] * dims[1]; ++i) {
    const int r = px[i * channels], g = px[i * channels + 1], b = px[i * channels + 2];
    if (r < 250 || g < 250 || b < 250) c.non_background += 1 / n;
    if (r > 120 && g < 80 && b < 80) c.reddish += 1 / n;
    if (b > 120 && r < 80 && g < 80) c.bluish += 1 / n;
  }
  return c;
}

TEST(SnapshotScene, InconsistentScenesAreInputErrors) {
  test::TempDir dir;
  auto s = floorMesh();
  EXPECT_EQ(s.validate(), "");
  s.triangles.push_back({0, 1, 999999});
  EXPECT_NE(s.validate().find("999999"), std::string::npos);
  EXPECT_THROW(renderSnapshot(s, {}, SnapshotOptions{}, (dir / "a.png").string()), InputError);
  auto c = floorCubes();
  c.cube_sizes_m.pop_back();
  EXPECT_NE(c.validate(), "");
  EXPECT_THROW(renderSnapshot(SnapshotScene{}, {}, SnapshotOptions{}, (dir / "a.png").string()),
               InputError);
}

class SceneRendering : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string why = offscreenUnavailableReason();
    if (!why.empty()) GTEST_SKIP() << "no display for VTK (" << why << "); CI runs under xvfb-run";
  }
  static SnapshotOptions top() {
    SnapshotOptions o;
    o.view = View::kTop;
    o.width_px = 320;
    o.height_px = 240;
    o.up = Eigen::Vector3d::UnitZ();
    return o;
  }
};

TEST_F(SceneRendering, MeshAndCubesFillTheSameTopViewAsTheirPoints) {
  test::TempDir dir;
  const auto mesh = floorMesh();
  renderSnapshot(mesh, {}, top(), (dir / "mesh.png").string());
  const Counts m = readBack(dir / "mesh.png");
  EXPECT_GT(m.reddish, 0.75);  // a closed surface: no gaps between points

  SnapshotScene points;
  points.points = mesh.mesh_vertices;
  renderSnapshot(points, {}, top(), (dir / "points.png").string());
  // Same framing: the points' extent covers the same part of the image as the mesh.
  renderSnapshot(mesh.mesh_vertices, {}, top(), (dir / "plain.png").string());
  EXPECT_NEAR(readBack(dir / "points.png").non_background,
              readBack(dir / "plain.png").non_background, 1e-9);

  renderSnapshot(floorCubes(), {}, top(), (dir / "cubes.png").string());
  const Counts c = readBack(dir / "cubes.png");
  EXPECT_GT(c.bluish, 0.75);
  EXPECT_NEAR(c.non_background, m.non_background, 0.05);
}

TEST_F(SceneRendering, PerspectiveViewOfAMeshAndPointsTogether) {
  test::TempDir dir;
  auto s = floorMesh();
  for (int i = 0; i <= 200; ++i)
    for (int k = 0; k <= 30; ++k) {
      s.points.points.emplace_back(-1.0f + 0.01f * i, 0.75f, 0.01f * k);
      s.points.colors.push_back({20, 20, 220});
    }
  SnapshotOptions o = top();
  o.view = View::kPerspective;
  o.point_size_px = 3.0f;
  renderSnapshot(s, {}, o, (dir / "persp.png").string());
  const Counts c = readBack(dir / "persp.png");
  EXPECT_GT(c.reddish, 0.1);
  EXPECT_GT(c.bluish, 0.005);
}

}  // namespace
}  // namespace mapfuse::render
