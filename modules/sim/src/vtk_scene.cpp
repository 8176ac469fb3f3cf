#include "vtk_scene.hpp"

#include <chrono>
#include <cstdlib>
#include <thread>

#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkTexture.h>
#include <vtkUnsignedCharArray.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/sim/texture.hpp"

namespace mapfuse::sim::detail {
namespace {

vtkSmartPointer<vtkPolyData> toPolyData(const Mesh& mesh) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToFloat();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.points.size()));
  auto normals = vtkSmartPointer<vtkFloatArray>::New();
  normals->SetNumberOfComponents(3);
  normals->SetNumberOfTuples(static_cast<vtkIdType>(mesh.points.size()));
  auto tcoords = vtkSmartPointer<vtkFloatArray>::New();
  tcoords->SetNumberOfComponents(2);
  tcoords->SetNumberOfTuples(static_cast<vtkIdType>(mesh.points.size()));
  for (std::size_t i = 0; i < mesh.points.size(); ++i) {
    const auto id = static_cast<vtkIdType>(i);
    points->SetPoint(id, mesh.points[i].x(), mesh.points[i].y(), mesh.points[i].z());
    normals->SetTuple3(id, mesh.normals[i].x(), mesh.normals[i].y(), mesh.normals[i].z());
    tcoords->SetTuple2(id, mesh.tcoords[i].x(), mesh.tcoords[i].y());
  }
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  for (const auto& t : mesh.triangles) {
    const vtkIdType ids[3] = {t[0], t[1], t[2]};
    polys->InsertNextCell(3, ids);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetPolys(polys);
  pd->GetPointData()->SetNormals(normals);
  pd->GetPointData()->SetTCoords(tcoords);
  return pd;
}

vtkSmartPointer<vtkTexture> toTexture(const ColorImage& img) {
  auto data = vtkSmartPointer<vtkImageData>::New();
  data->SetDimensions(img.width(), img.height(), 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* dst = static_cast<unsigned char*>(data->GetScalarPointer());
  // VTK images start at the bottom row: texture coordinate t grows upwards.
  for (int v = 0; v < img.height(); ++v)
    std::copy(img.row(img.height() - 1 - v), img.row(img.height() - 1 - v) + img.width() * 3,
              dst + static_cast<std::size_t>(v) * img.width() * 3);
  auto tex = vtkSmartPointer<vtkTexture>::New();
  tex->SetInputData(data);
  tex->RepeatOn();
  tex->InterpolateOn();
  tex->MipmapOn();
  // Anisotropic filtering costs half the frame time in software OpenGL (Mesa llvmpipe under
  // Xvfb); trilinear mipmapping alone keeps distant textures from aliasing.
  tex->SetMaximumAnisotropicFiltering(1.0f);
  return tex;
}

}  // namespace

vtkSmartPointer<vtkActor> makeActor(const Surface& s) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(toPolyData(s.mesh));
  mapper->ScalarVisibilityOff();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->SetTexture(
      toTexture(s.material.tag36h11_id >= 0
                    ? generateTagTexture(s.material.tag36h11_id)
                    : generateTexture(s.material.texture, s.material.seed, s.material.tint, 512)));
  vtkProperty* p = actor->GetProperty();
  p->SetColor(1.0, 1.0, 1.0);  // the tint is in the texture
  p->SetAmbient(s.material.ambient);
  p->SetDiffuse(s.material.diffuse);
  p->SetSpecular(s.material.specular);
  p->SetSpecularPower(20.0);
  p->SetInterpolationToPhong();
  return actor;
}

void requireDisplay(const char* what) {
  // A loaded X server (Xvfb shared by parallel test runs) may refuse a connection now and then:
  // try a few times before giving up.
  std::string reason = render::offscreenUnavailableReason();
  for (int attempt = 0; attempt < 4 && !reason.empty() && std::getenv("DISPLAY"); ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    reason = render::offscreenUnavailableReason();
  }
  if (!reason.empty())
    throw render::NoDisplayError(std::string(what) + " needs off-screen OpenGL: " + reason +
                                 " (e.g. `xvfb-run -a mapfuse simulate ...`)");
}

}  // namespace mapfuse::sim::detail
