#include "mapfuse/render/scene.hpp"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkFloatArray.h>
#include <vtkIdTypeArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkUnsignedCharArray.h>

#include "mapfuse/core/error.hpp"
#include "snapshot_internal.hpp"

namespace mapfuse::render {

std::string SnapshotScene::validate() const {
  if (!mesh_vertices.colors.empty() && mesh_vertices.colors.size() != mesh_vertices.points.size())
    return "mesh vertex colours and positions differ in number";
  if (!mesh_vertices.normals.empty() && mesh_vertices.normals.size() != mesh_vertices.points.size())
    return "mesh vertex normals and positions differ in number";
  const auto n = mesh_vertices.points.size();
  for (const auto& t : triangles)
    if (t[0] >= n || t[1] >= n || t[2] >= n)
      return "a triangle refers to vertex " + std::to_string(std::max({t[0], t[1], t[2]})) +
             " of " + std::to_string(n);
  if (cube_sizes_m.size() != cube_centres.points.size())
    return "cube sizes and centres differ in number";
  for (float s : cube_sizes_m)
    if (!(s > 0.0f)) return "cube sizes must be > 0";
  return "";
}

namespace {

vtkSmartPointer<vtkUnsignedCharArray> colorArray(vtkIdType tuples) {
  auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colors->SetNumberOfComponents(3);
  colors->SetName("rgb");
  colors->SetNumberOfTuples(tuples);
  return colors;
}

vtkSmartPointer<vtkActor> surfaceActor(vtkPolyData* poly, bool point_colors) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(poly);
  if (point_colors)
    mapper->SetScalarModeToUsePointData();
  else
    mapper->SetScalarModeToUseCellData();
  mapper->SetColorModeToDirectScalars();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  // Mostly the measured colour, with enough diffuse shading to read the shape.
  actor->GetProperty()->SetAmbient(0.45);
  actor->GetProperty()->SetDiffuse(0.6);
  actor->GetProperty()->SetSpecular(0.0);
  return actor;
}

vtkSmartPointer<vtkActor> meshActor(const SnapshotScene& s) {
  const auto& V = s.mesh_vertices;
  const auto n = static_cast<vtkIdType>(V.points.size());
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToFloat();
  points->SetNumberOfPoints(n);
  auto colors = colorArray(n);
  const unsigned char grey[3] = {180, 180, 180};
  for (vtkIdType i = 0; i < n; ++i) {
    const auto& p = V.points[static_cast<std::size_t>(i)];
    points->SetPoint(i, p.x(), p.y(), p.z());
    colors->SetTypedTuple(i,
                          V.colors.empty() ? grey : V.colors[static_cast<std::size_t>(i)].data());
  }
  auto offsets = vtkSmartPointer<vtkIdTypeArray>::New();
  auto connectivity = vtkSmartPointer<vtkIdTypeArray>::New();
  const auto m = static_cast<vtkIdType>(s.triangles.size());
  offsets->SetNumberOfValues(m + 1);
  connectivity->SetNumberOfValues(3 * m);
  for (vtkIdType k = 0; k <= m; ++k) offsets->SetValue(k, 3 * k);
  for (vtkIdType k = 0; k < m; ++k)
    for (int j = 0; j < 3; ++j)
      connectivity->SetValue(3 * k + j, s.triangles[static_cast<std::size_t>(k)][j]);
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  polys->SetData(offsets, connectivity);
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(polys);
  poly->GetPointData()->SetScalars(colors);
  if (!V.normals.empty()) {
    auto normals = vtkSmartPointer<vtkFloatArray>::New();
    normals->SetNumberOfComponents(3);
    normals->SetNumberOfTuples(n);
    for (vtkIdType i = 0; i < n; ++i)
      normals->SetTypedTuple(i, V.normals[static_cast<std::size_t>(i)].data());
    poly->GetPointData()->SetNormals(normals);
  }
  return surfaceActor(poly, true);
}

/// Six quads per cube, coloured per face; flat-shaded (the mapper derives face normals).
vtkSmartPointer<vtkActor> cubesActor(const SnapshotScene& s) {
  static const int kFaces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                   {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  const auto& C = s.cube_centres;
  const auto n = static_cast<vtkIdType>(C.points.size());
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToFloat();
  points->SetNumberOfPoints(8 * n);
  auto colors = colorArray(6 * n);
  auto offsets = vtkSmartPointer<vtkIdTypeArray>::New();
  auto connectivity = vtkSmartPointer<vtkIdTypeArray>::New();
  offsets->SetNumberOfValues(6 * n + 1);
  connectivity->SetNumberOfValues(24 * n);
  const unsigned char grey[3] = {160, 160, 160};
  for (vtkIdType i = 0; i < n; ++i) {
    const auto& c = C.points[static_cast<std::size_t>(i)];
    const float h = 0.5f * s.cube_sizes_m[static_cast<std::size_t>(i)];
    for (int k = 0; k < 8; ++k)  // corner k: bit 0 -> +x, bit 1 -> +y, bit 2 -> +z
      points->SetPoint(8 * i + k, c.x() + ((k & 1) ? h : -h), c.y() + ((k & 2) ? h : -h),
                       c.z() + ((k & 4) ? h : -h));
    const unsigned char* rgb =
        C.colors.empty() ? grey : C.colors[static_cast<std::size_t>(i)].data();
    for (int f = 0; f < 6; ++f) {
      colors->SetTypedTuple(6 * i + f, rgb);
      for (int j = 0; j < 4; ++j) connectivity->SetValue(24 * i + 4 * f + j, 8 * i + kFaces[f][j]);
    }
  }
  for (vtkIdType k = 0; k <= 6 * n; ++k) offsets->SetValue(k, 4 * k);
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  polys->SetData(offsets, connectivity);
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(polys);
  poly->GetCellData()->SetScalars(colors);
  return surfaceActor(poly, false);
}

}  // namespace

void renderSnapshot(const SnapshotScene& scene, const std::vector<TrajectoryOverlay>& trajs,
                    const SnapshotOptions& options, const std::string& png_path) {
  const std::string problem = scene.validate();
  if (!problem.empty()) throw InputError("snapshot '" + png_path + "': " + problem);
  // Framing from all the geometry together, as for a point map.
  PointCloudRGB framing;
  for (const PointCloudRGB* part : {&scene.points, &scene.mesh_vertices})
    framing.points.insert(framing.points.end(), part->points.begin(), part->points.end());
  for (std::size_t i = 0; i < scene.cube_centres.size(); ++i) {  // the cubes' extents
    const Eigen::Vector3f h = Eigen::Vector3f::Constant(0.5f * scene.cube_sizes_m[i]);
    framing.points.push_back(scene.cube_centres.points[i] - h);
    framing.points.push_back(scene.cube_centres.points[i] + h);
  }
  detail::renderScene(
      framing,
      [&](vtkRenderer* r) {
        if (!scene.points.empty())
          r->AddActor(detail::makePointsActor(scene.points, options.point_size_px));
        if (!scene.triangles.empty()) r->AddActor(meshActor(scene));
        if (!scene.cube_centres.empty()) r->AddActor(cubesActor(scene));
      },
      trajs, options, png_path);
}

}  // namespace mapfuse::render
