#include "mapfuse/render/snapshot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <thread>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkIdTypeArray.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkRenderingOpenGLConfigure.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>
#include <Eigen/Eigenvalues>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "snapshot_internal.hpp"
#include "up_axis.hpp"

#ifdef MAPFUSE_HAVE_XLIB
#include <X11/Xlib.h>  // last: it defines macros such as None, Status and Success
#endif

namespace mapfuse::render {

View parseView(const std::string& name) {
  if (name == "top") return View::kTop;
  if (name == "perspective") return View::kPerspective;
  throw ConfigError("unknown view '" + name + "'; valid views: top, perspective");
}

Rgb trajectoryColor(int robot_index, bool ground_truth) {
  // Estimated: red, blue, green, orange, purple, cyan; ground truth: the same hues, darker.
  static const Rgb kEstimated[] = {{230, 30, 30}, {30, 90, 230},  {20, 170, 40},
                                   {245, 150, 0}, {150, 40, 200}, {0, 190, 200}};
  static const Rgb kGroundTruth[] = {{110, 0, 0},  {0, 30, 110}, {0, 80, 10},
                                     {120, 70, 0}, {70, 0, 100}, {0, 90, 95}};
  const int n = static_cast<int>(std::size(kEstimated));
  const int i = ((robot_index % n) + n) % n;
  return ground_truth ? kGroundTruth[i] : kEstimated[i];
}

std::string SnapshotOptions::validate() const {
  if (width_px < 16 || width_px > 16384 || height_px < 16 || height_px > 16384)
    return "image size must be within 16..16384 px (got " + std::to_string(width_px) + "x" +
           std::to_string(height_px) + ")";
  if (!(point_size_px > 0.0f && point_size_px <= 100.0f))
    return "point size must be in (0, 100] px";
  for (double c : background)
    if (!(c >= 0.0 && c <= 1.0)) return "background components must be in [0, 1]";
  if (up && (!up->allFinite() || up->norm() < 1e-9))
    return "up axis must be a finite non-zero vector";
  if (!(elevation_deg > -89.0 && elevation_deg < 89.0)) return "elevation_deg must be in (-89, 89)";
  if (!(view_angle_deg > 1.0 && view_angle_deg < 170.0))
    return "view_angle_deg must be in (1, 170)";
  if (!std::isfinite(azimuth_deg)) return "azimuth_deg must be finite";
  return "";
}

namespace {

#if defined(VTK_USE_X) && !defined(VTK_OPENGL_HAS_EGL) && !defined(VTK_OPENGL_HAS_OSMESA)
constexpr bool kNeedsX = true;
#else
constexpr bool kNeedsX = false;
#endif

/// An X connection that the render window borrows, so VTK never opens one itself (it aborts
/// the process when that fails).
struct XConnection {
  void* display = nullptr;
  XConnection() = default;
  XConnection(const XConnection&) = delete;
  XConnection& operator=(const XConnection&) = delete;
  ~XConnection() {
#ifdef MAPFUSE_HAVE_XLIB
    if (display) XCloseDisplay(static_cast<Display*>(display));
#endif
  }
};

/// Opens $DISPLAY, or says why not. Xvfb (as started by xvfb-run) resets itself when its last
/// client disconnects and refuses connections meanwhile, so a failure is retried for a second.
std::string openDisplay(XConnection& conn) {
  if (!kNeedsX) return "";
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display)
    return "no X display: DISPLAY is unset and Xvfb is not installed (apt-get install xvfb; "
           "mapfuse then starts its own), or run under `xvfb-run -a mapfuse ...`";
#ifdef MAPFUSE_HAVE_XLIB
  for (int attempt = 0; attempt < 20; ++attempt) {
    if (Display* dpy = XOpenDisplay(nullptr)) {
      conn.display = dpy;
      return "";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return std::string("cannot connect to X display '") + display +
         "': run under `xvfb-run -a mapfuse ...`";
#else
  (void)conn;
  return "";
#endif
}

}  // namespace

std::string offscreenUnavailableReason() {
  XConnection conn;
  return openDisplay(conn);
}

namespace {

std::vector<Eigen::Vector3d> finitePositions(const std::vector<TrajectoryOverlay>& trajs) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& t : trajs)
    for (const auto& p : t.poses)
      if (p.T_world_camera.translation().allFinite()) out.push_back(p.T_world_camera.translation());
  return out;
}

/// Bounds of the central 99% of the map along each axis, so a few stray depth readings far away
/// do not shrink the map to a dot.
std::pair<Eigen::Vector3d, Eigen::Vector3d> robustBounds(const PointCloudRGB& map) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  std::vector<float> values;
  values.reserve(map.size());
  for (int axis = 0; axis < 3; ++axis) {
    values.clear();
    for (const auto& p : map.points)
      if (p.allFinite()) values.push_back(p[axis]);
    if (values.empty()) continue;
    const std::size_t n = values.size();
    const std::size_t i_lo = n / 200, i_hi = n - 1 - n / 200;
    std::nth_element(values.begin(), values.begin() + i_lo, values.end());
    lo[axis] = values[i_lo];
    std::nth_element(values.begin(), values.begin() + i_hi, values.end());
    hi[axis] = values[i_hi];
  }
  return {lo, hi};
}

struct Frame2d {
  Eigen::Vector3d centre, up, h1, h2;  ///< h1: longest horizontal direction, h2 = up x h1
  double half_h1 = 0, half_h2 = 0, half_up = 0;
  std::vector<Eigen::Vector3d> samples;  ///< what the camera must keep in view
};

/// A horizontal frame for the camera: principal axes of everything drawn, projected onto the
/// plane perpendicular to `up`.
Frame2d sceneFrame(const PointCloudRGB& map, const std::vector<Eigen::Vector3d>& traj,
                   const Eigen::Vector3d& up) {
  auto [lo, hi] = robustBounds(map);
  for (const auto& p : traj) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Frame2d f;
  f.up = up;
  f.centre = 0.5 * (lo + hi);
  // Samples inside the robust box (at most ~20000, evenly spaced) for the horizontal axes.
  std::vector<Eigen::Vector3d>& samples = f.samples;
  samples = traj;
  const std::size_t step = std::max<std::size_t>(1, map.size() / 20000);
  for (std::size_t i = 0; i < map.size(); i += step) {
    const Eigen::Vector3d p = map.points[i].cast<double>();
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) samples.push_back(p);
  }
  const Eigen::Vector3d any =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d a = up.cross(any).normalized(), b = up.cross(a);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : samples) {
    const Eigen::Vector2d q((p - f.centre).dot(a), (p - f.centre).dot(b));
    cov += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);  // largest eigenvalue last
  f.h1 = (major.x() * a + major.y() * b).normalized();
  // A fixed sign so the same scene always renders the same way round.
  if (f.h1.dot(Eigen::Vector3d::Ones()) < 0) f.h1 = -f.h1;
  f.h2 = up.cross(f.h1);
  for (const auto& p : samples) {
    const Eigen::Vector3d d = p - f.centre;
    f.half_h1 = std::max(f.half_h1, std::abs(d.dot(f.h1)));
    f.half_h2 = std::max(f.half_h2, std::abs(d.dot(f.h2)));
    f.half_up = std::max(f.half_up, std::abs(d.dot(f.up)));
  }
  const double floor_m = 1e-3;
  f.half_h1 = std::max(f.half_h1, floor_m);
  f.half_h2 = std::max(f.half_h2, floor_m);
  f.half_up = std::max(f.half_up, floor_m);
  return f;
}

vtkSmartPointer<vtkActor> pointsActor(const PointCloudRGB& map, float point_size) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToFloat();
  auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colors->SetNumberOfComponents(3);
  colors->SetName("rgb");
  const bool has_colors = map.colors.size() == map.points.size();
  std::vector<vtkIdType> kept;
  kept.reserve(map.size());
  for (std::size_t i = 0; i < map.size(); ++i)
    if (map.points[i].allFinite()) kept.push_back(static_cast<vtkIdType>(i));
  const auto n = static_cast<vtkIdType>(kept.size());
  points->SetNumberOfPoints(n);
  colors->SetNumberOfTuples(n);
  const unsigned char grey[3] = {128, 128, 128};
  for (vtkIdType k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(kept[k]);
    points->SetPoint(k, map.points[i].x(), map.points[i].y(), map.points[i].z());
    colors->SetTypedTuple(k, has_colors ? map.colors[i].data() : grey);
  }
  // One vertex cell per point, built as offsets + connectivity in one go.
  auto offsets = vtkSmartPointer<vtkIdTypeArray>::New();
  auto connectivity = vtkSmartPointer<vtkIdTypeArray>::New();
  offsets->SetNumberOfValues(n + 1);
  connectivity->SetNumberOfValues(n);
  for (vtkIdType k = 0; k <= n; ++k) offsets->SetValue(k, k);
  for (vtkIdType k = 0; k < n; ++k) connectivity->SetValue(k, k);
  auto verts = vtkSmartPointer<vtkCellArray>::New();
  verts->SetData(offsets, connectivity);

  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetVerts(verts);
  poly->GetPointData()->SetScalars(colors);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(poly);
  mapper->SetScalarModeToUsePointData();
  mapper->SetColorModeToDirectScalars();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetPointSize(point_size);
  actor->GetProperty()->LightingOff();  // colours as measured, no shading
  return actor;
}

vtkSmartPointer<vtkActor> trajectoryActor(const TrajectoryOverlay& traj) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto line = vtkSmartPointer<vtkCellArray>::New();
  std::vector<vtkIdType> ids;
  for (const auto& p : traj.poses) {
    const Eigen::Vector3d t = p.T_world_camera.translation();
    if (t.allFinite()) ids.push_back(points->InsertNextPoint(t.x(), t.y(), t.z()));
  }
  if (ids.size() >= 2) {
    line->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetLines(line);
  if (ids.size() == 1) {  // a single pose: draw it as a fat point
    auto vert = vtkSmartPointer<vtkCellArray>::New();
    vert->InsertNextCell(1, ids.data());
    poly->SetVerts(vert);
  }
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(poly);
  mapper->ScalarVisibilityOff();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  auto* prop = actor->GetProperty();
  prop->SetColor(traj.color[0] / 255.0, traj.color[1] / 255.0, traj.color[2] / 255.0);
  prop->SetLineWidth(traj.line_width_px);
  prop->SetPointSize(3.0f * traj.line_width_px);
  prop->LightingOff();
  return actor;
}

void placeCamera(vtkCamera* camera, const Frame2d& f, const SnapshotOptions& o) {
  const double aspect = static_cast<double>(o.width_px) / o.height_px;
  const double margin = 1.08;
  if (o.view == View::kTop) {
    // Orthographic, looking down -up; image right = h1 (the longest horizontal extent).
    const double distance = 4.0 * (f.half_up + f.half_h1 + f.half_h2);
    const Eigen::Vector3d eye = f.centre + distance * f.up;
    camera->ParallelProjectionOn();
    camera->SetFocalPoint(f.centre.data());
    camera->SetPosition(eye.data());
    camera->SetViewUp(f.h2.data());
    camera->SetParallelScale(margin * std::max(f.half_h2, f.half_h1 / aspect));
    camera->SetClippingRange(0.01 * distance, 2.0 * distance);
    return;
  }
  const double az = o.azimuth_deg * M_PI / 180.0, el = o.elevation_deg * M_PI / 180.0;
  const Eigen::Vector3d dir =  // from the focal point towards the eye
      (std::cos(el) * (-std::cos(az) * f.h2 - std::sin(az) * f.h1) + std::sin(el) * f.up)
          .normalized();
  const Eigen::Vector3d view_up = (f.up - f.up.dot(dir) * dir).normalized();
  const Eigen::Vector3d right = view_up.cross(dir);
  // The nearest eye distance at which every sample projects inside the image: a sample at
  // (x, y) across and z towards the eye needs distance >= z + |x| / tan(half_fov_x), same in y.
  const double tan_v = std::tan(0.5 * o.view_angle_deg * M_PI / 180.0);
  const double tan_h = tan_v * aspect;
  double distance = 1e-3, depth = 1e-3;
  for (const auto& p : f.samples) {
    const Eigen::Vector3d q = p - f.centre;
    const double z = q.dot(dir);
    distance = std::max({distance, z + margin * std::abs(q.dot(right)) / tan_h,
                         z + margin * std::abs(q.dot(view_up)) / tan_v});
    depth = std::max(depth, std::abs(z));
  }
  distance += 1e-3;
  const Eigen::Vector3d eye = f.centre + distance * dir;
  camera->ParallelProjectionOff();
  camera->SetViewAngle(o.view_angle_deg);
  camera->SetFocalPoint(f.centre.data());
  camera->SetPosition(eye.data());
  camera->SetViewUp(view_up.data());
  camera->SetClippingRange(std::max(1e-3, 0.01 * distance), distance + 4.0 * depth);
}

}  // namespace

Eigen::Vector3d resolveUpAxis(const PointCloudRGB& map, const std::vector<TrajectoryOverlay>& trajs,
                              const std::optional<Eigen::Vector3d>& up) {
  if (up) return up->normalized();
  // The cameras' mean -y (image rows point down) signs the other estimates.
  Eigen::Vector3d camera_up = Eigen::Vector3d::Zero();
  for (const auto& t : trajs)
    for (const auto& p : t.poses)
      if (p.T_world_camera.linear().allFinite()) camera_up -= p.T_world_camera.linear().col(1);
  auto signed_like_cameras = [&](Eigen::Vector3d axis) -> Eigen::Vector3d {
    return axis.dot(camera_up) < 0 ? Eigen::Vector3d(-axis) : axis;
  };

  // A robot (or a hand-held camera) often moves at a roughly constant height: the axis of least
  // extent of the trajectory's principal-axes box, i.e. the normal of its best-fit plane.
  std::optional<Eigen::Vector3d> path_normal;
  const auto positions = finitePositions(trajs);
  if (positions.size() >= 3) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : positions) mean += p;
    mean /= static_cast<double>(positions.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : positions) cov += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
    if (lambda(2) > 0 && lambda(1) > 0.01 * lambda(2))
      path_normal = signed_like_cameras(eig.eigenvectors().col(0).normalized());
  }
  // But a hand-held sweep may move up and down more than sideways, and a world that is the
  // first camera's frame is tilted: the cameras' level image rows give a rough up, and the floor
  // (the largest plane near it) the precise one (up_axis.hpp).
  if (const auto cameras = detail::camerasUp(trajs)) {
    if (const auto floor = detail::floorNormal(map, *cameras)) return *floor;
    if (path_normal && path_normal->dot(*cameras) > std::cos(30.0 * M_PI / 180.0))
      return *path_normal;
    return *cameras;
  }
  if (path_normal) return *path_normal;

  // Only a map: its axis-aligned axis of least extent, pointing +.
  const auto [lo, hi] = robustBounds(map);
  const Eigen::Vector3d ext = hi - lo;
  if (!ext.allFinite()) return Eigen::Vector3d::UnitZ();
  int axis = 0;
  ext.minCoeff(&axis);
  return Eigen::Vector3d::Unit(axis);
}

namespace detail {

vtkSmartPointer<vtkActor> makePointsActor(const PointCloudRGB& points, float point_size_px) {
  return pointsActor(points, point_size_px);
}

/// Draws whatever `addGeometry` adds to the scene renderer, framed by the points of `framing`
/// (all the geometry), with the trajectories on top, and writes the PNG.
void renderScene(const PointCloudRGB& framing, const std::function<void(vtkRenderer*)>& addGeometry,
                 const std::vector<TrajectoryOverlay>& trajs, const SnapshotOptions& options,
                 const std::string& png_path) {
  const std::string problem = options.validate();
  if (!problem.empty()) throw ConfigError("snapshot '" + png_path + "': " + problem);
  const auto positions = finitePositions(trajs);
  bool any_point = false;
  for (const auto& p : framing.points) any_point = any_point || p.allFinite();
  if (!any_point && positions.empty())
    throw InputError("snapshot '" + png_path + "': nothing to draw (empty map, no trajectories)");
  XConnection x;  // declared before the window: outlives it
  const std::string unavailable = openDisplay(x);
  if (!unavailable.empty())
    throw NoDisplayError("cannot render '" + png_path + "': " + unavailable);

  AtomicFile out(png_path);  // checks the directory before any rendering work
  const Eigen::Vector3d up = resolveUpAxis(framing, trajs, options.up);
  const Frame2d frame = sceneFrame(framing, positions, up);

  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  if (!window) throw UnavailableError("VTK has no OpenGL render window in this build");
  if (x.display) window->SetDisplayId(x.display);
  window->SetOffScreenRendering(1);
  window->SetSize(options.width_px, options.height_px);
  window->SetNumberOfLayers(2);
  window->SetMultiSamples(0);

  // Layer 0: the map. Layer 1: the trajectories, always on top of the surfaces they pass behind.
  auto scene = vtkSmartPointer<vtkRenderer>::New();
  scene->SetLayer(0);
  scene->SetBackground(options.background[0], options.background[1], options.background[2]);
  if (any_point) addGeometry(scene);
  auto overlay = vtkSmartPointer<vtkRenderer>::New();
  overlay->SetLayer(1);
  overlay->SetInteractive(0);
  for (const auto& t : trajs) overlay->AddActor(trajectoryActor(t));
  window->AddRenderer(scene);
  window->AddRenderer(overlay);
  placeCamera(scene->GetActiveCamera(), frame, options);
  overlay->SetActiveCamera(scene->GetActiveCamera());
  window->Render();

  auto grab = vtkSmartPointer<vtkWindowToImageFilter>::New();
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  auto writer = vtkSmartPointer<vtkPNGWriter>::New();
  writer->SetInputConnection(grab->GetOutputPort());
  writer->SetFileName(out.tempPath().c_str());
  writer->Write();
  if (writer->GetErrorCode() != 0)
    throw IoError("cannot write PNG '" + png_path + "' (VTK error code " +
                  std::to_string(writer->GetErrorCode()) + ")");
  out.commit();
}

}  // namespace detail

void renderSnapshot(const PointCloudRGB& map, const std::vector<TrajectoryOverlay>& trajs,
                    const SnapshotOptions& options, const std::string& png_path) {
  detail::renderScene(
      map, [&](vtkRenderer* r) { r->AddActor(pointsActor(map, options.point_size_px)); }, trajs,
      options, png_path);
}

}  // namespace mapfuse::render
