// Top view of the scene with every robot's path (renderer.hpp).
#include <cmath>

#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkLight.h>
#include <vtkMatrix4x4.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>

#include "mapfuse/io/image_io.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/motion.hpp"
#include "mapfuse/sim/renderer.hpp"
#include "mapfuse/sim/texture.hpp"
#include "vtk_scene.hpp"

namespace mapfuse::sim {

void writeTopView(const Scene& scene, const std::string& png_path, int width_px) {
  detail::requireDisplay("the simulator's top view");
  const double hx = 0.5 * scene.room.size_m[0], hy = 0.5 * scene.room.size_m[1];
  const int W = width_px, H = std::max(16, static_cast<int>(std::lround(width_px * hy / hx)));

  auto renderer = vtkSmartPointer<vtkRenderer>::New();
  renderer->SetBackground(0.1, 0.1, 0.1);
  for (const auto& s : buildStaticScene(scene))
    if (s.name != "ceiling") renderer->AddActor(detail::makeActor(s));

  const SceneMotion motion(scene);
  for (std::size_t i = 0; i < scene.robots.size(); ++i) {
    const Path& path = motion.paths()[i];
    auto points = vtkSmartPointer<vtkPoints>::New();
    auto line = vtkSmartPointer<vtkCellArray>::New();
    const int n = std::max(2, static_cast<int>(path.length() / 0.02));
    line->InsertNextCell(n + 1);
    for (int k = 0; k <= n; ++k) {
      const PlanarPose p = path.at(path.duration() * k / n);
      line->InsertCellPoint(
          points->InsertNextPoint(p.xy.x(), p.xy.y(), scene.room.height_m - 0.05));
    }
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(points);
    pd->SetLines(line);
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    mapper->SetInputData(pd);
    auto actor = vtkSmartPointer<vtkActor>::New();
    actor->SetMapper(mapper);
    const auto c = render::trajectoryColor(static_cast<int>(i), false);
    actor->GetProperty()->SetColor(c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
    actor->GetProperty()->SetLineWidth(4.0f);
    actor->GetProperty()->LightingOff();
    renderer->AddActor(actor);
    // The robot at its start pose.
    const Eigen::Isometry3d T = baseToWorld(path.at(0.0));
    auto M = vtkSmartPointer<vtkMatrix4x4>::New();
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) M->SetElement(r, k, T.matrix()(r, k));
    for (const auto& s : buildRobotModel(scene.robots[i].params, mixSeed(scene.seed, 0x40b07, i))) {
      auto a = detail::makeActor(s);
      a->SetUserMatrix(M);
      renderer->AddActor(a);
    }
  }

  vtkCamera* cam = renderer->GetActiveCamera();
  cam->ParallelProjectionOn();
  cam->SetPosition(0, 0, scene.room.height_m + 10.0);
  cam->SetFocalPoint(0, 0, 0);
  cam->SetViewUp(0, 1, 0);
  cam->SetParallelScale(1.03 * hy);
  cam->SetClippingRange(1.0, scene.room.height_m + 20.0);
  renderer->AutomaticLightCreationOff();
  auto light = vtkSmartPointer<vtkLight>::New();
  light->SetLightTypeToHeadlight();
  renderer->AddLight(light);

  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  window->SetOffScreenRendering(1);
  window->SetSize(W, H);
  window->AddRenderer(renderer);
  window->Render();
  auto rgb = vtkSmartPointer<vtkUnsignedCharArray>::New();
  window->GetPixelData(0, 0, W - 1, H - 1, 0, rgb);
  ColorImage img(W, H);
  const unsigned char* src = rgb->GetPointer(0);
  for (int v = 0; v < H; ++v)
    std::copy(src + static_cast<std::size_t>(H - 1 - v) * W * 3,
              src + static_cast<std::size_t>(H - v) * W * 3, img.row(v));
  window->Finalize();
  io::writeColorImage(img, png_path);
}

}  // namespace mapfuse::sim
