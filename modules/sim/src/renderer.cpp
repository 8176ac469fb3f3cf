#include "mapfuse/sim/renderer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <vtkCamera.h>
#include <vtkFloatArray.h>
#include <vtkLight.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOpenGLTexture.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTextureObject.h>
#include <vtkUnsignedCharArray.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/sim/geometry.hpp"
#include "mapfuse/sim/texture.hpp"
#include "vtk_scene.hpp"

namespace mapfuse::sim {
namespace {

vtkSmartPointer<vtkMatrix4x4> toVtk(const Eigen::Isometry3d& T) {
  auto m = vtkSmartPointer<vtkMatrix4x4>::New();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m->SetElement(r, c, T.matrix()(r, c));
  return m;
}

/// z-buffer value (window depth in [0, 1]) to distance along the optical axis, for OpenGL's
/// perspective projection with clipping planes n and f: z_ndc = 2 d - 1,
/// z = 2 n f / ((f + n) - z_ndc (f - n)).
inline float metricDepth(float d, double n, double f) {
  const double z_ndc = 2.0 * d - 1.0;
  return static_cast<float>(2.0 * n * f / ((f + n) - z_ndc * (f - n)));
}

}  // namespace

struct SceneRenderer::Impl {
  Scene scene;
  int min_visible_px;
  int width, height;
  vtkSmartPointer<vtkRenderWindow> window;
  vtkSmartPointer<vtkRenderer> renderer;
  std::vector<vtkSmartPointer<vtkActor>> static_actors;
  std::vector<std::vector<vtkSmartPointer<vtkActor>>> robot_actors;
  std::vector<Eigen::Vector3d> robot_vertices;  ///< model vertices in the base frame
  double near_m = 0.1, far_m = 30.0;
  StageTimes times;                  ///< per frame: draw, read-back, visibility passes (ms)
  vtkNew<vtkUnsignedCharArray> rgb;  ///< read-back buffers, kept from frame to frame
  std::vector<float> zbuf, zrobot;

  void setCamera(const Eigen::Isometry3d& T_world_camera) {
    vtkCamera* cam = renderer->GetActiveCamera();
    const Eigen::Vector3d c = T_world_camera.translation();
    const Eigen::Vector3d z = T_world_camera.linear().col(2);
    const Eigen::Vector3d up = -T_world_camera.linear().col(1);
    cam->SetPosition(c.x(), c.y(), c.z());
    cam->SetFocalPoint(c.x() + z.x(), c.y() + z.y(), c.z() + z.z());
    cam->SetViewUp(up.x(), up.y(), up.z());
    const auto& k = scene.camera;
    // Vertical view angle from fy and the image height; the principal point as window centre
    // (normalised device coordinates; pixel centres at integer + 0.5 in OpenGL).
    cam->SetViewAngle(2.0 * std::atan(0.5 * k.height / k.fy) * 180.0 / M_PI);
    cam->SetWindowCenter(1.0 - 2.0 * (k.cx + 0.5) / k.width, 2.0 * (k.cy + 0.5) / k.height - 1.0);
    cam->SetClippingRange(near_m, far_m);
  }

  void showOnly(int camera_robot, int only_robot) {
    for (auto& a : static_actors) a->SetVisibility(only_robot < 0);
    for (std::size_t i = 0; i < robot_actors.size(); ++i) {
      const bool visible = static_cast<int>(i) != camera_robot &&
                           (only_robot < 0 || static_cast<int>(i) == only_robot);
      for (auto& a : robot_actors[i]) a->SetVisibility(visible);
    }
  }

  /// The full render's colour and metric depth into `out` (labels cleared, robots emptied).
  void readBack(RenderedView& out) {
    const int W = width, H = height;
    // Fresh pages cost a page fault each 4 KiB: the read-back buffers are kept, and so are the
    // caller's images when they have the right size.
    // (An image moved from keeps its size but has no pixels.)
    const auto fits = [&](const auto& image) {
      return !image.empty() && image.width() == W && image.height() == H;
    };
    if (!fits(out.color)) out.color = ColorImage(W, H);
    if (!fits(out.depth)) out.depth = DepthImage(W, H);
    if (!fits(out.labels))
      out.labels = GrayImage(W, H);
    else
      std::fill(out.labels.data(), out.labels.data() + out.labels.pixelCount(), std::uint8_t{0});
    out.robots.clear();
    zbuf.resize(static_cast<std::size_t>(W) * H);
    window->GetPixelData(0, 0, W - 1, H - 1, 0, rgb, 0);
    window->GetZbufferData(0, 0, W - 1, H - 1, zbuf.data());
    const unsigned char* src = rgb->GetPointer(0);
    const float* z = zbuf.data();
    double clip[2];
    renderer->GetActiveCamera()->GetClippingRange(clip);
    for (int v = 0; v < H; ++v) {
      const int row = H - 1 - v;  // OpenGL rows start at the bottom
      std::copy(src + static_cast<std::size_t>(row) * W * 3,
                src + static_cast<std::size_t>(row + 1) * W * 3, out.color.row(v));
      for (int u = 0; u < W; ++u) {
        const float d = z[static_cast<std::size_t>(row) * W + u];
        out.depth.at(u, v) = d < 1.0f ? metricDepth(d, clip[0], clip[1]) : 0.0f;
      }
    }
  }

  /// Robot `robot` in the view of the last full render (zbuf): rendered alone inside its
  /// projected box, its visible pixels labelled robot + 1 in `labels`.
  RobotInView robotInView(int camera_robot, int robot, const Eigen::Isometry3d& T_camera_base,
                          GrayImage& labels) {
    const int W = width, H = height;
    RobotInView r;
    r.robot_index = robot;
    r.T_camera_base = T_camera_base;
    const auto& K = scene.camera;
    double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
    std::size_t in_front = 0;
    for (const auto& p : robot_vertices) {
      const Eigen::Vector3d q = r.T_camera_base * p;
      if (q.z() <= near_m) continue;
      ++in_front;
      const double u = K.fx * q.x() / q.z() + K.cx, v = K.fy * q.y() / q.z() + K.cy;
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    if (in_front == 0) return r;
    // Clamped as doubles: a vertex just in front of the camera projects far outside the image
    // (and beyond the range of int).
    const auto px = [](double x, int lo, int hi) {
      return static_cast<int>(std::clamp(x, static_cast<double>(lo), static_cast<double>(hi)));
    };
    const int bu0 = px(std::floor(u0), 0, W), bv0 = px(std::floor(v0), 0, H);
    const int bu1 = px(std::ceil(u1), -1, W - 1), bv1 = px(std::ceil(v1), -1, H - 1);
    if (bu0 > bu1 || bv0 > bv1) return r;
    // Share of the silhouette inside the image, estimated from the projected box (all vertices
    // in front) or from the vertex count (some behind the camera).
    const double box_area = std::max(1e-9, (u1 - u0) * (v1 - v0));
    const double inside_share =
        in_front == robot_vertices.size()
            ? std::clamp((std::min(u1, W - 0.5) - std::max(u0, -0.5)) *
                             (std::min(v1, H - 0.5) - std::max(v0, -0.5)) / box_area,
                         0.0, 1.0)
            : static_cast<double>(in_front) / robot_vertices.size();

    showOnly(camera_robot, robot);
    window->Render();
    const int row0 = H - 1 - bv1, row1 = H - 1 - bv0;
    const int bw = bu1 - bu0 + 1;
    zrobot.resize(static_cast<std::size_t>(bw) * (row1 - row0 + 1));
    window->GetZbufferData(bu0, row0, bu1, row1, zrobot.data());
    const float* zo = zrobot.data();
    const float* z = zbuf.data();
    for (int row = row0; row <= row1; ++row) {
      const int v = H - 1 - row;
      for (int u = bu0; u <= bu1; ++u) {
        const float d_alone = zo[static_cast<std::size_t>(row - row0) * bw + (u - bu0)];
        if (!(d_alone < 1.0f)) continue;
        ++r.silhouette_px;
        const float d_full = z[static_cast<std::size_t>(row) * W + u];
        if (std::abs(d_alone - d_full) > 1e-6f) continue;
        ++r.visible_px;
        labels.at(u, v) = static_cast<std::uint8_t>(robot + 1);
        if (r.u_min < 0) r.u_min = r.u_max = u, r.v_min = r.v_max = v;
        r.u_min = std::min(r.u_min, u), r.u_max = std::max(r.u_max, u);
        r.v_min = std::min(r.v_min, v), r.v_max = std::max(r.v_max, v);
      }
    }
    if (r.silhouette_px > 0)
      r.visible_fraction = static_cast<double>(r.visible_px) / r.silhouette_px * inside_share;
    r.in_view = r.visible_px >= min_visible_px;
    return r;
  }
};

SceneRenderer::SceneRenderer(const Scene& scene, int min_visible_px) : impl_(new Impl) {
  detail::requireDisplay("the simulator");
  Impl& m = *impl_;
  m.scene = scene;
  m.min_visible_px = min_visible_px;
  m.width = scene.camera.width;
  m.height = scene.camera.height;
  m.far_m = std::hypot(scene.room.size_m[0], scene.room.size_m[1], scene.room.height_m) + 1.0;

  m.renderer = vtkSmartPointer<vtkRenderer>::New();
  m.renderer->SetBackground(0, 0, 0);
  m.renderer->AutomaticLightCreationOff();
  for (const auto& l : scene.lights) {
    auto light = vtkSmartPointer<vtkLight>::New();
    light->SetLightTypeToSceneLight();
    light->SetPositional(true);
    light->SetConeAngle(180.0);
    light->SetPosition(l.position_m[0], l.position_m[1], l.position_m[2]);
    light->SetFocalPoint(l.position_m[0], l.position_m[1], 0.0);
    light->SetIntensity(l.intensity);
    m.renderer->AddLight(light);
  }
  auto head = vtkSmartPointer<vtkLight>::New();  // fill light so no surface is black
  head->SetLightTypeToHeadlight();
  head->SetIntensity(0.35);
  m.renderer->AddLight(head);

  // Drawing order matters in llvmpipe: it skips the shading of fragments that fail the depth
  // test. The robots and the furniture (near, small) go first and the room's large faces last,
  // and the static faces turned away from the camera are culled (every face of the static scene
  // faces outwards from its solid, the room's inwards, and posters lie 5 mm off the wall).
  for (const auto& s : buildStaticScene(scene)) m.static_actors.push_back(detail::makeActor(s));
  for (std::size_t i = 0; i < scene.robots.size(); ++i) {
    std::vector<vtkSmartPointer<vtkActor>> parts;
    for (const auto& s : buildRobotModel(scene.robots[i].params, mixSeed(scene.seed, 0x40b07, i))) {
      parts.push_back(detail::makeActor(s));
      m.renderer->AddActor(parts.back());
      if (i == 0)
        for (const auto& p : s.mesh.points) m.robot_vertices.push_back(p.cast<double>());
    }
    m.robot_actors.push_back(std::move(parts));
  }
  for (auto it = m.static_actors.rbegin(); it != m.static_actors.rend(); ++it)
    m.renderer->AddActor(*it);
  for (auto& a : m.static_actors) a->GetProperty()->BackfaceCullingOn();

  m.window = vtkSmartPointer<vtkRenderWindow>::New();
  m.window->SetOffScreenRendering(1);
  m.window->SetMultiSamples(0);  // exact depths and labels: no anti-aliasing
  m.window->SetSize(m.width, m.height);
  m.window->AddRenderer(m.renderer);

  // Textures filter bilinearly within the nearest mipmap level rather than trilinearly between
  // two: half the texel reads, which in llvmpipe is about a third of the frame's render time.
  // vtkTexture offers trilinear only, so every texture is loaded now (the first render creates
  // the context; an actor out of view would otherwise load on its first frame in view) and its
  // texture object's filter changed; VTK does not load it again while the texture is unchanged.
  m.window->Render();
  auto bilinear = [&](vtkActor* a) {
    auto* t = vtkOpenGLTexture::SafeDownCast(a->GetTexture());
    if (!t) return;
    t->Load(m.renderer);
    t->PostRender(m.renderer);
    if (t->GetTextureObject())
      t->GetTextureObject()->SetMinificationFilter(vtkTextureObject::LinearMipmapNearest);
  };
  for (auto& a : m.static_actors) bilinear(a);
  for (auto& parts : m.robot_actors)
    for (auto& a : parts) bilinear(a);
}

const StageTimes& SceneRenderer::times() const {
  return impl_->times;
}

SceneRenderer::~SceneRenderer() {
  if (impl_ && impl_->window) impl_->window->Finalize();
}

RenderedView SceneRenderer::render(int camera_robot, const Eigen::Isometry3d& T_world_camera,
                                   const std::vector<Eigen::Isometry3d>& T_world_base) {
  RenderedView out;
  render(camera_robot, T_world_camera, T_world_base, out);
  return out;
}

void SceneRenderer::render(int camera_robot, const Eigen::Isometry3d& T_world_camera,
                           const std::vector<Eigen::Isometry3d>& T_world_base, RenderedView& out) {
  Impl& m = *impl_;
  if (T_world_base.size() != m.robot_actors.size())
    throw InputError("render: " + std::to_string(T_world_base.size()) + " robot poses for " +
                     std::to_string(m.robot_actors.size()) + " robots");
  for (std::size_t i = 0; i < m.robot_actors.size(); ++i) {
    auto M = toVtk(T_world_base[i]);
    for (auto& a : m.robot_actors[i]) a->SetUserMatrix(M);
  }
  m.setCamera(T_world_camera);
  m.showOnly(camera_robot, -1);
  auto t0 = std::chrono::steady_clock::now();
  const auto lap = [&t0](TimingStats& stats) {
    const auto t1 = std::chrono::steady_clock::now();
    stats.add(std::chrono::duration<double, std::milli>(t1 - t0).count());
    t0 = t1;
  };
  m.window->Render();
  lap(m.times["draw"]);
  m.readBack(out);
  lap(m.times["readback"]);
  // Each other robot alone: its silhouette; where its depth equals the full render's, it is the
  // visible surface.
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  for (std::size_t i = 0; i < m.robot_actors.size(); ++i) {
    if (static_cast<int>(i) == camera_robot) continue;
    out.robots.push_back(m.robotInView(camera_robot, static_cast<int>(i),
                                       T_camera_world * T_world_base[i], out.labels));
  }
  m.showOnly(camera_robot, -1);
  lap(m.times["visibility"]);
}

}  // namespace mapfuse::sim
